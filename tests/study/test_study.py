"""``golfsim study`` (orchestration/study/): the mechanics on tiny studies — resume gives the same
table, the same swing at the centre is the centre's optimum, a Dask scheduler gives the local
workers' result, Ctrl-C then --resume — and the physics a club study rests on, checked against
physics: at the same swing a heavier head gives a higher smash factor (and at a fixed delivery the
1-D collision's ratio); at the same grip motion a longer shaft gives a higher clubhead speed (the
rigid-body increment exactly), and so it does with the same activations in the whole swing; a larger
moment of inertia about the vertical axis reduces the ball-speed loss and the sidespin of a heel or
toe strike (against the effective-mass collision).

The tiny studies use a handful of evaluations per point: they test the machinery, not optima.
"""
from __future__ import annotations

import csv
import math
import shutil

import numpy as np
import pytest
from numpy.testing import assert_allclose

from golfsim.orchestration.cli.main import main

pytestmark = pytest.mark.slow        # subprocess drives, optimisations: the full suite only (README)

#: a 2-point head-mass study; the centre (index (2 - 1) // 2 = 0) is the golfer's own 200 g club
TINY = ["study", "--vary", "club.head_mass=0.2,0.205", "--max-evals", "6", "--quiet"]
BALL_MASS_KG = 0.04593          # fmus/impact/model.toml ball_mass (USGA minimum-weight ball)


