"""The strike search (paper §2.5.1): where in the swing should the ball be struck?

"For every point where the clubhead is within 4 cm of its lowest (approximately 900 points per
swing), the impact and aerodynamic analysis is performed and the value of the objective function
(17) calculated. The point with the highest value is selected [...]. For all impact calculations,
the ball is assumed to strike the clubface at the projected CoM location."

The turf (drive/turf.py): with the club's sole geometry, a candidate at or after the first instant
the sole is below the ground is a fat shot and is refused; a swing whose every legal ball position
is fat raises NoLegalBall saying so, its ``violation_m`` how far the sole went below the ground.

Candidates lie between communication points about ``CANDIDATE_SPACING_M`` of face travel apart
(``dense_candidates``, vectorised); a ball must sit on the ground or on a legal tee. The paper
evaluates every candidate (``exhaustive=True``); by default a coarse pass over every
``COARSE_STRIDE``-th candidate is followed by an exhaustive pass around its best local maxima, which
finds the same best candidate (tests/drive/test_search.py) for a tenth of the evaluations.
Frames: docs/frames.md.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from golfsim.orchestration.drive.evaluate import LaunchEvaluator
from golfsim.orchestration.drive.swing import SwingTrace
from golfsim.orchestration.drive.turf import SoleGeometry, first_below_ground

BAND_M = 0.04                  # paper §2.5.1: candidates where the clubhead is within 4 cm of its lowest point
CANDIDATE_SPACING_M = 0.0004   # paper: ~900 candidates; ~0.4 mm of face travel apart
MAX_TEE_HEIGHT_M = 0.1016      # Rules of Golf: a tee no longer than 4 in, so the ball bottom at most 4 in up
COARSE_STRIDE = 16             # coarse pass: every 16th candidate (~6 mm of face travel)
REFINE_PEAKS = 3               # refine around this many best local maxima of the coarse pass


class NoLegalBall(ValueError):
    """No candidate puts the ball on the ground or a legal tee. ``violation_m``: how far the ball
    would have to sit above the highest legal position (> 0), or below the ground (< 0); for a fat
    shot the sole's depth below the ground (> 0). ``hub_change_m``: the signed move of
    golfer.hub_height the message advises (+ raise, − lower; nan: no hub move helps, e.g. no strike)."""

    def __init__(self, message: str, violation_m: float, hub_change_m: float = math.nan):
        super().__init__(message)
        self.violation_m = violation_m
        self.hub_change_m = hub_change_m


@dataclass
class Candidates:
    """Candidate strikes as arrays (global frame): time, ball centre touching the face centre along
    its normal, clubhead CoM state (head_R: global <- clubhead frame C)."""

    t: np.ndarray
    ball_r: np.ndarray
    head_r: np.ndarray
    head_v: np.ndarray
    head_w: np.ndarray
    head_R: np.ndarray

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class Candidate:
    time_s: float
    ball_r: np.ndarray
    head_r: np.ndarray
    head_v: np.ndarray
    head_w: np.ndarray
    head_R: np.ndarray
    result: dict = field(default_factory=dict)


def _orthonormal(R: np.ndarray) -> np.ndarray:
    """The nearest rotations (polar factors) of (n, 3, 3) matrices, by SVD (the reference of
    :func:`blend_rotations`)."""
    u, _, vt = np.linalg.svd(R)
    return u @ vt


def blend_rotations(R0: np.ndarray, R1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The polar factor of (1 - s) R0 + s R1 for rotations R0, R1 ((n, 3, 3)) and s ((n,)) in closed
    form: with R0^T R1 a turn by theta about the unit axis a, (1 - s) I + s R0^T R1 leaves a fixed and
    scales and turns the plane normal to a by ((1 - s) + s cos theta, s sin theta), so its polar factor
    is the turn about a by phi = atan2(s sin theta, (1 - s) + s cos theta) and the result is
    R0 Rot(a, phi) = cos phi R0 + sin phi R0 [a]x + (1 - cos phi) (R0 a) a^T (Rodrigues), written out
    by columns. Equal to ``_orthonormal`` of the blend to round-off for rotations
    (tests/drive/test_search.py); no SVD per candidate."""
    r0 = np.ascontiguousarray(R0.reshape(-1, 9).T).reshape(3, 3, -1)   # r0[i, j]: (R0)_ij over the n
    r1 = np.ascontiguousarray(R1.reshape(-1, 9).T).reshape(3, 3, -1)
    Q = (r0[:, :, None] * r1[:, None, :]).sum(axis=0)             # Q[i, j] = (R0^T R1)_ij
    wx, wy, wz = 0.5 * (Q[2, 1] - Q[1, 2]), 0.5 * (Q[0, 2] - Q[2, 0]), 0.5 * (Q[1, 0] - Q[0, 1])
    sin_t = np.sqrt(wx * wx + wy * wy + wz * wz)                  # sin theta (theta in [0, pi))
    cos_t = 0.5 * (Q[0, 0] + Q[1, 1] + Q[2, 2] - 1.0)
    phi = np.arctan2(s * sin_t, (1.0 - s) + s * cos_t)
    inv = np.divide(1.0, sin_t, out=np.zeros_like(sin_t), where=sin_t > 1e-300)   # a = 0: no turn
    a0, a1, a2 = wx * inv, wy * inv, wz * inv                     # the unit axis
    c0, c1, c2 = r0[:, 0], r0[:, 1], r0[:, 2]                     # R0's columns, (3, n)
    c, sn = np.cos(phi), np.sin(phi)
    ra = (1.0 - c) * (c0 * a0 + c1 * a1 + c2 * a2)                # (1 - cos phi) R0 a
    out = np.empty_like(r0)
    out[:, 0] = c * c0 + sn * (c1 * a2 - c2 * a1) + ra * a0       # R0 [a]x e_j = R0 (a x e_j)
    out[:, 1] = c * c1 + sn * (c2 * a0 - c0 * a2) + ra * a1
    out[:, 2] = c * c2 + sn * (c0 * a1 - c1 * a0) + ra * a2
    return np.ascontiguousarray(out.reshape(9, -1).T).reshape(-1, 3, 3)


