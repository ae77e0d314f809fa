"""A run of the swing optimisation: one or several starts of a method (optimize/methods.py) on the
problem (optimize/problem.py), their evaluations on a pool (optimize/pool.py), checkpointed.

Stopping (per start): the paper's rule (``Start.converged``: the method's latest changes move the
carry and the objective by less than ``carry_tol_m`` = 1 cm from the best swing's), or ``max_evals``
evaluations, or the wall-time limit. Evaluations are deterministic and cached by their exact variables, so a run
is a pure function of (problem, method, seed, x0, settings): a checkpoint is the list of evaluations
made (JSON lines, appended as they finish), and ``resume`` re-runs the method from the start, answering from the checkpoint until it runs
out — it reaches exactly the state (and result) of an uninterrupted run.

``optimize(problem, method, pool, starts, ...)`` runs one or several starts concurrently (each start a
thread asking its method for points and handing them to the pool); ``OptimizeResult`` holds each
start's best and history.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from golfsim.cosim.errors import Terminated
from golfsim.cosim.interrupts import deferred
from golfsim.orchestration.optimize import checkpoint
from golfsim.orchestration.optimize.methods import DEFAULT_METHOD, METHOD_LIBRARIES, METHODS, RUNNERS
from golfsim.orchestration.optimize.problem import (
    CV_CAP,
    PROBLEM_TOML,
    Problem,
    ProblemError,
    Record,
    Variable,
    paper_problem,
    ranks,
    score,
)

CHECKPOINT_VERSION = 2          # 2: every evaluation line carries a digest (optimize/checkpoint.py)


class Interrupted(Exception):
    """The run was asked to stop (Ctrl-C) while evaluations were pending (raised by the pools of
    optimize/pool.py; defined here so that importing the optimiser, as the CLI's parser does, does
    not import Dask: 0.37 s of every command)."""


def _key(x: np.ndarray) -> bytes:
    return np.asarray(x, dtype=float).tobytes()


class StopSearch(Exception):
    """Raised into a method when its start is done (converged, out of budget, out of time)."""


# ----------------------------------------------------------------------------------------------
# one start: the evaluator a method talks to

class Start:
    """One optimisation run (a method from one starting point with one seed). ``batch(U)`` scores the
    bounds-normalised points U, raising StopSearch once the start is done."""

    def __init__(self, run: "Run", index: int, seed: int, x0: np.ndarray):
        self.run, self.index, self.seed, self.x0 = run, index, seed, np.asarray(x0, float)
        self.history: list[Record] = []
        self.seen: dict[bytes, Record] = {}
        self.best: Record | None = None
        self.best_index = -1
        self.swings = 0                      # evaluations that simulated a swing (here or from the checkpoint)
        self.stopped = ""
        self.batch_size = 1
        self.trace: list[list] = []

    # the stopping rule ----------------------------------------------------------------------
    def window(self) -> int:
        """The paper's rule looks at this many latest evaluations: a full compass poll (2 per
        variable), at least one batch of the method (a generation)."""
        p = self.run.problem
        return max(p.window_per_variable * p.n, self.batch_size)

    def converged(self) -> bool:
        """Paper §2.6: "stopped when changes to the activations resulted in less than 1 cm changes
        to the final carry distance": the method's latest changes (the last ``window()``
        evaluations, of which at least n + 1 feasible) all give a carry and an objective within
        ``carry_tol_m`` of the best swing's. Infeasible trials do not count (a best swing next to a
        constraint keeps having infeasible neighbours)."""
        b, w, p = self.best, self.window(), self.run.problem
        if b is None or not b.feasible or len(self.history) < w:
            return False
        near = [r for r in self.history[-w:] if r.feasible]
        return len(near) > p.n and all(abs(r.carry_m - b.carry_m) < p.carry_tol_m and
                                       b.objective_m - r.objective_m < p.carry_tol_m for r in near)

    def _check_stop(self) -> None:
        r = self.run
        if r.stop.is_set():
            raise Interrupted()
        n = len(self.history)
        if n >= r.max_evals:
            self.stopped = f"max-evals: {n} evaluations"
        elif r.deadline is not None and time.monotonic() > r.deadline:
            self.stopped = f"time-limit: {r.time_limit_s:g} s"
        elif self.converged():
            self.stopped = (f"converged: the last {self.window()} evaluations changed the carry and the objective by "
                            f"less than {r.problem.carry_tol_m * 100:g} cm")
        if self.stopped:
            raise StopSearch(self.stopped)

    def _note(self, rec: Record) -> None:
        rec.index = len(self.history)
        self.history.append(rec)
        if self.best is None or rec.rank_key() < self.best.rank_key():
            self.best, self.best_index = rec, rec.index
            if rec.feasible:
                self.trace.append([rec.index + 1, rec.objective_m])

    # the evaluator --------------------------------------------------------------------------
    def batch(self, U) -> list[Record]:
        """Score the points U (rows, bounds-normalised); at most the remaining budget is scored."""
        self._check_stop()
        p, r = self.run.problem, self.run
        U = np.atleast_2d(np.asarray(U, float))
        self.batch_size = max(self.batch_size, len(U))
        X = [p.to_x(u) for u in U]
        out: list[Record | None] = [None] * len(X)
        new: list[int] = []               # indices of X that are new to this start, in order
        keys = [_key(x) for x in X]
        for i, k in enumerate(keys):
            if k in self.seen:
                out[i] = self.seen[k]
            elif k not in [keys[j] for j in new]:
                new.append(i)
        room = r.max_evals - len(self.history)
        new = new[:room]
        todo = [i for i in new if p.order_violation_s(X[i]) == 0.0 and keys[i] not in r.cache]
        if todo:
            r.pool.map([p.params(X[i]) for i in todo], r.stop, lambda j, res: r.add_result(keys[todo[j]], res))
        for i in new:
            ev = r.cache.get(keys[i]) if p.order_violation_s(X[i]) == 0.0 else None
            rec = score(p, X[i], ev)
            if ev is not None:
                self.swings += 1
            self.seen[keys[i]] = rec
            self._note(rec)
            out[i] = rec
        for i, k in enumerate(keys):
            if out[i] is None:
                out[i] = self.seen.get(k)
        r.progressed(self)
        if any(o is None for o in out):      # the budget ran out inside the batch
            self._check_stop()
        return out  # type: ignore[return-value]


# ----------------------------------------------------------------------------------------------
# a run: several starts, one pool, checkpoints

@dataclass
class StartResult:
    index: int
    seed: int
    x0: list[float]
    best: Record
    best_index: int           # the evaluation (of this start, from 1) that found the best
    evaluations: int
    swings: int
    stopped: str
    trace: list = field(default_factory=list)   # [evaluation, best objective_m] at each feasible improvement

    def evaluations_to(self, objective_m: float) -> int | None:
        """The first evaluation at which the best reached objective_m (None: never)."""
        return next((int(i) for i, f in self.trace if f >= objective_m), None)


@dataclass
class OptimizeResult:
    method: str
    starts: list[StartResult]
    best: StartResult
    evaluations: int          # over all starts
    swings_simulated: int     # swings simulated in this process's run (not replayed from a checkpoint)
    swings_replayed: int
    wall_s: float
    eval_wall_s: float        # summed worker time of the simulated swings
    interrupted: bool
    fingerprint: str
    pool: str
    terminated: bool = False  # interrupted by SIGTERM (exit 143), not Ctrl-C


class Run:
    def __init__(self, problem: Problem, method: str, pool, max_evals: int, time_limit_s: float | None,
                 checkpoint: Path | None, options: dict, fingerprint: str, on_progress=None):
        self.problem, self.method, self.pool, self.options = problem, method, pool, options
        self.max_evals, self.time_limit_s = max_evals, time_limit_s
        self.deadline = None
        self.stop = threading.Event()
        self.cache: dict[bytes, dict] = {}
        self.simulated = 0
        self.replayed = 0
        self.checkpoint = checkpoint
        self.fingerprint = fingerprint
        self.on_progress = on_progress
        self.models: dict | None = None
        self.starts: list[Start] = []
        self._lock = threading.Lock()
        self._last_save = 0.0
        self._ckpt = None
        self.error: BaseException | None = None
        self.terminated = False

    def add_result(self, key: bytes, res: dict) -> None:
        """A finished evaluation (from any start's thread): cached and appended to the checkpoint."""
        res = dict(res)
        m = res.pop("models", None)
        with self._lock:
            if self.models is None:
                self.models = m
            elif m != self.models:
                raise ProblemError(f"a worker runs other models ({m}) than this process ({self.models}): install "
                                   "the same golfsim on every worker machine and run 'golfsim build' there")
            self.cache[key] = res
            self.simulated += 1
            if self._ckpt is not None:
                self._ckpt.write(checkpoint.line(self.fingerprint, np.frombuffer(key).tolist(), res))
                if time.monotonic() - self._last_save > 0.5:
                    self._ckpt.flush()
                    self._last_save = time.monotonic()

    def progressed(self, start: Start) -> None:
        with self._lock:
            if self.on_progress is not None:
                self.on_progress(self)

    # checkpoints: JSON lines, a header then one evaluation per line, appended as they finish -------
    def open_checkpoint(self) -> None:
        if self.checkpoint is None:
            return
        fresh = not self.cache
        self._ckpt = open(self.checkpoint, "w" if fresh else "a", encoding="utf-8")
        if fresh:
            self._ckpt.write(json.dumps({"version": CHECKPOINT_VERSION, "fingerprint": self.fingerprint,
                                         "method": self.method, "models": self.models,
                                         "problem": self.problem.describe()}) + "\n")
        self._ckpt.flush()

    def close_checkpoint(self) -> None:
        if self._ckpt is not None:
            self._ckpt.close()
            self._ckpt = None

    def load_checkpoint(self) -> None:
        try:
            text = self.checkpoint.read_text(encoding="utf-8")
            head = checkpoint.read_header(text.split("\n", 1)[0], f"--resume: {self.checkpoint} line 1") if text else {}
        except (OSError, ValueError, UnicodeDecodeError) as e:
            raise ProblemError(f"--resume: cannot read the checkpoint {self.checkpoint}: {e}") from None
        if isinstance(head.get("version"), int) and head["version"] != CHECKPOINT_VERSION:
            raise ProblemError(f"--resume: the checkpoint {self.checkpoint} has format version {head['version']}, this "
                               f"golfsim writes version {CHECKPOINT_VERSION}: start afresh without --resume")
        if head.get("fingerprint") != self.fingerprint and "models" in head and self.models is not None \
                and (head["models"] or None) != self.models:
            from golfsim.orchestration.optimize.pool import rebuilt
            raise ProblemError(f"--resume: the checkpoint {self.checkpoint} was written by other builds of the models "
                               f"({rebuilt(head['models'], self.models)}), and one run's evaluations come from one "
                               "build: start afresh with --force (or another --checkpoint)")
        if head.get("version") != CHECKPOINT_VERSION or head.get("fingerprint") != self.fingerprint:
            raise ProblemError(f"--resume: the checkpoint {self.checkpoint} is from another problem (other variables, "
                               "bounds, parameters, models, method, seed, starting point or settings); start without "
                               "--resume or give the checkpoint's own settings")
        try:
            entries = checkpoint.read_lines(text, self.checkpoint, self.fingerprint, self.problem.lo, self.problem.hi)
            checkpoint.verify_best(entries, self.problem, self.pool, self.checkpoint)   # re-evaluated: it reproduces
        except checkpoint.CheckpointError as e:
            raise ProblemError(str(e)) from None
        for x, res in entries:
            self.cache[_key(np.array(x, float))] = res
        self.replayed = len(self.cache)

    # the run ---------------------------------------------------------------------------------
    def _run_start(self, start: Start, done: threading.Event) -> None:
        try:
            RUNNERS[self.method](start, self.options)
        except StopSearch:
            pass
        except Interrupted:
            start.stopped = start.stopped or "interrupted"
        except BaseException as e:        # noqa: BLE001 - handed to the main thread
            self.error = self.error or e
            self.stop.set()
        finally:
            done.set()

    def execute(self, seeds: list[int], x0s: list[np.ndarray]) -> OptimizeResult:
        t0 = time.perf_counter()
        if self.time_limit_s is not None:
            self.deadline = time.monotonic() + self.time_limit_s
        self.starts = [Start(self, i, s, x) for i, (s, x) in enumerate(zip(seeds, x0s))]
        self.open_checkpoint()
        # the main thread waits on events, not Thread.join: a join interrupted by Ctrl-C can leave
        # CPython believing the thread has ended (and the FMUs would be freed under it)
        done = [threading.Event() for _ in self.starts]
        threads = [threading.Thread(target=self._run_start, args=(s, d), daemon=True, name=f"start-{s.index}")
                   for s, d in zip(self.starts, done)]
        interrupted = False
        hold = contextlib.ExitStack()         # after a first signal: further ones dropped until the result is made
        try:
            for t in threads:
                t.start()
            for d in done:
                while not d.wait(0.1):
                    pass
        except KeyboardInterrupt as e:
            interrupted = True
            self.terminated = isinstance(e, Terminated)
            self.stop.set()
            # a repeated signal only repeats the request: the threads, which may be inside an FMU call,
            # finish first (returning past them let the session free their FMUs: a segfault)
            hold.enter_context(deferred(deliver=False))
            for t, d in zip(threads, done):
                if t.ident is not None:          # started
                    d.wait()
        with hold:
            return self._result(t0, interrupted)

    def _result(self, t0: float, interrupted: bool) -> OptimizeResult:
        if self.error is not None:
            raise self.error
        interrupted = interrupted or any(s.stopped == "interrupted" for s in self.starts)
        with self._lock:
            self.close_checkpoint()
        results = []
        for s in self.starts:
            if s.best is None:
                continue
            results.append(StartResult(s.index, s.seed, list(map(float, s.x0)), s.best, s.best_index + 1,
                                       len(s.history), s.swings, s.stopped, s.trace))
        best = min(results, key=lambda r: r.best.rank_key()) if results else None
        eval_s = sum(float(sum(v["timings_s"].values())) for v in self.cache.values() if v.get("timings_s"))
        return OptimizeResult(self.method, results, best, sum(r.evaluations for r in results),
                              self.simulated, self.replayed, time.perf_counter() - t0, eval_s, interrupted,
                              self.fingerprint, getattr(self.pool, "description", ""), self.terminated)


def fingerprint(problem: Problem, method: str, seeds: list[int], x0s: list[np.ndarray], max_evals: int,
                options: dict, models: dict[str, str]) -> str:
    """What makes a run's sequence of evaluations: a checkpoint is only valid for the same one. The
    evaluation budget is left out (a resumed run may be given a larger one)."""
    data = {"problem": problem.describe(), "method": method, "seeds": seeds, "options": options,
            "x0": [list(map(float, x)) for x in x0s], "models": models}
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def optimize(problem: Problem, method: str, pool, seeds: list[int], x0s: list[np.ndarray], max_evals: int = 2000,
             time_limit_s: float | None = None, checkpoint: Path | None = None, resume: bool = False,
             options: dict | None = None, models: dict | None = None, on_progress=None) -> OptimizeResult:
    """Run ``method`` from each (seed, x0) concurrently on ``pool``; see the module docstring."""
    if method not in RUNNERS:
        raise ProblemError(f"unknown method {method!r}: choose one of {', '.join(METHODS)}")
    options = dict(options or {})
    fp = fingerprint(problem, method, seeds, x0s, max_evals, options, models or {})
    run = Run(problem, method, pool, max_evals, time_limit_s, Path(checkpoint) if checkpoint else None, options, fp,
              on_progress)
    run.models = models or None
    if resume:
        if run.checkpoint is None or not run.checkpoint.exists():
            raise ProblemError(f"--resume: no checkpoint at {checkpoint}")
        run.load_checkpoint()
    return run.execute(seeds, x0s)


def spread(result: OptimizeResult, problem: Problem) -> dict:
    """Across the starts' bests: carry and objective (min, max), and each variable's (min, max)."""
    feas = [s for s in result.starts if s.best.feasible]
    if not feas:
        return {}
    out = {"carry_m": [min(s.best.carry_m for s in feas), max(s.best.carry_m for s in feas)],
           "objective_m": [min(s.best.objective_m for s in feas), max(s.best.objective_m for s in feas)]}
    for i, v in enumerate(problem.variables):
        vals = [s.best.x[i] for s in feas]
        out[v.key] = [min(vals), max(vals)]
    return out


__all__ = ["Problem", "Variable", "paper_problem", "optimize", "OptimizeResult", "StartResult", "Record", "score",
           "ranks", "METHODS", "DEFAULT_METHOD", "ProblemError", "CV_CAP", "spread"]


__all__ = ["CHECKPOINT_VERSION", "CV_CAP", "DEFAULT_METHOD", "Interrupted", "METHODS", "METHOD_LIBRARIES",
           "OptimizeResult", "PROBLEM_TOML", "Problem", "ProblemError", "Record", "Run", "Start", "StopSearch",
           "Variable", "fingerprint", "optimize", "paper_problem", "ranks", "score", "spread"]
