"""The strike search: the coarse pass + refinement finds the same best candidate as the paper's
exhaustive search; candidates interpolate the trace; the legal-tee rule; no-legal-ball errors."""
from __future__ import annotations

import math

import numpy as np
import pytest

from golfsim.orchestration.drive.search import MAX_TEE_HEIGHT_M, NoLegalBall, dense_candidates, legal
from golfsim.orchestration.drive.session import DriveError, DriveSession, impact_parameters_from_club

DEG = math.pi / 180

# swings with a legal strike: the default (the two planes' optimum, docs/golfer.md §13.4, which sweeps the
# turf) and variations inside Table 8's bounds (initial angles, a timing) at higher hubs, where the
# sole clears the ground and the band's legal part is long (the search must hold wherever the band
# lies and however much of it is legal)
SWINGS = [
    {},
    {"golfer": {"hub_height": 1.40}},
    {"golfer": {"hub_height": 1.42}},
    {"golfer": {"hub_height": 1.41, "wrist_q0": 109 * DEG, "shoulder_q0": 69 * DEG}},
    {"golfer": {"hub_height": 1.41, "torso_t_off": 0.30}},
]


@pytest.fixture(scope="module")
def session(fmu_paths):
    with DriveSession() as s:
        yield s


@pytest.mark.parametrize("params", SWINGS)
def test_coarse_and_refined_search_finds_the_exhaustive_best(session, params):
    session.system.component("golfer").parameters.clear()
    session.set_parameters(params)
    sw = session.swing()
    fast, _ = session.search(sw)
    full, _ = session.search(sw, exhaustive=True)
    assert full.exhaustive and not fast.exhaustive
    assert fast.n_evaluated < full.n_evaluated / 5          # "a fraction of the cost"
    # the same candidate (same instant), hence the same objective, bit for bit
    assert fast.best.time_s == full.best.time_s
    assert fast.best.result["objective_m"] == full.best.result["objective_m"]


def test_candidates_interpolate_the_trace(session):
    session.system.component("golfer").parameters.clear()
    sw = session.swing()
    tr = sw.trace
    c = dense_candidates(tr, 0.0213)
    # candidates at communication points reproduce the trace exactly; between them they move
    # about 0.4 mm of face travel apart (the paper's ~900 points per 4 cm band)
    at_grid = np.isin(c.t, tr.t)
    k = np.searchsorted(tr.t, c.t[at_grid])
    np.testing.assert_allclose(c.head_r[at_grid], tr.head_r[k], rtol=0, atol=1e-15)
    np.testing.assert_allclose(c.head_v[at_grid], tr.head_v[k], rtol=0, atol=1e-15)
    face = c.ball_r - 0.0213 * (c.ball_r - c.head_r) / np.linalg.norm(c.ball_r - c.head_r, axis=1)[:, None]
    assert np.max(np.linalg.norm(np.diff(c.ball_r, axis=0), axis=1)) < 0.0008
    assert len(c) > 900 and face.shape == c.ball_r.shape
    # the band: every candidate's own (interpolated) clubhead CoM within 4 cm of the lowest point, and
    # the band reaches its edges: the last candidate within one candidate spacing's rise of it on the
    # way up (the face travels <= 0.4 mm between candidates, so the head rises less than that)
    top = tr.head_r[:, 1].min() + 0.04
    assert np.all(c.head_r[:, 1] <= top)
    assert c.head_r[-1, 1] > top - 0.0008


def test_a_ball_is_legal_only_on_the_ground_or_a_legal_tee(session):
    sw = session.swing()
    c = dense_candidates(sw.trace, 0.0213)
    ok = legal(c, 0.0213, 0.0)
    y = c.ball_r[:, 1] - 0.0213
    assert np.all((y[ok] >= -1e-9) & (y[ok] <= MAX_TEE_HEIGHT_M))
    assert not np.any((y[~ok] >= 0) & (y[~ok] <= MAX_TEE_HEIGHT_M))


def test_a_swing_above_any_tee_has_no_legal_ball_and_says_how_far(session):
    session.system.component("golfer").parameters.clear()
    session.set_parameters({"golfer": {"hub_height": 1.6}})
    try:
        sw = session.swing()
        with pytest.raises(NoLegalBall) as e:
            session.search(sw)
        # 32 cm higher hub: the lowest ball sits ~ 32 cm higher than with the default hub, whose
        # lowest candidate ball is ~ 3 cm above ground; far above the 10.16 cm tee
        assert 0.15 < e.value.violation_m < 0.35
        assert "lower golfer.hub_height" in str(e.value)
        # the advised hub move is signed: lower (−) by the same miss the message states
        assert e.value.hub_change_m == pytest.approx(-e.value.violation_m)
        ev = session.evaluate()
        assert not ev.feasible and ev.violation_m == pytest.approx(e.value.violation_m)
    finally:
        session.system.component("golfer").parameters.clear()


