"""``golfsim study``: club design studies (golfsim.orchestration.study, docs/study.md) as a command.

    golfsim study --vary club.head_mass=0.180:0.220:5 [--vary ...] [--params GOLFER.toml] [--max-evals N]
                  [--workers N] [--scheduler ADDRESS] [--out DIR] [--resume]
    golfsim study --preset head-mass|com|moi|shaft-length|shaft-stiffness [--out DIR]
    golfsim study --from DIR/study.toml [--out NEW_DIR]        # the same study again
    golfsim study --out DIR --resume                            # continue an interrupted one

This module parses the arguments into a ``StudyConfig`` (a ``--from``/``--resume`` file field by
field with the same validators as the flags), calls ``study.run`` and prints the outcome. An
explicit flag that differs from a ``--from`` file wins, and a line says so; with ``--resume`` it is
refused (a study continues only as it was started).
"""
from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path

EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


def _merge(a, saved: dict, resume_only: bool) -> dict:
    """The saved study with the explicit flags: a differing flag wins with a line (--from) or is
    refused (--resume)."""
    from golfsim.orchestration.errors import UsageError
    flags = {"max_evals": a.max_evals, "seed": a.seed, "noise_starts": a.noise_starts, "offsets_mm": a.offsets,
             "sim_length_s": a.sim_length}
    from golfsim.orchestration.study.study_file import FIELDS
    names = {k: f for k, (f, _) in FIELDS.items()}
    for key, given in flags.items():
        if given is None:
            continue
        if key in saved and saved[key] != given:
            if resume_only:
                raise UsageError(f"--resume: {names[key]} {given} differs from the study's {key} = {saved[key]} "
                                 f"(study.toml): a study continues as it was started; leave out {names[key]}")
            print(f"golfsim study: {names[key]} {given} overrides the file's {key} = {saved[key]}", file=sys.stderr)
        saved[key] = given
    return saved


def config_from_args(a):
    """The ``StudyConfig`` of the parsed arguments."""
    from golfsim.orchestration.cli.params import parameter_overrides
    from golfsim.orchestration.errors import UsageError
    from golfsim.orchestration.study import StudyConfig
    from golfsim.orchestration.study.study_file import config_from_file
    saved = None
    out = Path(a.out) if a.out else None
    if a.from_file:
        if a.vary or a.preset:
            raise UsageError("--from runs the study its file describes: leave out --vary/--preset")
        saved = _merge(a, config_from_file(Path(a.from_file), "--from"), False)
    elif a.resume and not a.vary and not a.preset:
        if out is None:
            raise UsageError("--resume needs --out DIR, the folder of the interrupted study (with its study.toml)")
        if not (out / "study.toml").is_file():
            raise UsageError(f"--resume: {out} holds no study.toml, so there is no study to continue: give the --out "
                             "folder of the interrupted study, or start this one without --resume")
        saved = _merge(a, config_from_file(out / "study.toml", "--resume"), True)
    if saved is not None:
        if a.params or a.set:
            raise UsageError("--from/--resume take the golfer's parameters from study.toml: leave out --params/--set")
        kw = saved
    else:
        if a.preset and a.vary:
            raise UsageError(f"--preset {a.preset} sets the varied parameters; leave out --vary (or give --vary alone)")
        kw = {"vary": list(a.vary), "preset": a.preset, "params": parameter_overrides(a)}
        for key, v in (("max_evals", a.max_evals), ("seed", a.seed), ("noise_starts", a.noise_starts),
                       ("offsets_mm", a.offsets), ("sim_length_s", a.sim_length)):
            if v is not None:
                kw[key] = v
    argv_text = "golfsim study " + " ".join(shlex.quote(v) for v in sys.argv[2:])
    return StudyConfig(**kw, workers=a.workers, scheduler=a.scheduler, connect_timeout_s=a.connect_timeout, out=out,
                       resume=a.resume, force=a.force, allow_large=a.allow_large, command=argv_text)