def dense_candidates(tr: SwingTrace, ball_radius_m: float, spacing_m: float = CANDIDATE_SPACING_M,
                     band_m: float = BAND_M) -> Candidates:
    """Clubhead states between communication points where the head is within band_m of its lowest
    point, about spacing_m of face travel apart: positions by cubic Hermite (positions + velocities),
    velocities linearly, orientation linearly then re-orthonormalised (its polar factor, in closed
    form: :func:`blend_rotations`). The band is the candidates' own (interpolated) head height within
    band_m of the trace's lowest, so its edges do not move with the communication step (the
    intervals that cross an edge are interpolated and cut there). The ball sits on the face-centre
    normal, touching the face (the paper strikes at the projected CoM)."""
    y = tr.head_r[:, 1]
    y_top = y.min() + band_m
    band = np.flatnonzero(y <= y_top)
    if band.size == 0 or len(tr.t) < 2:
        z = np.zeros((0, 3))
        return Candidates(np.zeros(0), z, z, z, z, np.zeros((0, 3, 3)))
    # the intervals with a sample in the band: the one entering it too, and the one leaving it
    ks = np.arange(max(int(band[0]) - 1, 0), int(min(band[-1], len(tr.t) - 2)) + 1)
    travel = np.linalg.norm(tr.face_r[ks + 1] - tr.face_r[ks], axis=1)
    n_sub = np.maximum(1, np.ceil(travel / spacing_m).astype(int))
    k = np.repeat(ks, n_sub)                                       # interval of each candidate
    first = np.repeat(np.cumsum(n_sub) - n_sub, n_sub)              # each candidate's interval's first
    s = ((np.arange(len(k)) - first) / np.repeat(n_sub, n_sub))[:, None]  # position within it, [0, 1)
    dt = (tr.t[k + 1] - tr.t[k])[:, None]
    s2, s3 = s**2, s**3
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2

    def herm(p, v0, v1):
        return h00 * p[k] + h10 * dt * v0 + h01 * p[k + 1] + h11 * dt * v1

    head_r = herm(tr.head_r, tr.head_v[k], tr.head_v[k + 1])
    inside = head_r[:, 1] <= y_top                                 # the band's edges, interpolated
    k, s, dt, head_r = k[inside], s[inside], dt[inside], head_r[inside]
    h00, h10, h01, h11 = h00[inside], h10[inside], h01[inside], h11[inside]

    def lin(a):
        return (1 - s) * a[k] + s * a[k + 1]

    face_v = tr.head_v + np.cross(tr.head_w, tr.face_r - tr.head_r)
    face_r = herm(tr.face_r, face_v[k], face_v[k + 1])
    n = lin(tr.face_n)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    R = blend_rotations(tr.head_R[k], tr.head_R[k + 1], s[:, 0])
    return Candidates(tr.t[k] + s[:, 0] * dt[:, 0], face_r + ball_radius_m * n, head_r, lin(tr.head_v),
                      lin(tr.head_w), R)


