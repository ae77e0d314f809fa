"""Monolithic golfer + club model (golf_mono): the same parameters as the two component FMUs, the
same coupled accelerations as the golfer FMU fed with the club FMU's condensed interface inertia,
energy conservation of the whole system, the stiff-shaft limit against the golfer with the club as a
rigid payload (computed here from the club's data), and the default swing. docs/golfer.md §7."""
from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from golfsim.cosim.fmu import FMU

JOINTS = ("torso", "shoulder", "forearm", "wrist")
G = 9.81
EI = [1.3851, -9.0225, 31.1278, -75.2673, 132.3871, -154.4859, 90.0924]     # club defaults (docs/club.md)
GJ = [0.661959, -4.461926, 16.171954, -41.480859, 77.672668, -96.563715, 59.999958]


def vec(name, n=3):
    return [f"{name}[{i + 1}]" for i in range(n)]


def mat(name, n=3, m=3):
    return [f"{name}[{i + 1},{j + 1}]" for i in range(n) for j in range(m)]


@pytest.fixture(scope="module")
def fmus(fmu_path):
    f = {n: FMU(fmu_path(n), n) for n in ("golf_mono", "golfer", "club")}
    yield f
    for x in f.values():
        x.free()


def start(fmu, params, t0=0.0):
    fmu.reset()
    fmu.set(params)
    fmu.initialize(t0)


def getv(fmu, names):
    return np.array(fmu.get(list(names)), dtype=float)


def run(fmu, params, t_end, h, names, until_low_point=False):
    start(fmu, params)
    port = fmu.port(list(names))
    ts, out = [0.0], [port.get().copy()]
    for k in range(int(round(t_end / h))):
        fmu.do_step(k * h, h)
        ts.append((k + 1) * h)
        out.append(port.get().copy())
    return np.array(ts), np.array(out)


def test_parameters_are_the_golfers_and_the_clubs(fmus):
    mono = fmus["golf_mono"]
    for comp in ("golfer", "club"):
        for name, v in fmus[comp].variables.items():
            if v.causality != "parameter":
                continue
            assert name in mono.variables, f"{comp}.{name} missing in golf_mono"
            if not name.startswith("solver_"):
                assert mono.variables[name].start == v.start and mono.variables[name].unit == v.unit, name
    assert mono.variables["solver_rtol"].start in ("1e-10", "1e-10.0") or float(mono.variables["solver_rtol"].start) == 1e-10
    for name in ("head_r[1]", "head_v[1]", "face_n[1]", "defl_lead", "grip_r[1]", "q[1]", "energy_total"):
        assert mono.variables[name].causality == "output"


def test_accelerations_equal_the_condensed_coupling(fmus):
    """At t0 (shaft undeformed) mono's joint solve and the golfer FMU fed with the club FMU's
    condensed interface (grip_M = M_rr - M_rf M_ff^-1 M_fr, grip_W0) are the same algebra."""
    mono, golfer, club = fmus["golf_mono"], fmus["golfer"], fmus["club"]
    st = {"torso_qd0": -4.0, "shoulder_qd0": 2.0, "forearm_qd0": -3.0, "wrist_qd0": 5.0}
    start(mono, st)
    qdd_mono = getv(mono, vec("qdd", 4))
    start(golfer, st)
    grip = ["grip_r", "grip_v", "grip_w"]
    g = {n: v for name in grip for n, v in zip(vec(name), getv(golfer, vec(name)))}
    g.update(zip(mat("grip_R"), getv(golfer, mat("grip_R"))))
    start(club, g)
    # grip_M, grip_W0 do not depend on the grip acceleration inputs
    golfer.set(dict(zip(mat("club_M", 6, 6), getv(club, mat("grip_M", 6, 6)))))
    golfer.set(dict(zip(vec("club_W0", 6), getv(club, vec("grip_W0", 6)))))
    # two factorizations of the same linear system: rounding only
    assert_allclose(getv(golfer, vec("qdd", 4)), qdd_mono, rtol=1e-9, atol=1e-9)