def test_a_swing_below_the_ground_says_raise_the_hub(session):
    session.set_parameters({"golfer": {"hub_height": 0.9}})
    try:
        sw = session.swing()
        with pytest.raises(NoLegalBall) as e:
            session.search(sw)
        assert e.value.violation_m < 0 and "raise golfer.hub_height" in str(e.value)
        # raise (+) by at least the face's depth below the ground (more when the sole needs it)
        assert e.value.hub_change_m >= -e.value.violation_m > 0
    finally:
        session.system.component("golfer").parameters.clear()


def test_impact_parameters_come_from_the_club_and_a_missing_name_is_an_error(session):
    sw = session.swing()
    p = impact_parameters_from_club(session.master, sw.trace)
    club = session.master.fmu("club")
    assert p["head_mass"] == club.get("head_mass") and p["loft"] == club.get("loft")
    assert p["head_inertia[2,2]"] == club.get("head_I[2,2]")
    # the CoM relative to the face centre, in the clubhead frame, at any sample (a rigid head)
    k = len(sw.trace.t) // 3
    rel = sw.trace.head_R[k].T @ (sw.trace.head_r[k] - sw.trace.face_r[k])
    np.testing.assert_allclose([p[f"com_offset[{i}]"] for i in (1, 2, 3)], rel, rtol=0, atol=1e-12)
    with pytest.raises(DriveError, match="impact.no_such"):
        import golfsim.orchestration.drive.impact as d
        saved = dict(d.HEAD_PARAMETERS)
        d.HEAD_PARAMETERS["head_mass"] = "no_such"
        try:
            impact_parameters_from_club(session.master, sw.trace)
        finally:
            d.HEAD_PARAMETERS.clear()
            d.HEAD_PARAMETERS.update(saved)


def test_blended_rotations_are_the_polar_factor_of_the_blend():
    """blend_rotations (closed form) against the SVD polar factor of (1 - s) R0 + s R1, for turns of
    every size up to near a half turn, tiny ones and none; and the blend at s = 0 and 1 is R0, R1."""
    from scipy.spatial.transform import Rotation

    from golfsim.orchestration.drive.search import _orthonormal, blend_rotations
    rng = np.random.default_rng(3)
    n = 2000
    R0 = Rotation.random(n, random_state=4).as_matrix()
    angle = np.concatenate([rng.uniform(0, 3.1, n - 20), np.full(10, 1e-9), np.zeros(10)])
    turn = Rotation.from_rotvec(Rotation.random(n, random_state=5).as_rotvec() /
                                np.linalg.norm(Rotation.random(n, random_state=5).as_rotvec(), axis=1)[:, None]
                                * angle[:, None]).as_matrix()
    R1 = R0 @ turn
    s = rng.uniform(0, 1, n)
    ref = _orthonormal((1 - s)[:, None, None] * R0 + s[:, None, None] * R1)
    # round-off of a dozen products of unit-size numbers (the SVD's own is of the same order)
    np.testing.assert_allclose(blend_rotations(R0, R1, s), ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(blend_rotations(R0, R1, np.zeros(n)), R0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(blend_rotations(R0, R1, np.ones(n)), R1, rtol=0, atol=1e-13)


def test_the_best_strike_does_not_move_with_the_communication_step():
    """The strike search's band is cut at its interpolated 4 cm edge, so the best strike of the default
    swing is the same strike at 0.2 ms (the default step) and at the 0.1 ms reference: issue 27's
    accuracy rule, clubhead speed within 0.01 % and carry within 2 cm (measured: +0.0008 %, +0.6 cm;
    before the cut, +0.011 % and +26 cm: the band reached one step past its edge, and F's best strike
    sits on it)."""
    from golfsim.orchestration.drive.session import DriveSession
    from golfsim.orchestration.drive.system import load_golf_system
    out = {}
    for h in (2e-4, 1e-4):
        system = load_golf_system()
        system.settings.step_size = h
        with DriveSession(None, system=system) as s:
            out[h] = s.evaluate()
    fine, default = out[1e-4], out[2e-4]
    assert fine.feasible and default.feasible
    assert abs(default.clubhead_speed_mps / fine.clubhead_speed_mps - 1) < 1e-4     # the rule's 0.01 %
    assert abs(default.carry_m - fine.carry_m) < 0.02                               # the rule's 2 cm
