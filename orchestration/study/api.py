"""The study's library API: ``run(StudyConfig(...))`` sets up the folder, the session, the design and
the pool, runs (or resumes) the study and writes its output; the command line (``golfsim study``)
only parses its arguments into a ``StudyConfig`` and prints the ``StudyOutcome``.

    from golfsim.orchestration import study
    out = study.run(study.StudyConfig(preset="head-mass", max_evals=200, workers=2, out=Path("hm")))
    out.result.results["p0"].opt["carry_m"]
"""
from __future__ import annotations

import math
import os
import shlex
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from golfsim.orchestration.study.design import check_limits, make_design
from golfsim.orchestration.study.factors import StudyError, check_factor, parse_vary
from golfsim.orchestration.study.folder import check_no_links, force_clean, write_text

DEFAULT_MAX_EVALS = 800        # docs/optimisation.md: a re-optimisation from an optimum meets the 1 cm rule in 650-1000

#: the ready-made studies (paper §1.1's questions); each a design with the golfer's own club at its centre
PRESETS = {
    "head-mass": {"vary": ["club.head_mass=0.180:0.220:5"], "offsets_mm": [],
                  "doc": "clubhead mass 180-220 g (the club's 200 g at the centre)"},
    "com": {"vary": ["club.com_depth=0.03042,0.04042,0.05042", "club.com_height=0.0082,0.0132,0.0182"],
            "offsets_mm": [], "doc": "clubhead centre of mass 10 mm nearer/farther behind the face and 5 mm lower/higher "
                                     "(3 x 3 grid; the club's own CoM at the centre)"},
    "moi": {"vary": ["club.head_I[2,2]=3.4e-4:5.0e-4:5"], "offsets_mm": [-20.0, -10.0, 10.0, 20.0],
            "doc": "clubhead moment of inertia about the vertical axis 3400-5000 g cm2 (the triangle inequality caps "
                   "it at Ixx + Izz = 5200), each swing also struck 10 and 20 mm toward the heel and the toe"},
    "shaft-length": {"vary": ["club.shaft_length=1.1049:1.1557:5"], "offsets_mm": [],
                     "doc": "shaft 43.5-45.5 in (the club's 44.5 in at the centre)"},
    "loft": {"vary": ["club.loft=0.1308997:0.2356194:5"], "offsets_mm": [],
             "doc": "the driver's static loft 7.5-13.5 deg (the club's 10.5 deg at the centre; golfsim fit's club studies)"},
    "shaft-stiffness": {"vary": ["club.EI_scale=0.8:1.2:5"], "offsets_mm": [],
                        "doc": "the shaft's bending stiffness EI scaled by 0.8-1.2"},
}


@dataclass
class StudyConfig:
    """One study. ``vary`` (one or two ``COMP.NAME=LO:HI:N`` / ``COMP.NAME=V1,V2,...``) or ``preset``;
    ``params``: the golfer's (and club's) fixed parameters, {component: {name: value}}; ``out``: the
    folder (default logs/study-<time>); the rest as ``golfsim study``'s options, with its defaults."""

    vary: list[str] = field(default_factory=list)
    preset: str | None = None
    params: dict = field(default_factory=dict)
    max_evals: int = DEFAULT_MAX_EVALS
    seed: int = 0
    noise_starts: int = 2
    noise_at_ends: bool = True
    offsets_mm: list[float] | None = None       # None: the preset's (else none)
    sim_length_s: float | None = None            # None: Table 8's default
    workers: int | None = None                   # None: the local cores (1: in this process)
    scheduler: str | None = None
    connect_timeout_s: float = 10.0
    out: Path | None = None
    resume: bool = False
    force: bool = False
    allow_large: bool = False
    command: str = ""                            # the command line, recorded in study.toml


@dataclass
class StudyOutcome:
    out: Path
    result: object                               # StudyResult
    files: dict = field(default_factory=dict)
    pool: str = ""
    interrupted: bool = False
    terminated: bool = False
    removed: list = field(default_factory=list)  # --force: the files of the earlier study removed


