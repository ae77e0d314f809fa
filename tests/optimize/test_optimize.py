"""golfsim optimize: the problem (Table 8), the ranking of infeasible points, the methods on a problem
with a known optimum, determinism on a Dask LocalCluster, resume after Ctrl-C, the result file, and
one-line errors for bad input."""
from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest

from golfsim.orchestration.cli.main import main
from golfsim.orchestration.drive.system import SWING_MAX_S
from golfsim.orchestration.optimize.run import (
    CV_CAP,
    METHODS,
    ProblemError,
    optimize,
    paper_problem,
    ranks,
    score,
    spread,
)
from tests.helpers.cli_run import default_sigint

pytestmark = pytest.mark.slow        # subprocess drives, optimisations: the full suite only (README)

DEG = math.pi / 180.0
#: paper §4: the activation times of the reported swing (s), Table 8's initial angles
PAPER_SWING = {"torso_t_on": 0.0, "torso_t_off": 0.22, "shoulder_t_on": 0.022, "shoulder_t_off": 0.18,
               "wrist_t_on": 0.11, "wrist_t_off": 0.12, "forearm_t_on": 0.14, "forearm_t_off": 0.17,
               "shoulder_q0": 70 * DEG, "forearm_q0": 90 * DEG, "wrist_q0": 110 * DEG}
#: Table 8 typed from the paper (variable: guess, min, max; s or deg; None = simLength)
TABLE8 = {"torso_t_on": (0, -0.1, 0.1), "torso_t_off": (0.22, 0.1, None), "shoulder_t_on": (0.004, -0.05, 0.1),
          "shoulder_t_off": (0.18, 0.05, None), "forearm_t_on": (0.13, 0.05, None),
          "forearm_t_off": (0.22, 0.05, None), "wrist_t_on": (0.04, 0, 0.15), "wrist_t_off": (0.12, 0.1, None),
          "shoulder_q0": (70, 68, 72), "forearm_q0": (90, 88, 92), "wrist_q0": (110, 108, 112)}


def _x(problem, values: dict) -> np.ndarray:
    return np.array([values[v.name] for v in problem.variables])


# ----------------------------------------------------------------------------------------------
# the problem

def test_problem_is_table_8():
    p = paper_problem()
    assert [v.name for v in p.variables] == list(TABLE8)
    assert p.sim_length_s == SWING_MAX_S
    for v in p.variables:
        g, lo, hi = TABLE8[v.name]
        k = DEG if v.name.endswith("_q0") else 1.0
        hi = SWING_MAX_S if hi is None else hi
        # typed-in degrees vs stored radians: equal to round-off
        assert (v.guess, v.lo, v.hi) == pytest.approx((g * k, lo * k, hi * k), abs=1e-12)
    assert [(p.variables[i].name, p.variables[j].name) for i, j in p.order_pairs] == [
        (f"{j}_t_on", f"{j}_t_off") for j in ("torso", "shoulder", "forearm", "wrist")]
    assert p.carry_tol_m == 0.01          # paper §2.6: 1 cm


def test_vary_adds_a_parameter_or_rebounds_a_variable_and_rejects_empty_bounds():
    p = paper_problem(vary=[("golfer", "torso_q0", 1.2, 1.45), ("golfer", "wrist_q0", 1.8, 2.0)],
                      guesses={"golfer.torso_q0": 1.34})
    assert p.n == 12 and p.variables[-1].key == "golfer.torso_q0" and p.variables[-1].guess == 1.34
    assert (p.variables[10].lo, p.variables[10].hi) == (1.8, 2.0)
    with pytest.raises(ProblemError, match="lower bound"):
        paper_problem(vary=[("golfer", "hub_height", 1.3, 1.3)])
    with pytest.raises(ProblemError, match="simLength"):
        paper_problem(sim_length_s=0.05)     # below the deactivation times' lower bounds


# ----------------------------------------------------------------------------------------------
# the ranking (the defect of the old search)

@pytest.fixture(scope="module")
def session():
    from golfsim.orchestration.drive.session import DriveSession
    with DriveSession() as s:
        yield s