def legal(c: Candidates, ball_radius_m: float, ground_y_m: float = 0.0,
          max_tee_m: float = MAX_TEE_HEIGHT_M) -> np.ndarray:
    """Mask of candidates whose ball sits on the ground or on a legal tee (paper: "at a legal tee
    height"; ``max_tee_m``: the highest ball bottom above the ground, the rules' 4 in unless a study
    lifts it to replay a swing whose face no longer reaches a legal tee)."""
    y = c.ball_r[:, 1]
    return (y >= ground_y_m + ball_radius_m - 1e-9) & (y <= ground_y_m + ball_radius_m + max_tee_m)


def raise_needed_m(trace: SwingTrace, c: Candidates, ball_y_m: np.ndarray, sole: SoleGeometry, ground_y_m: float,
                   max_tee_m: float = MAX_TEE_HEIGHT_M) -> float | None:
    """The least raise of the hub (m) after which some candidate is a legal ball that is not a fat
    shot: its ball bottom (``ball_y_m`` above the ground now) on a legal tee, and the sole above the
    ground at it and at every swing sample before it. None if no raise does (the tee's band is
    narrower than the sole's dip)."""
    sole_tr = sole.lowest_y(trace.head_r, trace.head_R) - ground_y_m
    before = np.minimum.accumulate(sole_tr)[np.clip(np.searchsorted(trace.t, c.t, side="right") - 1, 0, None)]
    lowest_sole = np.minimum(before, sole.lowest_y(c.head_r, c.head_R) - ground_y_m)
    r = np.maximum(-ball_y_m, -lowest_sole)
    ok = r + ball_y_m <= max_tee_m
    return float(r[ok].min()) if ok.any() else None


def no_legal_ball(tr: SwingTrace, c: Candidates, ball_radius_m: float, ground_y_m: float,
                  sole: SoleGeometry | None = None) -> NoLegalBall:
    """The error for a swing with no legal strike, with advice that fits where the face passes (and,
    with the club's ``sole``, a raise after which the sole also clears the turf)."""
    k = tr.low_point_index()
    ball_y = c.ball_r[:, 1] - ground_y_m - ball_radius_m if len(c) else tr.face_r[:, 1] - ground_y_m
    lowest, highest = float(ball_y.min()), float(ball_y.max())
    if lowest > MAX_TEE_HEIGHT_M:
        v = lowest - MAX_TEE_HEIGHT_M
        msg = (f"no legal ball position: near its low point (t = {tr.t[k]:.3f} s) a ball on the clubface centre would "
               f"sit {lowest * 100:.2f} cm above the ground, higher than a tee of at most {MAX_TEE_HEIGHT_M * 100:.2f} cm "
               f"allows; lower golfer.hub_height by at least {v * 100:.2f} cm, or re-optimise the swing for this set-up (golfsim optimize with the same "
               "--set/--params)")
        hub_change = -v
    else:
        v = highest  # < 0: the face stays below the ground all through the band
        need = -highest
        if sole is not None and len(c):
            r = raise_needed_m(tr, c, ball_y, sole, ground_y_m)
            need = max(need, r) if r is not None else need
        msg = (f"no legal ball position: near its low point (t = {tr.t[k]:.3f} s) the clubface centre passes "
               f"{-highest * 100:.2f} cm or more below the ground, so the ball cannot sit on its centre; raise "
               f"golfer.hub_height by at least {need * 100:.2f} cm (the sole clearing the turf before the strike), "
               "or re-optimise the swing for this set-up (golfsim optimize with the same --set/--params)")
        hub_change = need
    return NoLegalBall(msg, v, hub_change)


@dataclass
class SearchResult:
    best: Candidate
    n_candidates: int          # legal candidates of the swing
    n_evaluated: int           # impact + flight evaluations made
    search_s: float
    per_candidate_us: float    # per evaluation
    exhaustive: bool


def _evaluate(ev: LaunchEvaluator, c: Candidates, j: int) -> dict:
    return ev.evaluate(c.head_r[j], c.head_v[j], c.head_w[j], c.head_R[j], c.ball_r[j])


def not_fat(trace: SwingTrace, c: Candidates, sole: SoleGeometry, ground_y_m: float) -> np.ndarray:
    """Mask of candidates struck before the sole has touched the ground: the candidate's own sole is
    above the ground and no sample of the swing before it had the sole below."""
    t_fat, _, _ = first_below_ground(trace.t, sole.lowest_y(trace.head_r, trace.head_R), ground_y_m)
    return (c.t < t_fat) & (sole.lowest_y(c.head_r, c.head_R) >= ground_y_m)