def settings_of(c: StudyConfig) -> dict:
    """What makes the study (compared on --resume; written to study.toml)."""
    from golfsim.orchestration.study.design import NOISE_PERTURBATION
    from golfsim.orchestration.study.runner import METHOD
    return {"vary": list(c.vary), "preset": c.preset or "", "max_evals": c.max_evals, "seed": c.seed,
            "noise_starts": c.noise_starts, "noise_at_ends": c.noise_at_ends, "noise_perturbation": NOISE_PERTURBATION,
            "offsets_mm": [float(o) for o in c.offsets_mm or []], "sim_length_s": c.sim_length_s, "method": METHOD}


def _no_none(d: dict) -> dict:
    """The dict without its None values (TOML has no null; a missing key reads back as absent)."""
    return {k: _no_none(v) if isinstance(v, dict) else v for k, v in d.items() if v is not None}


def _git_commit() -> dict:
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {}
    if head.returncode != 0:
        return {}
    return {"git_commit": head.stdout.strip(), "git_dirty": bool(dirty.stdout.strip())}


def golfer_identity(doc: dict) -> str:
    """Which golfer a study ran on, for its findings: the golfer FMU's GUID (it digests the model's
    sources and its parameter file, so the default swing too), the fixed-parameter overrides and the
    git commit, from the study.toml's data."""
    v = doc.get("versions", {})
    params = doc.get("params", {})
    n = sum(len(p) for p in params.values() if isinstance(p, dict))
    commit = str(v.get("git_commit", ""))[:10] + (" + uncommitted changes" if v.get("git_dirty") else "")
    return (f"golfer FMU {v.get('models', {}).get('golfer', '?')}, "
            + (f"{n} fixed parameter(s) set (study.toml [params])" if n else "its own parameters and default swing")
            + (f", git {commit}" if commit else ""))


def read_study_toml(path: Path) -> dict:
    """A study.toml as data (the safe reader: a regular file of bounded size)."""
    from golfsim.cosim.safefile import InputFileError, parse_toml, read_text
    try:
        data = parse_toml(read_text(path, "study.toml", max_bytes=4 * 2**20), str(path))
    except InputFileError as e:
        raise StudyError(str(e)) from None
    if not isinstance(data.get("study"), dict) or "vary" not in data["study"]:
        raise StudyError(f"{path}: no [study] table with 'vary': give the study.toml a golfsim study wrote")
    return data


def check_config(c: StudyConfig) -> None:
    """StudyError for a config no study can run (the same rules as the command line's)."""
    def whole(name: str, v, lo: int) -> None:
        if not (isinstance(v, int) and not isinstance(v, bool) and v >= lo):
            raise StudyError(f"{name} = {v!r}: give a whole number of at least {lo}")
    whole("max_evals", c.max_evals, 1)
    whole("seed", c.seed, 0)
    whole("noise_starts", c.noise_starts, 2)
    if c.workers is not None:
        whole("workers", c.workers, 1)
        if c.scheduler is None:                       # refused before study.toml is written
            from golfsim.orchestration.optimize.pool import PoolError, check_local_workers
            try:
                check_local_workers(c.workers)
            except PoolError as e:
                raise StudyError(str(e)) from None
    if c.preset is not None and c.preset not in PRESETS:
        raise StudyError(f"preset {c.preset!r}: choose one of {', '.join(PRESETS)}")
    if not (isinstance(c.vary, list) and all(isinstance(v, str) for v in c.vary)):
        raise StudyError("vary: give a list of 'COMPONENT.NAME=LO:HI:N' texts")
    for o in c.offsets_mm or []:
        if not (isinstance(o, (int, float)) and not isinstance(o, bool) and math.isfinite(o) and 0 < abs(o) <= 40):
            raise StudyError(f"offset {o!r} mm: an offset must be a non-zero number within ±40 mm of the face centre")
    if c.sim_length_s is not None and not (isinstance(c.sim_length_s, (int, float)) and math.isfinite(c.sim_length_s)
                                           and c.sim_length_s > 0):
        raise StudyError(f"sim_length_s = {c.sim_length_s!r}: give a positive number of seconds")