def read_table(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def local_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("study") / "local"
    assert main(TINY + ["--workers", "1", "--out", str(out)]) == 0
    return out


def test_outputs(local_study):
    for name in ("study.csv", "study.toml", "findings.md", "findings.html", "carry_speed_club_head_mass.png",
                 "delivery_club_head_mass.png", "logs/p0.mcap", "logs/p0-same.mcap", "logs/p0-fixed.mcap",
                 "logs/p1.mcap", "logs/p1-same.mcap", "logs/p1-fixed.mcap"):
        assert (local_study / name).is_file(), name
    from golfsim.cosim.mcap_log import read_log
    log = read_log(local_study / "logs" / "p1.mcap")
    assert not log.damaged and not log.errors
    # the point's log is the drive of its club: the 205 g head (parameters recorded at the start)
    assert log.parameters["club"]["head_mass"] == 0.205
    rows = read_table(local_study / "study.csv")
    assert [r["point"] for r in rows] == ["p0", "p1", "n1", "n2", "n1-p1", "n2-p1"]   # noise at the centre and the end
    assert [r["role"] for r in rows] == ["point", "point", "noise", "noise", "noise", "noise"]
    assert rows[1]["parent"] == "p0"                  # warm-started from the centre
    md = (local_study / "findings.md").read_text()
    assert "Noise floor" in md and "club.head_mass" in md
    assert "Golfer: golfer FMU {" in md            # which golfer the table was computed on (its GUID)


#: issue 29, item 2: the delivery every column of study.csv carries (the flight model has no roll, so
#: no total distance: docs/study.md)
ITEM_2 = ["impact_time_s", "peak_clubhead_speed_mps", "clubhead_speed_mps", "attack_angle_deg", "club_path_deg",
          "face_angle_deg", "face_to_path_deg", "dynamic_loft_deg", "spin_loft_deg", "contact_toe_mm", "contact_up_mm",
          "tee_height_m", "ball_x_m", "ball_z_m", "shaft_lead_cm", "shaft_toe_cm", "peak_toe_cm", "launch_angle_deg",
          "azimuth_deg", "spin_rpm", "spin_axis_deg", "apex_m", "carry_m", "lateral_m", "objective_m", "penalty_m",
          "human_passed", "human_checked", "human_targets_failed"]


def test_every_column_carries_the_delivery_and_the_findings_show_its_plots(local_study):
    rows = read_table(local_study / "study.csv")
    for col in ("opt", "same", "fixed"):
        for q in ITEM_2:
            assert f"{col}_{q}" in rows[0], f"{col}_{q}"
            if q != "human_targets_failed":        # every point's drive is measured: a number in every cell
                assert all(math.isfinite(float(r[f"{col}_{q}"])) for r in rows if r["role"] == "point"), f"{col}_{q}"
    for r in (r for r in rows if r["role"] == "point"):      # spin axis = atan2(sidespin, backspin); spin loft and face-to-path as defined (docs/study.md)
        for col in ("opt", "same", "fixed"):
            # 1e-9: the same doubles through the CSV's repr round trip
            assert math.isclose(float(r[f"{col}_spin_axis_deg"]), math.degrees(math.atan2(
                float(r[f"{col}_sidespin_rpm"]), float(r[f"{col}_backspin_rpm"]))), abs_tol=1e-9)
            assert math.isclose(float(r[f"{col}_face_to_path_deg"]),
                                float(r[f"{col}_face_angle_deg"]) - float(r[f"{col}_club_path_deg"]), abs_tol=1e-9)
    md = (local_study / "findings.md").read_text()
    html = (local_study / "findings.html").read_text()
    assert "](delivery_club_head_mass.png)" in md and "src='delivery_club_head_mass.png'" in html
    assert "](carry_speed_club_head_mass.png)" in md and "src='carry_speed_club_head_mass.png'" in html


def test_the_closing_summary_is_the_findings_and_the_published_table(local_study, tmp_path):
    """tools/doctables/study_summary.py (docs/study.md's closing table) reads a finished folder as
    --resume does and states the same trends as its findings.md, with a row for every published effect
    of the factor and the verdicts of the findings' own table."""
    from golfsim.orchestration.study.findings import summary_rows
    from golfsim.orchestration.study.trends import published
    from tools.doctables.study_summary import load
    out = tmp_path / "summary"
    shutil.copytree(local_study, out)
    res, data = load(out)
    rows = summary_rows(res)
    md = (out / "findings.md").read_text()
    effects = [e for e in published() if e["factor"] == "club.head_mass"]
    assert sorted(r["published"] for r in rows if r["published"]) == sorted(e["text"] for e in effects)
    for r in rows:
        for col in ("opt", "same", "fixed"):
            assert r[col] in md, (r["quantity"], col)       # the same text as the findings' tables
        if r["published"]:
            assert f"| {r['opt']} | {r['verdict_opt']} | {r['fixed']} | {r['verdict_fixed']} |" in md
    assert {r["quantity"] for r in rows} >= {"clubhead_speed_mps", "ball_speed_mps", "carry_m"}


def test_same_swing_and_fixed_tee_at_the_centre_are_the_centres_optimum(local_study):
    """By construction: at the centre the three columns are one swing with one club (and, for the
    fixed tee, the ball where the re-optimised drive struck it), so every number is the same, exactly."""
    rows = read_table(local_study / "study.csv")
    centre, other = rows[0], rows[1]
    quantities = [k[4:] for k in centre if k.startswith("opt_") and k not in
                  ("opt_search_objective_m", "opt_evaluations", "opt_best_found_at", "opt_stopped")]
    assert len(quantities) > 40
    # measured only where the strike search places the ball (the fixed tee holds it)
    searched = {"tee_excess_m", "dispersion_carry_sd_m", "dispersion_lateral_sd_m"}
    for q in quantities:                              # the same swing with the same club: the same numbers, exactly
        assert centre[f"same_{q}"] == centre[f"opt_{q}"], q
        if q not in searched and not q.startswith("+") and not q.startswith("-"):
            assert centre[f"fixed_{q}"] == centre[f"opt_{q}"], q
    for v in ("torso_t_on_s", "wrist_q0_rad"):        # elsewhere the same swing is the centre's variables
        assert other[f"same_{v}"] == centre[f"opt_{v}"]
        assert other[f"fixed_{v}"] == centre[f"opt_{v}"]
    for k in ("ball_x_m", "ball_z_m", "tee_height_m"):    # and the fixed tee holds the centre's ball
        assert other[f"fixed_{k}"] == centre[f"opt_{k}"]


def test_resume_gives_the_same_table(local_study, tmp_path):
    """An interrupted study leaves finished points' results and a cut checkpoint of the running one:
    --resume continues to the same table."""
    out = tmp_path / "resumed"
    shutil.copytree(local_study, out)
    (out / "points" / "p1.json").unlink()
    ckpt = out / "points" / "p1.ckpt.json"
    lines = ckpt.read_text().splitlines(keepends=True)
    ckpt.write_text("".join(lines[:3]) + lines[3][:20])     # two evaluations and a line cut short by the kill
    for n in ("n2", "n1-p1"):
        (out / "points" / f"{n}.json").unlink()
        (out / "points" / f"{n}.ckpt.json").unlink()         # a start that never began
    for f in ("study.csv", "findings.md"):
        (out / f).unlink()
    assert main(["study", "--out", str(out), "--resume", "--quiet", "--workers", "1"]) == 0
    assert read_table(out / "study.csv") == read_table(local_study / "study.csv")


def test_resume_refuses_another_study(local_study, tmp_path, capsys):
    out = tmp_path / "other"
    shutil.copytree(local_study, out)
    assert main(["study", "--vary", "club.head_mass=0.2,0.21", "--max-evals", "6", "--quiet", "--workers", "1",
                 "--out", str(out), "--resume"]) == 2
    assert "another study" in capsys.readouterr().err
    assert main(TINY + ["--workers", "1", "--out", str(out)]) == 2      # not empty, no --resume
    assert "--resume" in capsys.readouterr().err


def test_resume_refuses_a_study_of_another_build_and_says_so(local_study, tmp_path, capsys):
    """A study folder whose points came from other builds of the FMUs (their GUIDs digest the sources)
    is not continued: the error names the component and both GUIDs, and does not advise the very
    command that was refused."""
    out = tmp_path / "rebuilt"
    shutil.copytree(local_study, out)
    toml = out / "study.toml"
    text = toml.read_text()
    i = text.index("[versions.models]")
    line = next(ln for ln in text[i:].splitlines() if ln.startswith("golfer = "))
    toml.write_text(text.replace(line, 'golfer = "{00000000-0000-5000-8000-000000000000}"'))
    assert main(["study", "--out", str(out), "--resume", "--workers", "1"]) == 2    # with its progress bars on
    err = capsys.readouterr().err
    assert err.strip().count("\n") == 0, err        # the error's one line: no bar drawn before the refusal
    assert "rebuilt" in err and "golfer {00000000-0000-5000-8000-000000000000} -> {" in err
    assert "--resume' alone" not in err and "--force" in err


def test_dask_scheduler_gives_the_local_result(local_study, tmp_path):
    from distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        out = tmp_path / "dask"
        assert main(TINY + ["--scheduler", cluster.scheduler_address, "--workers", "2", "--out", str(out)]) == 0
    assert read_table(out / "study.csv") == read_table(local_study / "study.csv")


def test_from_study_toml_reproduces_the_study(local_study, tmp_path):
    from golfsim.orchestration.study.study_file import config_from_file
    saved = config_from_file(local_study / "study.toml", "--from")
    assert saved["vary"] == ["club.head_mass=0.2,0.205"] and saved["max_evals"] == 6 and saved["noise_starts"] == 2
    import tomllib
    assert tomllib.loads((local_study / "study.toml").read_text())["versions"]["models"]["club"].startswith("{")
    out = tmp_path / "again"                          # and run: the same table
    assert main(["study", "--from", str(local_study / "study.toml"), "--out", str(out), "--workers", "1", "--quiet"]) == 0
    assert read_table(out / "study.csv") == read_table(local_study / "study.csv")


@pytest.mark.parametrize("argv, message", [
    (["--vary", "club.head_mas=0.1:0.2:3"], "did you mean head_mass"),
    (["--vary", "club.head_mass=0.2:0.1:3"], "LO < HI"),
    (["--vary", "club.head_mass=0.1:0.2"], "LO:HI:N"),
    (["--vary", "club.head_mass=3:4:2"], "outside the club FMU's range"),
    (["--vary", "club.EI_scale=0.01,1"], "outside the study's range"),
    (["--vary", "wheel.x=1,2"], "no component 'wheel'"),
    (["--vary", "club.head_mass=0.19,0.2", "--noise-starts", "1"], "at least 2"),
    ([], "nothing to vary"),
    (["--vary", "golfer.wrist_t_on=0.05,0.06"], "Table 8's variables"),
    (["--vary", "club.n_bend=3,4"], "Integer parameter"),
])
def test_bad_input_is_one_line_exit_2(argv, message, capsys, tmp_path):
    try:
        code = main(["study", "--out", str(tmp_path / "x"), "--quiet"] + argv)
    except SystemExit as e:               # the parser's own error (the value's type)
        code = e.code
    assert code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_design_tree():
    """Every point's parent is one step nearer the centre, so the tree reaches the centre."""
    from golfsim.orchestration.study.design import make_design
    from golfsim.orchestration.study.factors import Factor
    d = make_design([Factor("club.a", [1, 2, 3, 4, 5]), Factor("club.b", [1, 2, 3])], noise_starts=2)
    by = {j.name: j for j in d.jobs}
    c = by[d.centre].index
    assert c == (2, 1)
    for j in d.point_jobs():
        if j.name == d.centre:
            assert j.parent is None
            continue
        p = by[j.parent]
        dist = lambda idx: sum(abs(i - k) for i, k in zip(idx, c))  # noqa: E731
        assert dist(p.index) == dist(j.index) - 1
    # noise at the centre and at both ends of each factor's line through it (the others at the centre)
    ends = {by[j.at].index for j in d.jobs if j.role == "noise"}
    assert ends == {(2, 1), (0, 1), (4, 1), (2, 0), (2, 2)}
    assert [j.name for j in d.jobs if j.role == "noise"][:2] == ["n1", "n2"]
    for j in d.jobs:                      # a noise start at an end starts from the end's own warm start
        if j.role == "noise":
            assert j.parent == by[j.at].parent and j.index == by[j.at].index


# ----------------------------------------------------------------------------------------------
# physics

@pytest.fixture(scope="module")
def session():
    from golfsim.orchestration.optimize.run import paper_problem
    from golfsim.orchestration.study.measure import StudySession
    with StudySession() as s:
        # the default swing's 11 variables, read before any swing changes them
        s.default_swing = {"golfer": {v.name: float(s.fmus["golfer"].get(v.name)) for v in paper_problem().variables}}
        yield s


def _default_swing(session) -> dict:
    return session.default_swing


def test_heavier_head_higher_smash_factor_at_the_same_swing(session, tmp_path):
    from golfsim.orchestration.study.measure import measure
    swing = _default_swing(session)
    smash = []
    for m in (0.19, 0.21):
        r = measure(session, {**swing, "club": {"head_mass": m}}, (), tmp_path / f"{m}.mcap")
        assert not r["reason"], r["reason"]
        smash.append(r["smash_factor"])
    assert smash[1] > smash[0]


def test_smash_factor_ratio_at_a_fixed_delivery_is_the_collisions():
    """A centred strike through the CoM: ball speed / head speed = (1 + e) / (1 + m_ball / M) along
    the normal, so the ratio of two heads' smash factors is (1 + m/M1) / (1 + m/M2), e cancelling."""
    from golfsim.orchestration.drive.launch import clubhead_state, strike
    v, R = clubhead_state(40.0, 0, 0, 0, 14)
    s = {M: strike(v, R, parameters={"impact": {"head_mass": M}})[0].smash_factor for M in (0.19, 0.21)}
    expected = (1 + BALL_MASS_KG / 0.19) / (1 + BALL_MASS_KG / 0.21)
    # 1e-3: the 1-D ratio ignores the tangential (no-slip) impulse at 14 deg of loft, whose share of
    # the ball speed is nearly the same for both heads (measured difference 2e-5)
    assert_allclose(s[0.21] / s[0.19], expected, rtol=1e-3)


def test_longer_shaft_higher_clubhead_speed_with_the_same_activations(session, tmp_path):
    """The same activations (torque generators) and initial angles: a longer lever. The joint motion
    is not held exactly (a longer club loads the joints more, which slows them): the gain must win
    over that. On swing S (docs/swings/two_planes_series_hub1387.toml, the default until E′), whose
    sole clears the turf by 1.9 cm, so both shafts strike at the same place in the arc (impact 6 ms
    apart): E′'s sole passes 0.06 mm above the ground (docs/golfer.md §13.6), so with the 45.5 in shaft
    its swing would hit the turf first and the strike search finds a glancing ball 20 ms later, on the
    way up (docs/study.md: the robot columns on E′) — another strike, not a longer lever."""
    import tomllib
    from pathlib import Path

    from golfsim.orchestration.study.measure import measure
    swing = {"golfer": tomllib.loads((Path(__file__).resolve().parents[2] / "docs/swings/two_planes_series_hub1387.toml")
                                     .read_text())["golfer"]}
    speed = {}
    for L in (1.1049, 1.1557):
        r = measure(session, {**swing, "club": {"shaft_length": L}}, (), tmp_path / f"{L}.mcap")
        assert not r["reason"], r["reason"]
        speed[L] = r["clubhead_speed_mps"]
    assert speed[1.1557] > speed[1.1049]


def test_longer_shaft_higher_clubhead_speed_at_the_same_grip_motion():
    """The same joint motion exactly: the same grip state (position, orientation, velocity, angular
    velocity) into the club kernel, the shaft undeformed. The head sits (L - clamp) e1 + R d from the
    grip, so a longer shaft adds omega x (dL e1) to the head's velocity (rigid-body kinematics) and,
    with the grip turning the club about an axis across the shaft, the head moves faster."""
    from tests.helpers.club_helpers import Kernel
    w = np.array([0.0, 0.0, -30.0])      # rad/s about e3: the release, across the shaft (~ impact: 36 m/s / 1.2 m)
    g = Kernel.grip(v=(0.0, -5.0, 0.0), w=w)
    v = {}
    for L in (1.1049, 1.1557):           # 43.5 and 45.5 in
        k = Kernel(shaft_length=L)
        assert not k.error, k.error
        v[L] = k.kin(g).get("head_v")
    # 1e-12 m/s: round-off of the kernel's kinematics
    assert_allclose(v[1.1557] - v[1.1049], np.cross(w, [1.1557 - 1.1049, 0.0, 0.0]), atol=1e-12)
    assert np.linalg.norm(v[1.1557]) > np.linalg.norm(v[1.1049])


def test_larger_moi_forgives_heel_and_toe_strikes():
    """Heel/toe strikes ±15 mm from a fixed delivery: the head turns about its vertical axis (y_C),
    so the effective mass is 1 / (1/M + d²/I_yy) and the ball-speed loss falls as I_yy grows; the gear
    effect's sidespin (from the head's turn) falls too, and toe and heel mirror each other."""
    from golfsim.orchestration.drive.launch import clubhead_state, strike
    v, R = clubhead_state(40.0, 0, 0, 0, 14)
    M, d = 0.2, 0.015
    loss, side = {}, {}
    for I_yy in (3.4e-4, 5.0e-4):
        p = {"impact": {"head_inertia[2,2]": I_yy}}
        centre = strike(v, R, (0.0, 0.0), parameters=p)[0]
        toe, heel = (strike(v, R, (s * d, 0.0), parameters=p)[0] for s in (1, -1))
        # a square face, square path: toe and heel mirror each other (1e-9: round-off)
        assert_allclose(toe.ball_speed_mps, heel.ball_speed_mps, rtol=1e-9)
        assert_allclose(toe.sidespin_rpm, -heel.sidespin_rpm, rtol=1e-9)
        assert abs(centre.sidespin_rpm) < 1e-6
        loss[I_yy] = 1 - toe.ball_speed_mps / centre.ball_speed_mps
        side[I_yy] = abs(toe.sidespin_rpm - centre.sidespin_rpm)
    assert loss[5.0e-4] < loss[3.4e-4] and side[5.0e-4] < side[3.4e-4]

    def loss_1d(I_yy):
        m_eff = 1 / (1 / M + d * d / I_yy)
        return 1 - (1 + BALL_MASS_KG / M) / (1 + BALL_MASS_KG / m_eff)
    # the ratio of the losses against the 1-D effective-mass collision's: 10 %, because the 1-D
    # reading leaves out the loft's tangential impulse and the face's bulge, which take a share of
    # the loss (measured: 1.38 against 1.46)
    assert_allclose(loss[3.4e-4] / loss[5.0e-4], loss_1d(3.4e-4) / loss_1d(5.0e-4), rtol=0.10)
    assert math.isfinite(side[5.0e-4]) and np.isfinite(loss[5.0e-4])


def test_ctrl_c_saves_and_resume_continues_to_the_same_table(local_study, tmp_path):
    """A real SIGINT in the middle of the centre's optimisation: exit 130 with the checkpoint kept,
    then --resume reaches the uninterrupted study's table."""
    import signal
    import subprocess
    import sys
    import time
    out = tmp_path / "interrupted"
    ckpt = out / "points" / "p0.ckpt.json"
    code = "import sys; from golfsim.orchestration.cli.main import main; sys.exit(main(sys.argv[1:]))"
    p = subprocess.Popen([sys.executable, "-c", code, *TINY, "--workers", "1", "--out", str(out)],
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and p.poll() is None:
        if ckpt.exists() and len(ckpt.read_text().splitlines()) >= 3:      # the header and two evaluations
            break
        time.sleep(0.01)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "--resume" in err and not (out / "study.csv").exists()
    assert main(["study", "--out", str(out), "--resume", "--quiet", "--workers", "1"]) == 0
    assert read_table(out / "study.csv") == read_table(local_study / "study.csv")


# ----------------------------------------------------------------------------------------------
# the library API under the command line

def test_the_command_line_builds_the_library_config_with_its_defaults():
    """``golfsim study --vary X`` is ``StudyConfig(vary=[X])`` with the library's defaults: the CLI only
    parses (and names the command), the defaults live once, in the library."""
    import dataclasses

    from golfsim.orchestration.cli.main import build_parser
    from golfsim.orchestration.cli.study import config_from_args
    from golfsim.orchestration.study import StudyConfig
    a = build_parser().parse_args(["study", "--vary", "club.head_mass=0.2,0.205"])
    got = config_from_args(a)
    want = StudyConfig(vary=["club.head_mass=0.2,0.205"])
    for f in dataclasses.fields(StudyConfig):
        if f.name not in ("command",):
            assert getattr(got, f.name) == getattr(want, f.name), f.name


def test_the_study_package_imports_no_command_line_and_takes_no_namespace():
    import ast
    from pathlib import Path

    import golfsim.orchestration.study as pkg
    for path in Path(pkg.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                assert not (node.module or "").startswith("golfsim.orchestration.cli"), path
            if isinstance(node, ast.Import):
                assert not any(n.name.startswith("golfsim.orchestration.cli") for n in node.names), path
        assert "Namespace" not in path.read_text(), path