def fat_shot(trace: SwingTrace, c: Candidates, tee_ok: np.ndarray, sole: SoleGeometry, ground_y_m: float) -> NoLegalBall:
    """The error for a swing whose every legal ball position is struck after the sole hit the ground."""
    t_first = float(c.t[tee_ok].min())
    upto = trace.t <= t_first
    sole_y = sole.lowest_y(trace.head_r[upto], trace.head_R[upto])
    _, low_m, t_low = first_below_ground(trace.t[upto], sole_y, ground_y_m)
    depth = max(-low_m, float(ground_y_m - sole.lowest_y(c.head_r[tee_ok], c.head_R[tee_ok]).max()), 1e-6)
    return NoLegalBall(
        f"fat shot: the clubhead's sole passes {depth * 100:.2f} cm below the ground (lowest at t = {t_low:.3f} s) "
        f"before or through every legal ball position (the first at t = {t_first:.3f} s), so the club would hit the "
        f"turf first; raise golfer.hub_height by at least {depth * 100:.2f} cm, or re-optimise the swing for this "
        "set-up (golfsim optimize with the same --set/--params)", depth, depth)


def strike_search(trace: SwingTrace, evaluator: LaunchEvaluator, ball_radius_m: float, ground_y_m: float = 0.0,
                  exhaustive: bool = False, stride: int = COARSE_STRIDE,
                  max_tee_m: float = MAX_TEE_HEIGHT_M, sole: SoleGeometry | None = None) -> SearchResult:
    """The best legal strike of a swing by eq. 17 (see the module docstring); ``sole``: the club's
    sole, whose candidates after it touched the ground are refused (None: no turf check)."""
    allc = dense_candidates(trace, ball_radius_m)
    tee_ok = legal(allc, ball_radius_m, ground_y_m, max_tee_m)
    if not tee_ok.any():
        raise no_legal_ball(trace, allc, ball_radius_m, ground_y_m, sole)
    ok = np.flatnonzero(tee_ok & not_fat(trace, allc, sole, ground_y_m) if sole is not None else tee_ok)
    if ok.size == 0:
        raise fat_shot(trace, allc, tee_ok, sole, ground_y_m)
    t0 = time.perf_counter()
    values: dict[int, float] = {}

    def f(i: int) -> float:            # i indexes ok (the legal candidates, in time order)
        if i not in values:
            j = int(ok[i])
            values[i] = evaluator.objective(allc.head_r[j], allc.head_v[j], allc.head_w[j], allc.head_R[j],
                                            allc.ball_r[j])
        return values[i]

    n = ok.size
    if exhaustive or n <= 3 * stride:
        for i in range(n):
            f(i)
    else:
        # coarse pass: every stride-th legal candidate and the ends of every contiguous legal run
        breaks = np.flatnonzero(np.diff(ok) > 1)
        ends = set(np.concatenate([[0], breaks, breaks + 1, [n - 1]]).tolist())
        coarse = sorted(set(range(0, n, stride)) | ends)
        for i in coarse:
            f(i)
        vals = np.array([values[i] for i in coarse])
        peaks = [j for j in range(len(coarse))
                 if (j == 0 or vals[j] >= vals[j - 1]) and (j == len(coarse) - 1 or vals[j] >= vals[j + 1])]
        peaks = sorted(peaks, key=lambda j: -vals[j])[:REFINE_PEAKS]
        for j in peaks:
            lo = coarse[j - 1] if j > 0 else coarse[j]
            hi = coarse[j + 1] if j < len(coarse) - 1 else coarse[j]
            for i in range(lo, hi + 1):
                f(i)
    best_i = max(values, key=lambda i: (values[i], -i))
    if values[best_i] == -math.inf:
        # legal ball positions, but the face closes on none of them (open or hooded face): no strike.
        # For an optimiser it is barely infeasible: ranked below every strike and above every swing
        # that misses the legal tee heights (their violation is a height, >= 1e-6 m in practice)
        raise NoLegalBall(f"no strike: at every legal ball position near the low point the clubface does not "
                          f"close on the ball ({len(values)} candidates evaluated)", 1e-6)
    j = int(ok[best_i])
    # the best's whole result: evaluated once more (the FMUs are reset per candidate: the same numbers)
    best = Candidate(float(allc.t[j]), allc.ball_r[j].copy(), allc.head_r[j].copy(), allc.head_v[j].copy(),
                     allc.head_w[j].copy(), allc.head_R[j].copy(), _evaluate(evaluator, allc, j))
    dt = time.perf_counter() - t0
    return SearchResult(best, int(n), len(values), dt, dt / len(values) * 1e6, exhaustive or n <= 3 * stride)
