"""docs/fit.md shows what the code and the shipped files hold, not copies that drift: the column table
the reader uses (columns.toml), and the fitted examples' tables (tools/doctables/fit_examples.py, from
docs/players/*.fit_*.toml, golfer B's, and docs/players/F/*.fit_*.toml, today's default golfer F's), each player
file the fit of the session file shipped beside it."""
import hashlib
import math
from pathlib import Path

import pytest

from golfsim.orchestration.fit.session_file import formats_markdown
from tools.doctables import fit_examples

ROOT = Path(__file__).resolve().parents[2]
FITS = sorted(p for folder in fit_examples.FOLDERS for p in (ROOT / folder).glob("*.fit_*.toml"))


def test_docs_table_is_the_shipped_table():
    assert formats_markdown() in (ROOT / "docs" / "fit.md").read_text()


@pytest.mark.parametrize("folder", fit_examples.FOLDERS)
def test_docs_example_tables_are_the_player_files(folder):
    assert any((ROOT / folder).glob("*.fit_*.toml")), f"no fits in {folder}"
    assert fit_examples.markdown(folder) in (ROOT / "docs" / "fit.md").read_text()


@pytest.mark.parametrize("path", FITS, ids=[str(p.relative_to(ROOT / "docs" / "players")) for p in FITS])
def test_each_player_file_is_the_fit_of_the_shipped_session(path):
    f = fit_examples.read_player(path)["fit"]
    session = ROOT / f["session"]
    # the digest the fit recorded is the shipped session's: the example was fitted on this very file
    assert f["session_sha256"] == hashlib.sha256(session.read_bytes()).hexdigest(), \
        f"{path.name} was fitted on another version of {f['session']}: re-run the command of docs/fit.md §5"
    assert f["golfer_configuration"].get("golfer_guid"), "the golfer the fit was made on is recorded"
    assert f["mode"] in path.name


def test_acceptance_marks_follow_the_issue_tolerances():
    # issue 28: club 1 m/s, ball 1.5 m/s, launch 1.5 deg, spin 400 rpm, carry 5 %: on the edges and past them
    w = fit_examples.within
    assert w("club_speed", 1.0, 50.0) and not w("club_speed", -1.01, 50.0)
    assert w("ball_speed", -1.5, 70.0) and not w("ball_speed", 1.51, 70.0)
    assert w("launch_angle", math.radians(1.49), 0.2) and not w("launch_angle", math.radians(-1.51), 0.2)
    assert w("spin_rate", 400 * math.pi / 30, 280.0) and not w("spin_rate", 401 * math.pi / 30, 280.0)
    assert w("carry", -0.05 * 250.0, 250.0) and not w("carry", 0.051 * 250.0, 250.0)
    assert w("apex", 99.0, 30.0) is None            # not an acceptance number