def _resolve(c: StudyConfig) -> None:
    if c.preset and not c.vary:          # a preset with vary given (a study.toml's) only names the study
        c.vary = list(PRESETS[c.preset]["vary"])
        if c.offsets_mm is None:
            c.offsets_mm = list(PRESETS[c.preset]["offsets_mm"])
    if not c.vary:
        raise StudyError("nothing to vary: give --vary COMPONENT.NAME=LO:HI:N (or a list V1,V2,...), --preset NAME "
                         f"({', '.join(PRESETS)}) or --from STUDY.toml")
    c.offsets_mm = [float(o) for o in c.offsets_mm or []]
    if len(c.vary) > 2:
        raise StudyError(f"--vary given {len(c.vary)} times: a study varies one parameter or a grid of two")
    if c.sim_length_s is None:
        from golfsim.orchestration.drive.system import SWING_MAX_S
        c.sim_length_s = SWING_MAX_S


def resume_differences(old_settings: dict, settings: dict, old_params: dict, params: dict,
                       old_models: dict | None, models: dict) -> list[str]:
    """What makes a study folder another study than the one asked to resume, in words: the models' builds
    (FMU GUIDs, which digest their sources) first, then the settings and the fixed parameters that differ."""
    from golfsim.orchestration.optimize.pool import rebuilt
    out = []
    if old_models != models:
        out.append("the FMUs were rebuilt from other sources since: " + rebuilt(old_models, models))
    keys = [k for k in sorted(set(old_settings) | set(settings)) if old_settings.get(k) != settings.get(k)]
    if keys:
        out.append("other settings: " + ", ".join(f"{k} {old_settings.get(k)!r} -> {settings.get(k)!r}" for k in keys))
    if old_params != params:
        out.append("other fixed parameters (--params/--set)")
    return out