def test_total_energy_conserved(fmus):
    """Generator torques, joint damping, shaft damping and drag off (passive joint springs on, their
    energy is part of energy_total): the total energy of the coupled system is conserved. At the
    default rtol = 1e-10 the integrator's local errors add up to ~1e-8 relative over the swing."""
    p = {**{f"{j}_torque_max": 0.0 for j in JOINTS}, **{f"{j}_c1": 0.0 for j in JOINTS},
         "torso_qd0": -8.0, "shoulder_qd0": -6.0, "forearm_qd0": 4.0, "wrist_qd0": -10.0,
         "damping_beta": 0.0, "drag_area": 0.0, "top_hold": 0,
         "joint_limits": 0}     # the held top is an active torque, the stops damp at their limits
    ts, y = run(fmus["golf_mono"], p, 0.3, 2e-3, ["energy_total", "club_energy_kinetic", "energy_strain",
                                                  "golfer_energy_kinetic", "head_v[1]"])
    E = y[:, 0]
    assert y[:, 2].max() > 0.1 and y[:, 1].max() > 20       # the shaft bends and the club moves
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-6


def rigid_club_payload():
    """The default club (docs/club.md, fmus/club/model.toml) as one rigid body in the grip frame:
    free shaft from the clamp (mass per length 60 -> 45 g/m over the 44.5 in shaft, linear in s) and
    the 200 g head at the tip, its CoM at head_com in C, C fixed to the tip by the 58 deg lie."""
    L, clamp, lie = 1.1303, 0.127, math.radians(58.0)
    s = np.linspace(clamp, L, 20001)
    mu = 0.06 - 0.015 * s / L
    x = s - clamp
    ms = np.trapezoid(mu, s)
    xs = np.trapezoid(mu * x, s) / ms
    Is = np.trapezoid(mu * (x - xs) ** 2, s)
    R_tc = np.array([[0, -math.sin(lie), math.cos(lie)], [1, 0, 0], [0, math.cos(lie), math.sin(lie)]])
    mh = 0.2
    rh = np.array([L - clamp, 0, 0]) + R_tc @ np.array([-0.04042, 0.0132, 0.056])
    Ih = R_tc @ np.diag([3.0e-4, 4.2e-4, 2.2e-4]) @ R_tc.T
    m = ms + mh
    com = (ms * np.array([xs, 0, 0]) + mh * rh) / m

    def steiner(mass, r):
        d = r - com
        return mass * (d @ d * np.eye(3) - np.outer(d, d))

    I = np.diag([0.0, Is, Is]) + steiner(ms, np.array([xs, 0, 0])) + Ih + steiner(mh, rh)
    p = {"payload_mass": m}
    p.update(zip(vec("payload_com"), com))
    p.update(zip(mat("payload_inertia"), I.ravel()))
    return p


# The swing the stiff-shaft limit was measured on (the default before the readings study, docs/golfer.md §9): a gentle delivery whose
# shaft lags 2-4 cm, so 10x stiffer is already in the 1/stiffness regime; the limit is a property of
# the model, not of the default swing (whose 27 cm shaft kick needs stiffer shafts to get there).
# the previous default's timings, for the printed golfer they were made for (one 50° plane, no stops,
# the paper's start; docs/golfer.md §13)
GENTLE_SWING = {"plane_incl": math.radians(50.0), "joint_limits": 0, "top_hold": 0, "torso_series": 1,
                "excitation_tau": 0.0, "excitation_fall": 0,
                "hub_height": 1.28, "torso_t_on": 0.088575, "torso_t_off": 0.3768, "shoulder_t_on": 0.0508375,
                "shoulder_t_off": 0.3051, "shoulder_q0": 1.25663706, "forearm_t_on": 0.0786, "forearm_t_off": 0.08,
                "forearm_q0": 1.53588974, "wrist_t_on": 0.00796875, "wrist_t_off": 0.1148, "wrist_q0": 1.95476876}


