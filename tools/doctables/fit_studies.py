"""The fitted players' club-study tables of docs/fit.md §8, from the study folders themselves
(``study.csv`` of each ``golfsim study`` run in docs/players/F/studies/).

    python -m tools.doctables.fit_studies docs/players/F/studies/pga_opt.loft [...]

Per study one table: the factor's points (loft in degrees, head mass in grams; the design points only,
not the noise starts), the re-optimised carry (the largest in bold), the re-optimised strike's launch,
backspin and attack, and the same-swing carry (the centre's swing with that club, the ball re-placed).
Nothing is typed by hand: tests/fit/test_fit_docs.py checks that docs/fit.md shows these tables.
"""
from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: factor column -> (row label, unit shown, factor from SI)
FACTORS = {"club.loft_rad": ("loft", "°", 180.0 / math.pi), "club.head_mass_kg": ("head mass", " g", 1000.0)}


def rows(folder: str | Path) -> tuple[str, list[dict]]:
    """(the factor column, the design points' rows in factor order) of one study folder."""
    path = Path(folder)
    path = path if path.is_absolute() else ROOT / path
    with open(path / "study.csv", newline="") as f:
        pts = [r for r in csv.DictReader(f) if r["role"] in ("point", "centre")]
    col = next(c for c in FACTORS if c in pts[0])
    return col, sorted(pts, key=lambda r: float(r[col]))


def table(folder: str | Path) -> str:
    col, pts = rows(folder)
    label, unit, k = FACTORS[col]
    carry = [float(r["opt_carry_m"]) for r in pts]
    best = max(range(len(pts)), key=lambda i: carry[i])
    out = [f"| {label} | " + " | ".join(f"{float(r[col]) * k:.{1 if unit == '°' else 0}f}{unit}" for r in pts) + " |",
           "|---|" + "---|" * len(pts)]
    out.append("| carry re-optimised (m) | " + " | ".join(
        f"**{c:.1f}**" if i == best else f"{c:.1f}" for i, c in enumerate(carry)) + " |")
    out.append("| launch (°), backspin (rpm), attack (°) | " + " | ".join(
        f"{float(r['opt_launch_angle_deg']):.1f}, {float(r['opt_backspin_rpm']):.0f}, {float(r['opt_attack_angle_deg']):+.1f}"
        for r in pts) + " |")
    out.append("| carry same swing (m) | " + " | ".join(f"{float(r['same_carry_m']):.1f}" for r in pts) + " |")
    return "\n".join(out)


def main(argv=None) -> int:
    for folder in argv or []:
        print(table(folder))
        print()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