def test_a_broken_activation_order_ranks_below_a_swing_that_bottoms_out_too_high(session):
    """The old search scored activation-after-deactivation -1000, above a swing bottoming out too high
    (-1000 - 1000 h). Here: feasible > no legal ball (by violation_m) > broken order."""
    from pymoo.core.individual import Individual
    from pymoo.core.replacement import is_better
    p = paper_problem()
    x_high = _x(p, PAPER_SWING)
    # the paper's swing with the hub 21 cm above the anthropometric 1.387 m: its face passes higher
    # than any legal tee, a no-legal-ball swing by construction (whatever the default golfer strikes)
    params = p.params(x_high)
    params["golfer"] = dict(params.get("golfer", {}), hub_height=1.60)
    ev = session.evaluate(params).as_dict()
    assert not ev["feasible"] and 0 < ev["violation_m"] < CV_CAP
    too_high = score(p, x_high, ev)
    broken = dict(PAPER_SWING, forearm_t_on=0.171)                    # 1 ms after its deactivation
    x_broken = _x(p, broken)
    assert p.order_violation_s(x_broken) == pytest.approx(0.001)
    order = score(p, x_broken, None)
    fine = score(p, x_high, {"feasible": True, "objective_m": -1e300, "violation_m": 0.0, "carry_m": 1.0})
    assert fine.rank_key() < too_high.rank_key() < order.rank_key()
    assert ranks([order, too_high, fine]) == [2.0, 1.0, 0.0]           # what CMA-ES is told
    a, b = (Individual(X=np.zeros(p.n), F=np.array([0.0]), G=np.array([r.cv])) for r in (too_high, order))
    assert is_better(a, b) and not is_better(b, a)                     # pymoo's rule with G = cv
    # the no-legal-ball violation is graded: a swing bottoming out higher ranks lower
    higher = score(p, x_high, dict(ev, violation_m=ev["violation_m"] + 0.01))
    assert too_high.rank_key() < higher.rank_key() < order.rank_key()


# ----------------------------------------------------------------------------------------------
# the methods on a problem with a known optimum (a pure-Python pool with the pool's interface)

class BowlPool:
    """Synthetic evaluations over the normalised variables u: carry = 200 m - 400 m·|u - u*|²; no
    legal ball where u[0] > 0.9 (violation 10 cm per 0.1 of u[0] beyond it). Records every request,
    so a test can check that no point breaking the activation order is ever simulated."""

    n_workers = 1
    description = "bowl"

    def __init__(self, problem, u_star):
        self.p, self.u_star, self.requests = problem, np.asarray(u_star), []

    def map(self, params_list, stop, on_result=None):
        out = []
        for params in params_list:
            x = np.array([params[v.component][v.name] for v in self.p.variables])
            self.requests.append(x)
            u = self.p.to_u(x)
            if u[0] > 0.9:
                out.append({"feasible": False, "objective_m": -math.inf, "violation_m": u[0] - 0.9,
                            "carry_m": math.nan, "models": {}, "timings_s": {"swing": 0.0}})
                continue
            carry = 200.0 - 400.0 * float(np.sum((u - self.u_star) ** 2))
            out.append({"feasible": True, "objective_m": carry - 9.14, "violation_m": 0.0, "carry_m": carry,
                        "models": {}, "timings_s": {"swing": 0.0}})
        for i, res in enumerate(out):
            on_result(i, res)
        return out

    def close(self):
        pass


@pytest.mark.parametrize("method", METHODS)
def test_each_method_reaches_a_known_optimum_and_stops_by_the_1_cm_rule(method):
    p = paper_problem()
    # an optimum that keeps the activation order, with the forearm pair near its constraint
    u_star = np.full(p.n, 0.5)
    x_star = p.to_x(u_star)
    pool = BowlPool(p, u_star)
    x0 = np.array([v.guess for v in p.variables])
    res = optimize(p, method, pool, [1], [x0], max_evals=8000)
    best = res.best.best
    assert res.best.stopped.startswith("converged")
    # 1 cm of carry is 400 m·|du|² = 0.01 -> |du| = 5e-3; allow 4x that in u
    assert np.max(np.abs(p.to_u(best.x) - u_star)) < 0.02, (method, p.to_u(best.x), x_star)
    assert best.carry_m == pytest.approx(200.0, abs=0.05)
    # the trace: improvements in order, ending at the best, found where best_index says
    assert res.best.trace[-1] == [res.best.best_index, best.objective_m]
    assert all(a[0] < b[0] and a[1] < b[1] for a, b in zip(res.best.trace, res.best.trace[1:]))
    assert res.best.evaluations_to(best.objective_m) == res.best.best_index
    assert all(p.order_violation_s(x) == 0.0 for x in pool.requests)      # broken order: never simulated


@pytest.mark.parametrize("delta, rho", [(0.25, 0.5), (0.1, 0.25)])
def test_the_pattern_search_takes_its_first_step_as_told(delta, rho):
    """--init-delta/--init-rho reach pymoo: the first exploration moves one variable by
    init_delta * init_rho of its range (pymoo: rho = init_rho ** failures, 1 before the first poll)."""
    p = paper_problem()
    pool = BowlPool(p, np.full(p.n, 0.5))
    x0 = p.to_x(np.full(p.n, 0.4))
    optimize(p, "pattern", pool, [0], [x0], max_evals=4, options={"init_delta": delta, "init_rho": rho})
    du = p.to_u(pool.requests[1]) - p.to_u(pool.requests[0])
    assert np.count_nonzero(np.abs(du) > 1e-12) == 1
    assert np.max(np.abs(du)) == pytest.approx(delta * rho, rel=1e-9)      # to rounding of to_x/to_u