def test_stiff_shaft_limit_is_the_rigid_club(fmus):
    """A stiffer shaft (and no drag) makes the monolithic swing converge to the golfer FMU swinging the
    same club as a rigid payload (computed here from the club's data), all the way to the low point.

    The residual is the stiff shaft's own compliance: it falls as 1/stiffness (measured max joint-angle
    difference 1.68 deg at 10x, 0.16 deg at 100x, 0.016 deg at 1000x), so the test checks that law
    (10x -> 100x divides the residual by 10, within 20 % for the O(1/k^2) remainder: measured 9.3-10.5)
    and bounds the 100x residual by the angle the stiff shaft bends through, max tip deflection /
    shaft length (~4 mm / 1.13 m = 0.2 deg). A mismatch between the rigid club here and the club
    model (mass, CoM, inertia, lie, loft of the head; the shaft's mass) would not fall with stiffness."""
    L_shaft = 1.1303
    T = 0.32                                   # past the low point (~0.31 s)
    ts, yg = run(fmus["golfer"], {**GENTLE_SWING, **rigid_club_payload(), "solver_rtol": 1e-10}, T, 5e-3, vec("q", 4))
    err, defl = {}, {}
    for k in (10, 100):
        # rtol 1e-6: integration errors ~1e-6 rad = 6e-5 deg, under 0.1 % of the residuals compared
        # (the stiff shaft's high frequencies, not the tolerance, set the integrator's steps)
        stiff = {**GENTLE_SWING, "drag_area": 0.0, "solver_rtol": 1e-6, "init_static": 0}
        stiff.update({f"shaft_EI[{i + 1}]": k * c for i, c in enumerate(EI)})
        stiff.update({f"shaft_GJ[{i + 1}]": k * c for i, c in enumerate(GJ)})
        ts, ym = run(fmus["golf_mono"], stiff, T, 5e-3, vec("q", 4) + ["head_r[2]", "defl_lead", "defl_toe"])
        t_low = ts[np.argmin(np.where(ts > 0.15, ym[:, 4], np.inf))]
        upto = ts <= t_low + 1e-12
        assert 0.28 < t_low < T and np.ptp(ym[upto, 0]) > 0.8      # a whole downswing: the torso turns ~1.3 rad
        err[k] = np.max(np.abs(ym[upto, :4] - yg[upto]), axis=0)
        defl[k] = np.max(np.abs(ym[upto, 5:7]))
    ratio = err[10] / err[100]
    assert np.all((8.0 < ratio) & (ratio < 12.0)), ratio
    assert np.max(err[100]) < defl[100] / L_shaft, (np.degrees(err[100]), np.degrees(defl[100] / L_shaft))


def low_point(ts, y):
    """Lowest clubhead CoM point after the first 0.15 s, refined by a parabola through 3 samples."""
    h = y[:, 1].copy()
    h[ts < 0.15] = np.inf
    k = int(np.argmin(h))
    y0, y1, y2 = y[k - 1, 1], y[k, 1], y[k + 1, 1]
    s = 0.5 * (y0 - y2) / (y0 - 2 * y1 + y2)
    j, f = (k, s) if s >= 0 else (k - 1, 1 + s)
    return (1 - f) * ts[j] + f * ts[j + 1], (1 - f) * y[j] + f * y[j + 1]


@pytest.fixture(scope="module")
def default_swing(fmus):
    """The default swing's clubhead at its lowest point (parabola through the samples, 0.5 ms apart)."""
    names = vec("head_r") + vec("head_v") + vec("face_r") + ["defl_lead", "energy_total", "defl_toe"]
    ts, y = run(fmus["golf_mono"], {}, 0.40, 5e-4, names)
    assert np.all(np.isfinite(y))
    t, lp = low_point(ts, y)
    r, v, f = lp[0:3], lp[3:6], lp[6:9]
    out = dict(t=t, r=r, v=v, speed=float(np.linalg.norm(v)), face_r=f, defl_lead=lp[9],
               lowest_face_m=float(np.min(y[ts > 0.15, 7])),
               peak_toe_m=float(np.max(np.abs(y[ts <= t, 11]))))   # the swing's |toe| peak up to the low point
    # printed: what the tests below assert (or mark as the default's known gaps)
    print(f"\ndefault swing: low point at t = {t:.4f} s, head CoM {np.round(r, 3)} m, speed {out['speed']:.2f} m/s, "
          f"lead deflection {out['defl_lead'] * 100:.1f} cm, lowest face centre {out['lowest_face_m'] * 100:.1f} cm, "
          f"peak toe {out['peak_toe_m'] * 100:.1f} cm")
    return out