def _bars():
    """The progress bars, drawn from the study's first progress report on (not before its checks: a
    refused --resume or a bad --out prints its one line alone); the list is filled then, for closing."""
    bars: list = []

    def on_progress(st) -> None:
        if not bars:
            from tqdm import tqdm
            bars.append(tqdm(total=len(st.design.jobs), unit="point", file=sys.stderr, position=0, desc="study points",
                             dynamic_ncols=True))
            bars.append(tqdm(total=len(st.design.jobs) * st.max_evals, unit="eval", file=sys.stderr, position=1,
                             desc="evaluations", dynamic_ncols=True, smoothing=0.05))
        pbar, ebar = bars
        pbar.total = len(st.design.jobs)
        ebar.total = len(st.design.jobs) * st.max_evals
        pbar.update(len(st.results) - pbar.n)
        ebar.update(sum(st.evals.values()) - ebar.n)
        running = [n for n in st.runs if n not in st.results]
        pbar.set_postfix({"running": ",".join(running[-3:])}, refresh=False)
    return bars, on_progress


def cmd_study(a) -> int:
    from golfsim.orchestration import study
    from golfsim.orchestration.errors import UsageError
    config = config_from_args(a)
    bars, on_progress = ([], None) if a.quiet else _bars()
    try:
        outcome = study.run(config, on_progress)
    except study.StudyError as e:
        raise UsageError(str(e)) from None
    finally:
        for b in bars:
            b.close()
    if outcome.removed:
        print(f"golfsim study: --force removed {len(outcome.removed)} files of the earlier study in {outcome.out} "
              "(nothing else)", file=sys.stderr)
    res = outcome.result
    if outcome.interrupted:
        what = "terminated" if outcome.terminated else "interrupted"
        print(f"golfsim study: {what} after {res.evaluations} evaluations ({len(res.results)} of "
              f"{len(res.design.jobs)} optimisations finished); saved in {outcome.out}. Continue with "
              f"'golfsim study --out {shlex.quote(str(outcome.out))} --resume'", file=sys.stderr)
        return EXIT_TERMINATED if outcome.terminated else EXIT_INTERRUPTED
    if a.json:
        from golfsim.orchestration.cli.output import json_text
        print(json_text(summary(outcome)))
        return 0
    design, fl = res.design, res.floors
    print(f"golfsim study: {', '.join(f.key for f in design.factors)} ({len(design.point_jobs())} points, "
          f"{res.evaluations} evaluations, {res.wall_s:.0f} s, {outcome.pool})")
    head = "  " + "  ".join(f"{f.key:>16s}" for f in design.factors)
    print(head + f"  {'carry re-opt':>12s} {'same':>8s} {'fixed':>8s} {'speed re-opt':>12s} {'same':>7s} {'fixed':>7s}"
                 "  stopped")
    nan = float("nan")
    for j in design.point_jobs():
        r = res.results[j.name]
        vals = "  ".join(f"{j.values[f.key]:16.5g}" for f in design.factors)
        c = [_num((getattr(r, k) or {}).get("carry_m", nan)) for k in ("opt", "same", "fixed")]
        s = [_num((getattr(r, k) or {}).get("clubhead_speed_mps", nan)) for k in ("opt", "same", "fixed")]
        print(f"  {vals}  {c[0]:12.2f} {c[1]:8.2f} {c[2]:8.2f} {s[0]:12.2f} {s[1]:7.2f} {s[2]:7.2f}"
              f"  {r.stopped.split(':')[0]}{'  (centre)' if j.name == design.centre else ''}")
    from golfsim.orchestration.study.runner import pooled_locations
    if "carry_m" in fl:
        print(f"  noise floor (spread of the centre's {int(fl['starts'])} re-optimisations): carry "
              f"{fl['carry_m']:.3g} m, clubhead speed {fl['clubhead_speed_mps']:.3g} m/s; pooled sd over "
              f"{pooled_locations(res.noise)} of {len(res.noise)} locations: carry {res.pooled_sd.get('carry_m', nan):.3g} m")
    else:
        print("  noise floor: fewer than 2 of the centre's starts found a legal swing (no floor, no trend claimed)")
    for k in ("csv", "findings", "html"):
        print(f"  {k:<10s}{outcome.files[k]}")
    return 0


def _num(v) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return float("nan")