@pytest.mark.slow
@pytest.mark.parametrize("path", FITS, ids=[str(p.relative_to(ROOT / "docs" / "players")) for p in FITS])
def test_each_shipped_player_file_drives_to_its_recorded_numbers(path, capsys):
    """`golfsim swing --params PLAYER.toml` (the command [fit] reproduce names) drives the shipped golfer to
    the club and ball speed its fit recorded: 1 %, the drive locating the impact where the search
    interpolates it (docs/fit.md §2), as the round trip asserts."""
    import json

    from golfsim.orchestration.cli.main import main
    f = fit_examples.read_player(path)["fit"]
    args = f["reproduce"].split()[1:]
    assert args[:3] == ["swing", "--params", "THIS_FILE"]
    assert main(["swing", "--params", str(path), *args[3:], "--no-log", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["clubhead_speed_mps"] == pytest.approx(f["residuals"]["club_speed"]["fitted"], rel=0.01)
    assert d["ball_speed_mps"] == pytest.approx(f["residuals"]["ball_speed"]["fitted"], rel=0.01)


def test_the_held_scan_at_factor_one_is_the_default_drive():
    """tools/doctables/fit_scan.py (docs/fit.md §6): at factor 1 the held-timing golfer is the default
    golfer, so its numbers are the plain swing and strike search's (computed here without the fit)."""
    from golfsim.orchestration.drive.session import DriveSession
    from tools.doctables import fit_scan
    rows = fit_scan.scan([1.0])
    o = rows[0][1]
    with DriveSession() as ds:
        sr, _ = ds.search(ds.swing())
    r = sr.best.result
    # the same deterministic swing and search: equal to float64 rounding (the set-up keeps the default
    # hub, whose sole clears the turf up to the low point)
    assert o.numbers["carry"] == pytest.approx(r["carry_m"], rel=1e-9)
    assert o.numbers["ball_speed"] == pytest.approx(r["ball_speed_mps"], rel=1e-9)
    assert "| factor | 1.00 |" in fit_scan.table(rows)


def test_the_loft_preset_sweeps_driver_lofts_around_the_clubs_own():
    """`golfsim study --preset loft` (issue 28's club fitting; docs/fit.md §7): 7.5-13.5 deg in five
    points with the club FMU's own loft (its declared start, read here from the FMU) at the centre."""
    from golfsim.orchestration.drive.session import DriveSession
    from golfsim.orchestration.study.api import PRESETS
    from golfsim.orchestration.study.factors import parse_vary
    (text,) = PRESETS["loft"]["vary"]
    key, values = parse_vary(text)
    assert key == "club.loft" and len(values) == 5
    with DriveSession() as ds:
        club_loft = float(next(v for v in ds.fmus["club"].md.modelVariables if v.name == "loft").start)
    # 1e-6 rad: the preset's values are printed to 7 digits
    assert values[2] == pytest.approx(club_loft, abs=1e-6)
    assert [math.degrees(v) for v in (values[0], values[-1])] == pytest.approx([7.5, 13.5], abs=1e-4)
    assert all(b > a for a, b in zip(values, values[1:]))


F_STUDIES = sorted((ROOT / "docs" / "players" / "F" / "studies").glob("*/study.csv"))


@pytest.mark.parametrize("csv_path", F_STUDIES, ids=[p.parent.name for p in F_STUDIES])
def test_docs_fitted_players_study_tables_are_the_study_files(csv_path):
    """docs/fit.md §8's club-study tables are tools/doctables/fit_studies.py's from each study's own
    study.csv (not typed by hand)."""
    from tools.doctables import fit_studies
    assert fit_studies.table(csv_path.parent) in (ROOT / "docs" / "fit.md").read_text()


def test_the_fit_studies_table_is_the_study_csvs_numbers(tmp_path):
    """fit_studies reads the design points only (not the noise starts), in factor order, and bolds the
    largest re-optimised carry: on a hand-made study.csv."""
    from tools.doctables import fit_studies
    cols = ["point", "role", "club.loft_rad", "opt_carry_m", "opt_launch_angle_deg", "opt_backspin_rpm",
            "opt_attack_angle_deg", "same_carry_m"]
    rows = [["p1", "point", "0.2", "200", "15", "3000", "5", "199"],
            ["p0", "point", "0.1", "210", "16", "2500", "-1", "208"],
            ["n1", "noise", "0.1", "999", "0", "0", "0", "0"]]
    (tmp_path / "study.csv").write_text("\n".join(",".join(r) for r in [cols, *rows]) + "\n")
    t = fit_studies.table(tmp_path).splitlines()
    assert t[0] == "| loft | 5.7° | 11.5° |"                  # 0.1 and 0.2 rad in degrees, ascending
    assert t[2] == "| carry re-optimised (m) | **210.0** | 200.0 |"
    assert t[3] == "| launch (°), backspin (rpm), attack (°) | 16.0, 2500, -1.0 | 15.0, 3000, +5.0 |"
    assert t[4] == "| carry same swing (m) | 208.0 | 199.0 |"


def test_docs_held_scan_on_f_is_the_scans_output():
    """docs/fit.md §8's held-timing scan is tools/doctables/fit_scan.py's on today's default golfer
    (eleven swings, ~1.6 s CPU): the page shows the code's numbers."""
    from tools.doctables import fit_scan
    t = fit_scan.table(fit_scan.scan(fit_scan.DEFAULT_FACTORS))
    assert t in (ROOT / "docs" / "fit.md").read_text()