def test_a_method_started_where_no_ball_is_legal_finds_its_way_back():
    p = paper_problem()
    u0 = np.full(p.n, 0.5)
    u0[0] = 1.0                                        # no legal ball at the start
    pool = BowlPool(p, np.full(p.n, 0.5))
    res = optimize(p, "pattern", pool, [0], [p.to_x(u0)], max_evals=400)
    assert res.best.best.feasible and res.best.best.carry_m > 199.0


@pytest.mark.parametrize("method", METHODS)
def test_concurrent_starts_give_what_each_start_gives_alone(method):
    """Starts share the pool and run in threads; none may draw from another's random numbers."""
    p = paper_problem()
    x0 = [np.array([v.guess for v in p.variables]), p.random_start(np.random.default_rng(3))]
    both = optimize(p, method, BowlPool(p, np.full(p.n, 0.5)), [0, 1], x0, max_evals=300)
    for k in (0, 1):
        alone = optimize(p, method, BowlPool(p, np.full(p.n, 0.5)), [k], [x0[k]], max_evals=300)
        assert both.starts[k].best.x == alone.starts[0].best.x
        assert both.starts[k].trace == alone.starts[0].trace


def test_spread_over_starts_is_min_max_of_the_bests():
    p = paper_problem()
    pool = BowlPool(p, np.full(p.n, 0.5))
    x0 = [np.array([v.guess for v in p.variables]), p.random_start(np.random.default_rng(3))]
    res = optimize(p, "cma", pool, [0, 1], x0, max_evals=3000)
    sp = spread(res, p)
    carries = [s.best.carry_m for s in res.starts]
    assert sp["carry_m"] == [min(carries), max(carries)]
    assert sp["carry_m"][1] - sp["carry_m"][0] < 0.05         # both starts reach the one optimum
    assert set(sp) == {"carry_m", "objective_m", *(v.key for v in p.variables)}


# ----------------------------------------------------------------------------------------------
# the real problem: determinism, Dask, resume, result file

BUDGET = 8                                # evaluations per test run: seconds, not minutes


@pytest.fixture(scope="module")
def local_run():
    from golfsim.orchestration.optimize.pool import LocalPool
    p = paper_problem()
    pool = LocalPool({})
    try:
        x0 = np.array([v.guess for v in p.variables])
        yield p, x0, optimize(p, "cma", pool, [0], [x0], max_evals=BUDGET)
    finally:
        pool.close()


def test_a_local_dask_cluster_reaches_the_same_result_as_the_in_process_run(local_run):
    from golfsim.orchestration.optimize.pool import DaskPool
    p, x0, ref = local_run
    pool = DaskPool({}, n_workers=2)
    try:
        assert pool.n_workers == 2
        res = optimize(p, "cma", pool, [0], [x0], max_evals=BUDGET)
    finally:
        pool.close()
    assert res.best.best.x == ref.best.best.x                    # bit for bit: evaluations are deterministic
    assert res.best.best.objective_m == ref.best.best.objective_m
    assert res.evaluations == ref.evaluations == BUDGET


def _optimize_argv(out, *extra, method="cma"):
    return ["optimize", "--workers", "1", "--method", method, "--x0", "paper", "--max-evals", str(BUDGET),
            "--quiet", "--out", str(out), *extra]