def summary(outcome) -> dict:
    res = outcome.result
    return {"out": str(outcome.out), "wall_s": res.wall_s, "evaluations": res.evaluations,
            "swings_simulated": res.swings_simulated, "pool": outcome.pool, "noise_floor": res.floors,
            "noise": res.noise, "pooled_sd": res.pooled_sd,
            "points": {n: {"values": r.values, "role": r.role, "objective_m": r.objective_m,
                           **{f"{k}_carry_m": (getattr(r, k) or {}).get("carry_m") for k in ("opt", "same", "fixed")},
                           **{f"{k}_clubhead_speed_mps": (getattr(r, k) or {}).get("clubhead_speed_mps")
                              for k in ("opt", "same", "fixed")},
                           "evaluations": r.evaluations, "stopped": r.stopped}
                       for n, r in res.results.items()},
            "files": {k: str(v) for k, v in outcome.files.items()}}


def add_parser(sub) -> None:
    from golfsim.orchestration.cli.argtypes import for_argparse, integer, number, scheduler_address
    from golfsim.orchestration.cli.params import parse_set
    from golfsim.orchestration.drive.system import SWING_MAX_S
    from golfsim.orchestration.study import DEFAULT_MAX_EVALS, PRESETS
    p = sub.add_parser("study", help="club design study: a sweep of club parameters, the golfer re-optimised at each")
    p.add_argument("--vary", action="append", default=[], metavar="COMPONENT.NAME=LO:HI:N|V1,V2,...",
                   help="a varied parameter (FMU parameter, or club.EI_scale, club.com_depth, club.com_height); "
                        "twice for a grid")
    p.add_argument("--preset", choices=list(PRESETS), help="a ready-made study: " + "; ".join(
        f"{k}: {v['doc']}" for k, v in PRESETS.items()))
    p.add_argument("--from", dest="from_file", metavar="STUDY.toml", help="run the study a study.toml describes "
                   "(an explicit flag overrides its field, with a line saying so)")
    p.add_argument("--params", metavar="FILE", help="the golfer's (and club's) fixed parameters: .ssv or TOML")
    p.add_argument("--set", action="append", type=parse_set, metavar="COMPONENT.NAME=VALUE",
                   help="fix a parameter for every point (repeatable)")
    p.add_argument("--max-evals", type=integer(1, 10**9, "count"), default=None,
                   help=f"evaluations per optimisation (default {DEFAULT_MAX_EVALS})")
    p.add_argument("--workers", type=integer(1, 10**9, "count"), default=None,
                   help="parallel workers (default: the local cores; 1 = in this process; locally at most 4 per "
                        "core, GOLFSIM_MAX_LOCAL_WORKERS=N allows more)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", type=scheduler_address,
                   help="run the evaluations on this Dask cluster (a network you trust: Dask's protocol unpickles "
                        "what the scheduler sends; docs/hardening.md)")
    p.add_argument("--connect-timeout", type=number(0, math.inf, True, "value (s)"), default=10.0,
                   help="s to reach the scheduler (default 10)")
    p.add_argument("--seed", type=integer(0, 2**32 - 1, "seed"), default=None,
                   help="seed of the pattern search and the noise starts (default 0)")
    p.add_argument("--noise-starts", type=integer(2, 10**6, "count (at least 2)"), default=None,
                   help="further starts at the centre and at each end (>= 2, default 2; their spread is the noise floor)")
    from golfsim.orchestration.study.study_file import offsets_mm
    p.add_argument("--offsets", type=for_argparse(offsets_mm), default=None,
                   metavar="MM,MM,...", help="also strike each swing this far toward the toe (negative: heel), mm, "
                                             "e.g. --offsets=-20,-10,10,20")
    p.add_argument("--sim-length", type=number(0, math.inf, True, "value (s)"), default=None, metavar="S",
                   help=f"Table 8's simLength (default {SWING_MAX_S} s)")
    p.add_argument("--out", metavar="DIR", help="output folder (default logs/study-<time>)")
    p.add_argument("--resume", action="store_true", help="continue the study in --out DIR")
    p.add_argument("--force", action="store_true", help="start afresh in the --out DIR of an earlier study (removes "
                   "only that study's own files)")
    p.add_argument("--allow-large", action="store_true", help="lift the limits on design points, noise starts and "
                   "output size (docs/study.md, Limits)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_study)