def test_default_swing(default_swing):
    """The default swing (docs/golfer.md §5) can strike a legally teed ball: at the lowest point of
    the clubhead CoM path the head is above the ground and the face centre low enough for a ball on
    a tee of at most 4 in (Rules of Golf; ball radius 21.3 mm, Table 7)."""
    s = default_swing
    # at the lowest point of the CoM path its velocity is horizontal (the parabola's vertex): < 0.5 deg
    assert abs(s["v"][1]) < math.radians(0.5) * s["speed"]
    assert 0.0 < s["r"][1]
    assert s["lowest_face_m"] <= 0.0213 + 0.1016


@pytest.mark.xfail(strict=True, reason="the default F (docs/golfer.md §13.8: nothing acts before the top) reaches its "
                   "CoM low point at 0.3013 s and strikes at 0.311 s, past the quoted tour range's 0.30 s (the human "
                   "check's target 0.25-0.32 s is met); E' (0.276 s) met it, S (0.234 s) did not")
def test_default_downswing_duration_is_published(default_swing):
    """Met while E' was the default (docs/golfer.md §13.6: the CoM low point at 0.276 s, the strike at
    0.286 s); the default F (§13.8) is 1.3 ms past the range's end at its low point."""
    # docs/parameters.md §4 [pub]: downswing 0.25-0.30 s (a quoted tour figure: 0.264 s)
    assert 0.25 <= default_swing["t"] <= 0.30


def test_default_peak_toe_deflection_is_a_drivers(default_swing):
    """Met since F became the default (docs/golfer.md §13.8: nothing acts before the top; 14.0 cm in the
    co-simulation); E' lagged 18.2 cm, S 33.6 cm (strict xfails until then)."""
    # the human check's target (orchestration/analysis/fingerprint.py, issue 25): |toe| <= 15 cm through the
    # swing (a stiff shaft's peak lag 'can exceed 3 inches', ClubTimes 2021 [weak]; this club under a human
    # grip motion <= 5 cm without face roll, docs/reproduction.md §2)
    assert default_swing["peak_toe_m"] <= 0.15


@pytest.mark.xfail(strict=True, reason="the default F (docs/golfer.md §13.8) strikes 10 ms after its CoM low point "
                   "(an upward strike, attack +10.5 deg): its lead is 2.6 cm at the low point, just under Table 10's "
                   "2.7 cm, and 3.2 cm at the strike (tests/drive/test_default_drive_human.py); E' bent 3.2 cm here")
def test_default_shaft_bend_is_a_measured_drivers(default_swing):
    """Met from the two planes to E' (docs/golfer.md §13.4–13.6: E' 3.2 cm at the CoM low point, 3.9 cm
    at impact); the printed golfer's default bent it 18.5 cm. golf_mono has no ball: the CoM low point
    stands for the strike."""
    # paper Table 10: lead deflection at impact, experiments 2.7 to 6.5 cm (the paper's model: 4.1 cm)
    assert 0.027 <= default_swing["defl_lead"] <= 0.065


def test_default_clubhead_speed_is_a_golfers(default_swing):
    """Met since the two planes (today, E', 42.8 m/s at the CoM low point, 43.3 m/s at impact, docs/golfer.md
    §13.6); the printed golfer's default swung 35.2 m/s (a strict xfail until then)."""
    # [pub] driver clubhead speeds: typical recreational male ~85 mph (38.0 m/s), PGA Tour average
    # ~113 mph (50.5 m/s) (launch-monitor averages); the paper's model golfer 41.5 m/s (§4), MacKenzie's
    # 41.9 m/s. A default golfer should swing like some golfer in that range.
    assert 38.0 <= default_swing["speed"] <= 50.5
