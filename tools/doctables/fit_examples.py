"""The fitted examples' tables of docs/fit.md §5, from the player files themselves (docs/players/).

    python -m tools.doctables.fit_examples            # print the tables (markdown)
    python -m tools.doctables.fit_examples --folder docs/players/F    # the fits of another golfer

Each table is one mode (``*.fit_held.toml``, ``*.fit_optimal.toml``): per player the published number,
the fitted one and the residual, in the golfer's units (mph, deg, rpm, yd), the five numbers of issue
28's acceptance marked ✓ / ✗ against its tolerances (:data:`ACCEPTANCE`), then the factors, the set-up,
the golfer (its FMU's GUID: which golfer each table was computed on), the swings and CPU. Nothing is
typed by hand: tests/fit/test_fit_docs.py checks that docs/fit.md shows these tables.
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

from golfsim.cosim.safefile import parse_toml, read_text
from golfsim.orchestration.fit.session_file import UNITS, dimension

ROOT = Path(__file__).resolve().parents[2]
PLAYERS = ("pga_tour", "lpga_tour", "amateur_male")
LABEL = {"pga_tour": "PGA Tour", "lpga_tour": "LPGA Tour", "amateur_male": "amateur"}
MODES = ("held", "optimal")
#: issue 28, "What it must show": club speed within 1 m/s, ball speed 1.5 m/s, launch 1.5 deg, spin 400 rpm,
#: carry 5 % (absolute SI tolerance, or relative when the value is a fraction tagged "rel")
ACCEPTANCE = {"club_speed": (1.0, "abs"), "ball_speed": (1.5, "abs"), "launch_angle": (math.radians(1.5), "abs"),
              "spin_rate": (400 * math.pi / 30, "abs"), "carry": (0.05, "rel")}
ROWS = ("club_speed", "ball_speed", "smash_factor", "attack_angle", "club_path", "face_angle", "launch_angle",
        "spin_rate", "apex", "land_angle", "carry")
GOLF_UNIT = {"speed": "mph", "distance": "yd", "height": "yd", "angle": "deg", "spin": "rpm", "time": "s", "ratio": ""}
FMT = {"rpm": ".0f", "": ".3f"}


#: the folder of each golfer's fits (relative to the repository): B's (the default when issue 28 was done)
#: at the top of docs/players/, today's default F's in docs/players/F/ (docs/fit.md §8)
FOLDERS = ("docs/players", "docs/players/F")


def player_file(name: str, mode: str, folder: str = FOLDERS[0]) -> Path:
    return ROOT / folder / f"{name}.fit_{mode}.toml"


def read_player(path: Path) -> dict:
    return parse_toml(read_text(path, "player file"), "player file")


def within(quantity: str, residual: float, measured: float) -> bool | None:
    """The acceptance verdict of one residual (None: not an acceptance number)."""
    if quantity not in ACCEPTANCE:
        return None
    tol, kind = ACCEPTANCE[quantity]
    return abs(residual) <= (tol * abs(measured) if kind == "rel" else tol)


def _cell(x: float, unit: str) -> str:
    return "" if not math.isfinite(x) else f"{x:{FMT.get(unit, '.1f')}}"


def table(mode: str, players=PLAYERS, folder: str = FOLDERS[0]) -> str:
    docs = {n: read_player(player_file(n, mode, folder)) for n in players if player_file(n, mode, folder).exists()}
    if not docs:
        return ""
    head = "| quantity | unit | " + " | ".join(f"{LABEL[n]} published | fitted | residual" for n in docs) + " |"
    out = [head, "|---|---|" + "---:|---:|---:|" * len(docs)]
    for q in ROWS:
        unit = GOLF_UNIT[dimension(q)]
        k = 1.0 / UNITS[dimension(q)][unit or "1"]
        cells = []
        present = False
        for d in docs.values():
            r = d["fit"]["residuals"].get(q)
            if r is None:
                cells += ["", "", ""]
                continue
            present = True
            m, f = r["measured"], r.get("fitted", math.nan)
            res = f - m
            ok = within(q, res, m)
            mark = "" if ok is None else (" ✓" if ok else " ✗")
            cells += [_cell(m * k, unit), _cell(f * k, unit), (f"{res * k:+{FMT.get(unit, '.1f')}}" + mark)
                      if math.isfinite(res) else ""]
        if present:
            out.append(f"| {q.replace('_', ' ')} | {unit} | " + " | ".join(cells) + " |")
    rows = {"scale factor(s)": [], "hub, tee (m)": [], "golfer FMU GUID": [], "swings, CPU": []}
    for d in docs.values():
        f = d["fit"]
        sc = f["scales"]
        sd = f.get("scale_sd", {})
        fac = (" / ".join(f"{g} {sc[g]:.3f} ± {sd.get(g, math.nan):.3f}" for g in sc) if f.get("separate_factors")
               else f"{next(iter(sc.values())):.4f} ± {next(iter(sd.values()), math.nan):.4f}")
        rows["scale factor(s)"].append(fac)
        rows["hub, tee (m)"].append(f"{f['hub_height_m']:.3f}, {f.get('tee_height_m', math.nan):.3f}")
        guid = f["golfer_configuration"].get("golfer_guid")
        rows["golfer FMU GUID"].append(f"`{guid[1:9]}…`" if guid else "not recorded")
        rows["swings, CPU"].append(f"{f['evaluations']}, {f['cpu_s']:.0f} s")
    for label, vals in rows.items():
        out.append(f"| {label} | | " + " | ".join(f" | {v} | " for v in vals) + " |")
    return "\n".join(out)


def markdown(folder: str = FOLDERS[0]) -> str:
    return "\n\n".join(f"**{mode}** (`{folder}/NAME.fit_{mode}.toml`):\n\n{t}"
                       for mode in MODES if (t := table(mode, folder=folder)))


def main(argv=None) -> int:
    argv = list(argv or [])
    folder = FOLDERS[0]
    if argv[:1] == ["--folder"] and len(argv) > 1:
        folder = argv[1].rstrip("/")
    print(markdown(folder))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