def test_resume_after_ctrl_c_reaches_the_uninterrupted_result(tmp_path):
    # the pattern search scores one point at a time: the checkpoint grows while the run goes on
    ref_out, out, ckpt = tmp_path / "ref.toml", tmp_path / "r.toml", tmp_path / "r.ckpt.json"
    # the golfer's internal steps capped at 2 us (~10x slower swings, the same problem for all three
    # runs) so that the interrupt surely lands mid-run, however fast an evaluation is
    slow = ("--set", "golfer.solver_max_step=2e-6")
    assert main(_optimize_argv(ref_out, "--no-log", *slow, method="pattern")) == 0
    ref = tomllib.loads(ref_out.read_text())["optimize"]
    proc = subprocess.Popen(preexec_fn=default_sigint, args=[sys.executable, "-m", "golfsim.orchestration.cli.main",
                             *_optimize_argv(out, "--no-log", *slow, method="pattern")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while time.monotonic() - t0 < 60:          # interrupt once a few evaluations are checkpointed
        if ckpt.exists() and len(ckpt.read_text().splitlines()) >= 3:      # header + 2 evaluations
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert str(ckpt) in err and "--resume" in err and "Traceback" not in err
    saved = len(ckpt.read_text().splitlines()) - 1
    assert 2 <= saved < BUDGET
    assert main(_optimize_argv(out, "--no-log", *slow, "--resume", "--checkpoint", str(ckpt), method="pattern")) == 0
    meta = tomllib.loads(out.read_text())["optimize"]
    assert meta["swings_from_checkpoint"] == saved
    assert meta["swings_simulated"] + saved == ref["swings_simulated"]
    for k in ("objective_m", "evaluations", "best_found_at_evaluation"):
        assert meta[k] == ref[k], k
    assert {k: v["value"] for k, v in meta["variables"].items()} == {k: v["value"] for k, v in ref["variables"].items()}


def test_the_result_file_reproduces_its_swing_with_golfsim_swing(tmp_path, capsys):
    out = tmp_path / "best.toml"
    argv = _optimize_argv(out)
    argv[argv.index("paper")] = "current"               # near the default swing: a sound drive
    assert main(argv) == 0
    capsys.readouterr()
    doc = tomllib.loads(out.read_text())
    meta = doc["optimize"]
    assert meta["method"] == "cma" and meta["seed"] == 0 and meta["evaluations"] == BUDGET
    assert meta["settings"]["sim_length_s"] == SWING_MAX_S
    assert set(doc["golfer"]) >= set(TABLE8)
    assert (tmp_path / "best.mcap").stat().st_size > 0                # the best swing's log
    assert main(["swing", "--params", str(out), "--json", "--log", str(tmp_path / "again.mcap")]) == 0
    again = json.loads(capsys.readouterr().out)
    for k, v in meta["launch"].items():                               # exactly: same swing, same strike
        assert again[k] == v, k


# ----------------------------------------------------------------------------------------------
# bad input

@pytest.mark.parametrize("extra, needle", [
    (["--method", "newton"], "invalid choice"),
    (["--vary", "golfer.hub_height=1.3:1.2"], "lower bound"),
    (["--vary", "golfer.hub_hieght=1.2:1.3"], "did you mean hub_height"),
    (["--vary", "golfer.hub_height=1.2"], "COMPONENT.NAME=LO:HI"),
    (["--vary", "golfer.hub_height=0.1:1.3"], "accepts hub_height only within"),
    (["--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"], "cannot reach the Dask scheduler"),
    (["--resume"], "--resume needs --checkpoint"),
    (["--max-evals", "0"], "at least 1"),
    (["--set", "golfer.no_such=1"], "no parameter 'no_such'"),
    (["--method", "cma", "--init-delta", "0.1"], "sets the pattern search"),
    (["--popsize", "8"], "the pattern search has none"),
    (["--init-delta", "1.5"], "in (0, 1]"),
    (["--init-rho", "1"], "below 1"),
    (["--init-rho", "0"], "--init-rho"),
])
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys, extra, needle):
    argv = ["optimize", "--quiet", "--workers", "1", "--out", str(tmp_path / "r.toml"), *extra]
    try:
        code = main(argv)
    except SystemExit as e:
        code = e.code
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1 and "Traceback" not in err, err


def test_a_checkpoint_from_another_problem_is_refused(tmp_path, capsys):
    ckpt = tmp_path / "other.ckpt.json"
    from golfsim.orchestration.optimize.run import CHECKPOINT_VERSION
    ckpt.write_text(json.dumps({"version": CHECKPOINT_VERSION, "fingerprint": "0123456789abcdef"}) + "\n")
    code = main(_optimize_argv(tmp_path / "r.toml", "--resume", "--checkpoint", str(ckpt)))
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert "from another problem" in err and len(err.splitlines()) == 1


def test_a_checkpoint_of_other_model_builds_says_which(tmp_path, capsys):
    """A checkpoint written by other builds of the FMUs (their GUIDs in its header) is refused naming
    the component and both GUIDs; the advice is to start afresh, not to give the checkpoint's settings."""
    ckpt = tmp_path / "rebuilt.ckpt.json"
    from golfsim.orchestration.optimize.run import CHECKPOINT_VERSION
    old = "{00000000-0000-5000-8000-000000000000}"
    ckpt.write_text(json.dumps({"version": CHECKPOINT_VERSION, "fingerprint": "0123456789abcdef",
                                "models": {"golfer": old}}) + "\n")
    code = main(_optimize_argv(tmp_path / "r.toml", "--resume", "--checkpoint", str(ckpt)))
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert f"golfer {old} -> {{" in err and "--force" in err and len(err.splitlines()) == 1, err