def run(c: StudyConfig, on_progress=None) -> StudyOutcome:
    """The whole study (see the module docstring). StudyError: bad input (one line for the user)."""
    from golfsim.orchestration.drive.logpath import default_log_dir
    from golfsim.orchestration.drive.session import DriveError, _versions
    from golfsim.orchestration.optimize.pool import DaskPool, LocalPool, PoolError, models_of
    from golfsim.orchestration.optimize.run import ProblemError, paper_problem
    from golfsim.orchestration.study.measure import StudySession
    from golfsim.orchestration.study.report import write_all
    from golfsim.orchestration.study.runner import Study

    check_config(c)
    _resolve(c)
    out = Path(c.out) if c.out else default_log_dir() / time.strftime("study-%Y%m%d-%H%M%S")
    parsed = [parse_vary(v) for v in c.vary]
    keys = [k for k, _ in parsed]
    if len(set(keys)) != len(keys):
        raise StudyError(f"--vary {keys[0]} given twice: give each parameter once")
    n_points = math.prod(len(v) for _, v in parsed)
    n_ends = 0 if not c.noise_at_ends else sum(2 if len(v) > 2 else 1 for _, v in parsed)
    check_limits(n_points, c.noise_starts, n_points + c.noise_starts * (1 + n_ends), c.allow_large)
    base = {comp: dict(v) for comp, v in (c.params or {}).items()}
    optimised = {v.key for v in paper_problem().variables}
    for k in keys:
        if k in optimised:
            raise StudyError(f"--vary {k}: it is one of Table 8's variables the golfer optimises at every point; "
                             "vary a club (or other fixed) parameter")
        comp, name = k.split(".", 1)
        if name in base.get(comp, {}):
            raise StudyError(f"--vary {k}: the parameter is also fixed by --params/--set; leave one out")
    if out.exists() and not out.is_dir():
        raise StudyError(f"--out {out} is a file, not a folder: choose a folder")
    toml_path = out / "study.toml"
    if c.resume and not toml_path.is_file():
        raise StudyError(f"--resume: {out} holds no study.toml, so there is no study to continue: give the --out folder "
                         "of the interrupted study, or start this one without --resume")
    if out.exists():
        check_no_links(out)
    try:
        session = StudySession(base)
    except DriveError as e:
        raise StudyError(str(e)) from None
    pool = None
    removed: list = []
    try:
        factors = [check_factor(session, k, vals, base) for k, vals in parsed]
        c.vary = [f.spec() for f in factors]          # canonical: the exact values
        settings = settings_of(c)
        models = models_of(session)
        if out.exists() and any(out.iterdir()):
            if c.resume:
                old = read_study_toml(toml_path)
                old_s = {k: v for k, v in old["study"].items() if k in settings}
                old_models = old.get("versions", {}).get("models")
                differs = resume_differences(old_s, settings, old.get("params", {}), base, old_models, models)
                if differs:
                    built = old_models != models
                    raise StudyError(f"--resume: {toml_path} is another study ({'; '.join(differs)}); "
                                     + ("its points came from other builds of the models, and one study's points "
                                        "come from one build: start it afresh with --force, or in another --out folder"
                                        if built else
                                        "resume it with 'golfsim study --out DIR --resume' alone, or start a new "
                                        "one in another --out folder"))
            elif not c.force:
                raise StudyError(f"--out {out} exists and is not empty: continue it with --resume, choose another "
                                 "folder, or add --force to start afresh (it removes only a study's own files)")
            else:
                removed = force_clean(out)
        out.mkdir(parents=True, exist_ok=True)
        command = c.command or "golfsim study " + " ".join(f"--vary {shlex.quote(v)}" for v in c.vary)
        reproduce = ("golfsim study " + " ".join(f"--vary {shlex.quote(v)}" for v in c.vary)
                     + f" --max-evals {c.max_evals} --seed {c.seed} --noise-starts {c.noise_starts}"
                     + (f" --offsets={','.join(f'{o:g}' for o in c.offsets_mm)}" if c.offsets_mm else ""))
        import tomli_w
        doc = {"study": {"command": command, "equivalent": reproduce, **settings},
               "params": base, "versions": {**_git_commit(), **_versions(), "models": models}}
        header = ("# golfsim study. `golfsim study --from THIS_FILE --out NEW_DIR` runs it again (the same design,\n"
                  "# settings and golfer parameters); `golfsim study --out THIS_DIR --resume` continues it.\n")
        earlier_s, earlier_pool = 0.0, ""  # wall time and pool of the earlier invocations of a resumed study
        if c.resume:
            old_doc = read_study_toml(toml_path)
            old_run = old_doc.pop("run", {})
            earlier_s = float(old_run.get("wall_s_total", old_run.get("wall_s", 0.0)))
            earlier_pool = str(old_run.get("pools", old_run.get("pool", "")))
            doc = old_doc                 # the study as it was started (its command, versions); [run] is redone
            command = doc["study"].get("command", command)
        else:
            write_text(toml_path, header + tomli_w.dumps(_no_none(doc)))
        design = make_design(factors, c.noise_starts, c.seed, c.noise_at_ends)
        try:
            if c.scheduler:
                pool = DaskPool(base, n_workers=c.workers or 1, address=c.scheduler,
                                connect_timeout_s=c.connect_timeout_s)
            elif (c.workers or os.cpu_count() or 1) > 1:
                pool = DaskPool(base, n_workers=c.workers or os.cpu_count() or 1)
            else:
                pool = LocalPool(base)
        except PoolError as e:
            raise StudyError(str(e)) from None
        study = Study(design, base, out, pool, session, models, c.max_evals, [o / 1000.0 for o in c.offsets_mm],
                      c.sim_length_s, on_progress)
        try:
            res = study.run(resume=c.resume)
        except ProblemError as e:
            raise StudyError(str(e)) from None
        total_s = earlier_s + res.wall_s
        pools = pool.description if not earlier_pool or earlier_pool == pool.description else \
            f"{earlier_pool}; resumed on {pool.description}"
        if res.interrupted:
            doc["run"] = {"interrupted": True, "wall_s": res.wall_s, "wall_s_total": total_s,
                          "evaluations": res.evaluations, "pool": pool.description, "pools": pools}
            write_text(toml_path, header + tomli_w.dumps(_no_none(doc)))
            return StudyOutcome(out, res, {}, pool.description, True, res.terminated, removed)
        meta = {"command": command, "preset": c.preset, "max_evals": c.max_evals, "pool": pools,
                "wall_s_total": total_s, "resumed": bool(c.resume), "golfer": golfer_identity(doc)}
        paths = write_all(res, out, meta)
        doc["run"] = {"wall_s": res.wall_s, "wall_s_total": total_s, "evaluations": res.evaluations,
                      "swings_simulated": res.swings_simulated, "pool": pool.description, "pools": pools,
                      "noise_floor": {k: v for k, v in res.floors.items() if math.isfinite(v)}}
        write_text(toml_path, header + tomli_w.dumps(_no_none(doc)))
        return StudyOutcome(out, res, paths, pool.description, False, False, removed)
    finally:
        if pool is not None:
            pool.close()
        session.close()
