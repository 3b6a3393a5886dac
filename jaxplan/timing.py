"""Time parameterisation of geometric joint paths (thesis §2.2.3.3), corner blends and a jerk limit.

Public: :func:`parameterize`, :func:`parameterize_batch` (velocity/acceleration, optional jerk limits →
:class:`jaxplan.trajectory.JointTrajectory`), :func:`blend` (corner rounding within a deviation bound →
:class:`Blend`).

A geometric path is a polyline in joint space, waypoints ``(T, dof)``. It is turned into a
:class:`JointTrajectory` — points with positions, velocities, accelerations and ``time_from_start`` —
that respects per-joint velocity and acceleration limits, starts and ends at rest and lies on the
polyline.

Scheme (blend-free, time-optimal-ish path-parameter profiling, TOPP-RA style on a polyline)
-----------------------------------------------------------------------------------------
* **Path parameter.** ``s`` is the joint-space arc length (Euclidean norm) along the polyline; edge ``k``
  has unit direction ``u_k``. Consecutive duplicate waypoints (< 1e-12 rad apart) are dropped, and so are
  interior waypoints where the direction does not change (< 1e-9 rad; a densified straight edge).
* **Corners.** At an interior waypoint whose direction change ``angle(u_{k-1}, u_k)`` exceeds
  ``corner_angle`` (default 10°) the motion **stops** (zero velocity), so the executed motion turns the
  corner exactly. Nearly collinear corners (the dense ≤ 1° paths jaxplan produces) are **passed at speed**:
  the reported velocity there points along the bisector of ``u_{k-1}`` and ``u_k``, and along each edge the
  reported tangent rotates linearly (then normalised) from the bisector at one end to the bisector at the
  other, so the direction change is spread over the edge (as a smooth curve would, acceleration ≈
  speed² · curvature) instead of being a velocity jump. A corner where a "stored" and an "online"
  segment meet is treated like any other corner: passed at speed if nearly collinear, else a stop;
  either way it is one point with one velocity.
* **Grid.** Output points are the waypoints plus subdivisions of each edge (edges longer than ``max_step``
  are split, edges ending in a stop or the path ends get at least ``min_pieces`` pieces so the
  accelerate/cruise/brake profile is resolved). Every point lies on the polyline.
* **Discrete model.** Point ``i`` has path speed ``σ_i ≥ 0`` and reported velocity ``v_i = σ_i t_i``
  (``t_i`` unit tangent). Between points ``i`` and ``i+1`` (always inside one edge, length ``ℓ_i``) the
  path acceleration is constant, so ``Δt_i = 2 ℓ_i / (σ_i + σ_{i+1})`` and the reported (piecewise
  constant) joint acceleration is ``a_i = (v_{i+1} − v_i) / Δt_i``; the executed motion moves along the
  edge, ``q(τ) = p_i + (p_{i+1} − p_i) · (σ_i τ + ½ α_i τ²) / ℓ_i``, which :meth:`JointTrajectory.sample`
  evaluates. Hence velocities are continuous at every point (including segment joins) by construction:
  ``v_i + a_i Δt_i = v_{i+1}``.
* **Constraints** in ``x_i = σ_i²`` (linear, TOPP-RA style): velocity ``x_i ≤ min_j (vmax_j / w_j)²`` over the
  reported tangent and the adjacent edge directions; acceleration per joint at both ends of the cubic a
  controller interpolates through an interval's end positions and velocities (`_hermite_rows`: its
  accelerations are ``(x A + x' B + σσ' (A + B)) / 4ℓ`` for fixed vectors ``A``, ``B``, bounded through
  ``σσ' ≤ (x + x')/2``; their mean is the reported ``a_i``, so that is bounded too; exact on straight edges),
  plus the executed along-edge acceleration ``|u_j| |x' − x| ≤ 2 ℓ amax_j``. (Bounding only ``a_i`` let a
  controller's cubics reach 2.3× (UR10) and 5.5× (FANUC) the limit at corners passed at speed, measured on
  planned approaches; the cubic rows cost those motions ~0.7 % of their duration on average, ≤ 10 %.) Each interval's constraints are a convex polygon containing
  ``(0, 0)``, so the controllable sets are intervals ``[0, X_i]``: a **backward pass** computes ``X_i``
  in closed form (pairwise elimination of ``x'``), a **forward pass** takes the greedy maximum
  ``x_{i+1}``. The result satisfies every limit exactly (up to float rounding) and is time-optimal on a
  straight segment up to the grid (the switch intervals are chords).

Blends (:func:`blend`)
---------------------
Sharp corners stop the arm. :func:`blend` replaces each corner of a polyline (direction change above
``min_angle``) by a quintic Bézier from ``A`` (arc ``d`` before the corner ``P``) to ``C`` (``d`` after)
with control points on the legs ``A→P`` and ``P→C`` (three collinear at each end: G2, the curvature
starts from zero, so acceleration stays continuous at speed). ``d`` is chosen so that the blend stays
within ``max_deviation`` of the input polyline, and blends of neighbouring corners do not overlap. The
result is a dense polyline (≤ ``max_step`` per joint, ≤ ``max_turn`` of turning between samples) plus a
*guaranteed* deviation bound: the distance to one segment is convex, so on a chord ``[x_m, x_{m+1}]`` it
is at most ``max(d(x_m, e), d(x_{m+1}, e))`` for any input edge ``e``; the bound is the largest over
chords of the best ``e``. Blending in joint space leaves a non-linear constraint manifold (the OPW
tool-vertical chart) by up to the deviation, so the caller re-checks the blend windows
(``Blend.windows``) for collision and tool tilt and falls back to the unblended path if that fails.
Every sample of the blended path is then passed at speed by :func:`parameterize` (no needless stops,
also where a stored and an online segment meet).

Jerk limit (``parameterize(..., jerk=...)``)
--------------------------------------------
The jerk of a trajectory is :meth:`JointTrajectory.jerks` (the slope of the acceleration through the
interval midpoints). With a limit, the velocity/acceleration profile above is computed per rest-to-rest
portion and its path parameter is passed through a moving-average (FIR) filter of length ``τ``:
``s_f(t) = (1/τ) ∫_{t−τ}^{t} s``. An average of feasible speeds and accelerations is feasible on a
straight portion, and the path jerk becomes ``(α(t) − α(t − τ)) / τ``; ``τ`` is the shortest window on
a ladder that keeps ``|t_j| |α(t) − α(t − τ)| / τ ≤ jmax_j``. On a straight rest-to-rest move whose
unfiltered profile cruises for at least ``τ`` this is the time-optimal S-curve (``L/V + V/A + A/J``,
Biagiotti & Melchiorri 2012); a speed cap that creates such a cruise, and gentler accelerations for
short moves, are tried as candidates and the shortest filtered profile wins. The output points are exact
samples of the filtered motion (every waypoint at the time it is passed, plus samples about every
``τ/8``). Where the path curves, the average can exceed a limit (the curvature terms ``3 κ σ α`` and
``κ' σ³`` of the joint jerk, ``κ σ²`` of the acceleration); every limit is checked on the output, the
unfiltered profile is slowed down around each violation and filtered again (a few rounds), and a
remaining excess is removed by a uniform time scaling ``k`` (velocities ``/k``, accelerations ``/k²``,
jerks ``/k³``), so the result always keeps all three limits. Ruckig (time-optimal, phase-synchronised)
is the reference on straight segments; ``jaxplan/bench/timing.py`` compares.

Vectorisation: grid construction and constraint rows are numpy over all points of all paths of a batch at once;
the pass coefficients and the two passes, sequential over points, are one compiled program (two
``jax.lax.scan``, float64, padded to a power-of-two length so that few shapes compile), vectorised over the batch: :func:`parameterize_batch` runs all
paths through one pair of passes. A path that is one straight edge (after dropping collinear waypoints: a
straight joint motion) needs neither: every tangent is the edge direction, the rows reduce to
``|x' − x| ≤ 2ℓ A`` under ``x ≤ V²``, and the passes' answer is ``x(s) = min(V², 2As, 2A(L − s))`` in closed form.

Limitations: the jerk option is a check-and-correct scheme, not a third-order time-optimal solver: on
curved (blended) paths it is conservative, and it costs tens of milliseconds (offline use).
At a passed corner the executed direction (along the edge) and the reported tangent differ
by at most half the corner angle, so ``sample``'s derivative and the reported velocity differ by up to
``σ · 2 sin(angle / 4)`` near it; a controller interpolating splines through the points (positions and
velocities) deviates from the polyline between points by roughly ``ℓ · angle / 8`` — with
``max_step = 0.02`` rad and the 10° default at most ~3.5e-4 rad; lower ``corner_angle`` (or ``max_step``)
to tighten it, at the price of more stops. Speeds are limited only by joint velocity and acceleration
limits (no torque or Cartesian limits).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from jaxplan.paths import polyline_corners
from jaxplan.trajectory import JointTrajectory, check_waypoints

__all__ = ["Blend", "blend", "blendable", "corners_stop", "parameterize", "parameterize_batch", "parameterize_lines",
           "parameterize_many"]

_DUP_TOL = 1e-12
"""Consecutive waypoints closer than this [rad] are one waypoint."""
_COLLINEAR = 1e-9
"""Interior waypoints where the direction changes by less than this [rad] are dropped (the path is
unchanged; a densified straight edge is timed as one edge)."""


def _limits(value, dof: int, name: str) -> np.ndarray:
    x = np.asarray(value, dtype=np.float64)
    if x.shape != (dof,):
        raise ValueError(f"{name} must have shape (dof,) = ({dof},), got shape {x.shape}")
    bad = np.flatnonzero(~(np.isfinite(x) & (x > 0)))
    if len(bad):
        raise ValueError(f"{name} must be positive and finite, got {name}[{bad[0]}] = {x[bad[0]]}")
    return x


def _names(joint_names, dof: int) -> tuple[str, ...]:
    names = tuple(joint_names)
    if len(names) != dof or not all(isinstance(n, str) for n in names):
        raise ValueError(f"joint_names must be {dof} strings (one per path column), got {names!r}")
    return names


def _segments(segments, T: int) -> tuple[np.ndarray, tuple[str, ...]]:
    if segments is None:
        return np.zeros(1, dtype=np.int64), ("path",)
    segments = list(segments)
    if not segments:
        raise ValueError("segments must not be empty (omit it for a single segment)")
    starts, labels = [], []
    for k, item in enumerate(segments):
        try:
            start, label = item
        except (TypeError, ValueError):
            raise ValueError(f"segments[{k}] must be a (start waypoint index, label) pair, got {item!r}") from None
        if not isinstance(label, str):
            raise ValueError(f"segments[{k}] label must be a string, got {label!r}")
        if isinstance(start, bool) or not isinstance(start, (int, np.integer)) or not 0 <= start < T:
            raise ValueError(f"segments[{k}] start must be a waypoint index in [0, {T - 1}], got {start!r}")
        starts.append(int(start))
        labels.append(label)
    if starts[0] != 0:
        raise ValueError(f"segments[0] must start at waypoint 0, got {starts[0]}")
    if any(b < a for a, b in zip(starts, starts[1:])):
        raise ValueError(f"segment starts must be non-decreasing, got {starts}")
    return np.asarray(starts, dtype=np.int64), tuple(labels)


# ----------------------------------------------------------------------------------------------
# grid and constraints (numpy over all points of a batch of paths)


@dataclasses.dataclass
class _Path:
    """One cleaned polyline and its corner decisions."""

    W: np.ndarray  # (K+1, dof) waypoints without consecutive duplicates
    S: np.ndarray  # (K+1,) arc length at waypoints
    U: np.ndarray  # (K, dof) unit edge directions
    T0: np.ndarray  # (K, dof) tangent at the start of each edge
    T1: np.ndarray  # (K, dof) tangent at the end of each edge
    stop: np.ndarray  # (K+1,) bool, zero velocity at this waypoint
    seg_of_wp: np.ndarray  # (K+1,) segment index of each waypoint


def _prepare(W: np.ndarray, starts: np.ndarray, corner_angle: float) -> _Path:
    T = len(W)
    seg_of_wp = np.searchsorted(starts, np.arange(T), side="right") - 1
    if T > 1:
        keep = np.ones(T, dtype=bool)
        keep[1:] = np.linalg.norm(np.diff(W, axis=0), axis=1) >= _DUP_TOL
        # a dropped duplicate hands its segment start to the kept waypoint it duplicates
        new_index = np.cumsum(keep) - 1
        seg = np.full(int(keep.sum()), -1, dtype=np.int64)
        np.maximum.at(seg, new_index, seg_of_wp)
        W, seg_of_wp = W[keep], seg
    if len(W) > 2:  # collinear interior waypoints (e.g. a densified straight edge) that start no segment
        D = np.diff(W, axis=0)
        U = D / np.linalg.norm(D, axis=1, keepdims=True)
        keep = np.ones(len(W), dtype=bool)
        keep[1:-1] = (np.linalg.norm(U[1:] - U[:-1], axis=1) > _COLLINEAR) | (seg_of_wp[1:-1] != seg_of_wp[:-2])
        W, seg_of_wp = W[keep], seg_of_wp[keep]
    D = np.diff(W, axis=0)
    L = np.linalg.norm(D, axis=1)
    S = np.concatenate([[0.0], np.cumsum(L)])
    U = D / L[:, None] if len(L) else D
    stop = np.ones(len(W), dtype=bool)
    T0, T1 = U.copy(), U.copy()
    if len(U) >= 2:
        cosang = np.clip(np.einsum("kj,kj->k", U[:-1], U[1:]), -1.0, 1.0)
        passing = np.arccos(cosang) <= corner_angle
        stop[1:-1] = ~passing
        B = U[:-1] + U[1:]
        B /= np.linalg.norm(B, axis=1, keepdims=True)
        T1[:-1] = np.where(passing[:, None], B, U[:-1])
        T0[1:] = np.where(passing[:, None], B, U[1:])
    return _Path(W, S, U, T0, T1, stop, seg_of_wp)


def _initial_s(p: _Path, max_step: float, min_pieces: int) -> np.ndarray:
    L = np.diff(p.S)
    n = np.maximum(np.ceil(L / max_step), 1).astype(np.int64)
    n = np.where(p.stop[:-1] | p.stop[1:], np.maximum(n, min_pieces), n)
    return _subdivide(p.S, n)


def _subdivide(s: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Split interval ``[s_i, s_{i+1}]`` into ``n_i`` equal pieces (keeps every ``s_i``)."""
    seg = np.repeat(np.arange(len(n)), n)
    k = np.arange(len(seg)) - np.repeat(np.cumsum(n) - n, n)
    out = s[seg] + (s[seg + 1] - s[seg]) * (k / n[seg])
    return np.concatenate([out, s[-1:]])


@dataclasses.dataclass
class _Grid:
    q: np.ndarray  # (N, dof) points on the polyline
    t: np.ndarray  # (N, dof) unit reported tangents
    s: np.ndarray  # (N,) arc length
    xmax: np.ndarray  # (N,) velocity bound on σ²
    seg: np.ndarray  # (N,) segment index
    # constraint rows  a x' <= b + c x  (b > 0) of each interval, split by the sign of a:
    up_a: np.ndarray  # (N-1, 2 dof + 1) a > 0 (or a dummy row a = c = 0)
    up_b: np.ndarray
    up_c: np.ndarray
    lo_a: np.ndarray  # (N-1, dof + 1) a < 0 (or a dummy row)
    lo_b: np.ndarray
    lo_c: np.ndarray
    F0: np.ndarray  # (N-1,) bounds on x from rows with a == 0 and from the velocity limit


def _grid(p: _Path, s: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> _Grid:
    """The grid of one path (`_grids`)."""
    return _grids([p], [s], vmax, amax)[0][0]


def _grids(paths: list[_Path], svals: list[np.ndarray], vmax: np.ndarray, amax: np.ndarray
           ) -> tuple[list[_Grid], _Grid]:
    """The grids of paths ``paths[b]`` (≥ 2 waypoints) at arc lengths ``svals[b] (N_b,)``, ``N_b ≥ 2``, and their
    constraint rows stacked (`_ROW_FIELDS`, every interval of every grid in order: what `_profile` takes): one set
    of array operations over every point of every path. A path's grid is the same arithmetic on the same numbers
    as alone; FANUC batches of 256 chart lines spent ~0.5 ms per path in per-path operations."""
    B = len(paths)
    Ks = np.array([len(p.U) for p in paths], np.int64)
    ns = np.array([len(s) for s in svals], np.int64)
    woff = np.concatenate([[0], np.cumsum(Ks + 1)[:-1]])  # first waypoint of each path
    uoff = np.concatenate([[0], np.cumsum(Ks)[:-1]])  # first edge
    pid = np.repeat(np.arange(B), ns)
    k_loc, wp_loc, is_wp = [], [], []
    for p, s, K in zip(paths, svals, Ks):  # (the searches per path: their sorted arrays)
        k_loc.append(np.clip(np.searchsorted(p.S, s, side="right") - 1, 0, K - 1))  # edge of each point
        wp_loc.append(np.searchsorted(p.S, s))  # waypoint index where is_wp
        is_wp.append(np.isin(s, p.S))
    k_loc, wp_loc, is_wp = np.concatenate(k_loc), np.concatenate(wp_loc), np.concatenate(is_wp)
    W, S = np.concatenate([p.W for p in paths]), np.concatenate([p.S for p in paths])
    U, T0, T1 = (np.concatenate([getattr(p, f) for p in paths]) for f in ("U", "T0", "T1"))
    stop, seg_of_wp = np.concatenate([p.stop for p in paths]), np.concatenate([p.seg_of_wp for p in paths])
    s = np.concatenate(svals)
    Kp = Ks[pid]
    ke, kw = k_loc + uoff[pid], k_loc + woff[pid]  # a point's edge, and its edge's first waypoint
    f = (s - S[kw]) / (S[kw + 1] - S[kw])
    wpc = np.clip(wp_loc, 0, Kp) + woff[pid]
    q = W[kw] + f[:, None] * (W[kw + 1] - W[kw])
    q[is_wp] = W[wpc[is_wp]]
    t = (1.0 - f)[:, None] * T0[ke] + f[:, None] * T1[ke]
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    # velocity bound: reported tangent, this edge, and the previous edge at a waypoint
    w = np.maximum(np.abs(t), np.abs(U[ke]))
    prev = np.clip(wp_loc - 1, 0, Kp - 1) + uoff[pid]
    w = np.where(is_wp[:, None], np.maximum(w, np.abs(U[prev])), w)
    with np.errstate(divide="ignore"):
        xmax = np.min((vmax / w) ** 2, axis=1)
    xmax[is_wp & stop[wpc]] = 0.0
    last = np.cumsum(ns) - 1
    xmax[last - ns + 1] = xmax[last] = 0.0
    seg = np.where(is_wp, seg_of_wp[wpc], seg_of_wp[kw])

    starts_interval = np.ones(len(s), bool)
    starts_interval[last] = False
    iv = np.flatnonzero(starts_interval)  # each interval's first point
    ell = s[iv + 1] - s[iv]
    e_loc = np.minimum(k_loc[iv], Kp[iv] - 1)  # edge of each interval (its start point's edge)
    e, ew = e_loc + uoff[pid[iv]], e_loc + woff[pid[iv]]
    u = np.abs(U[e])
    # tangents at both ends of each interval as seen from its edge (differs from ``t`` only at the far end
    # of an edge that stops there, where σ = 0 anyway)
    f1 = (s[iv + 1] - S[ew]) / (S[ew + 1] - S[ew])
    t0 = t[iv]
    t1 = (1.0 - f1)[:, None] * T0[e] + f1[:, None] * T1[e]
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    rhs = (2.0 * ell)[:, None] * amax
    # Per joint, the accelerations at both ends of the cubic a controller interpolates from the end positions and
    # velocities (`_hermite_rows`; they bound the reported interval acceleration, their mean): ± rows, whose a sum to
    # |·| >= 0, so at most one of each pair is negative. The executed rows |u_j| |x' − x| <= 2ℓ amax_j all have the
    # form e |x' − x| <= 2ℓ with e = |u_j| / amax_j: only the largest e binds, so one row each way (a = c = ±e).
    pairs = _hermite_rows(U[e], t0, t1)
    zero = np.zeros_like(t0)
    ea = (u / amax).max(axis=1, keepdims=True)
    up_a = np.concatenate([np.where(a > 0, a, 0) for a, _ in pairs] + [ea], axis=1)
    up_c = np.concatenate([np.where(a > 0, c, 0) for a, c in pairs] + [ea], axis=1)
    lo_a = np.concatenate([np.where(pairs[k][0] < 0, pairs[k][0], np.where(pairs[k + 1][0] < 0, pairs[k + 1][0], zero))
                           for k in (0, 2)] + [-ea], axis=1)
    lo_c = np.concatenate([np.where(pairs[k][0] < 0, pairs[k][1], np.where(pairs[k + 1][0] < 0, pairs[k + 1][1], zero))
                           for k in (0, 2)] + [-ea], axis=1)
    two_ell = 2.0 * ell[:, None]
    z = np.full(len(ell), np.inf)
    with np.errstate(divide="ignore"):
        for a, c in pairs:  # rows with a == 0 exactly: 0 <= b + c x
            z = np.minimum(z, np.where((a == 0) & (c < 0), rhs / -c, np.inf).min(axis=1))
    F0 = np.minimum(z, xmax[iv])
    up_b, lo_b = np.concatenate([rhs] * 4 + [two_ell], axis=1), np.concatenate([rhs] * 2 + [two_ell], axis=1)
    rows = (up_a, up_b, up_c, lo_a, lo_b, lo_c, F0)
    if B == 1:
        return [_Grid(q, t, s, xmax, seg, *rows)], _Grid(*([None] * 5), *rows)
    at_points, at_intervals = np.cumsum(ns)[:-1], np.cumsum(ns - 1)[:-1]
    per_point = [np.split(a, at_points) for a in (q, t, s, xmax, seg)]
    per_interval = [np.split(a, at_intervals) for a in rows]
    return [_Grid(*(a[b] for a in per_point), *(a[b] for a in per_interval)) for b in range(B)], \
        _Grid(*([None] * 5), *rows)


def _hermite_rows(u: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Rows ``a x' <= 2ℓ amax + c x`` (per joint, ``(M, dof)`` each) that bound the accelerations of the cubic through
    an interval's end positions and velocities (what a FollowJointTrajectory controller interpolates from positions
    and velocities): ``[(a, c)]`` for +start, −start, +end, −end.

    The interval: chord ``ℓ u`` (unit ``u``), speeds ``σ, σ'`` along unit tangents ``t0, t1``, duration
    ``h = 2ℓ / (σ + σ')``. The cubic's accelerations at its ends, ``(6 Δq − (4 v0 + 2 v1) h) / h²`` and
    ``(−6 Δq + (2 v0 + 4 v1) h) / h²``, are ``(x A + x' B + σσ' (A + B)) / 4ℓ`` with ``A = 6u − 8 t0``, ``B = 6u − 4 t1``
    (start) and ``A = −6u + 4 t0``, ``B = −6u + 8 t1`` (end); since ``0 <= σσ' <= (x + x') / 2``,
    ``|x A + x' B| + |A + B| (x + x') / 2 <= 4ℓ amax`` is sufficient. On a straight interval (``t0 = t1 = u``) both are
    ``|u| |x' − x| <= 2ℓ amax``, the constant path acceleration; where the tangents turn (corners passed at speed)
    they also hold the sideways acceleration the turn takes between two points."""
    out = []
    for A, B in ((6 * u - 8 * t0, 6 * u - 4 * t1), (-6 * u + 4 * t0, -6 * u + 8 * t1)):
        D = np.abs(A + B) / 2
        out += [((B + D) / 2, -(A + D) / 2), ((-B + D) / 2, -(-A + D) / 2)]
    return out


_ROW_FIELDS = ("up_a", "up_b", "up_c", "lo_a", "lo_b", "lo_c", "F0")
"""The per-interval fields of a `_Grid` (the constraint rows)."""


def _pass_coefficients(up_a, up_b, up_c, lo_a, lo_b, lo_c, F0):
    """Closed-form pass coefficients of intervals ``(..., M)`` from their rows (`_ROW_FIELDS`, JAX arrays).

    For interval ``i`` with rows ``a x' <= b + c x`` (``b > 0``) and ``0 <= x' <= X'``, ``x'`` exists iff
    every lower bound ``−(b_r + c_r x)/|a_r|`` (rows ``a_r < 0``) and ``0`` lies below every upper bound
    ``(b_m + c_m x)/a_m`` (rows ``a_m > 0``) and ``X'``; each such pair is linear in ``x`` and holds at
    ``x = 0``, so it is either always true or an upper bound on ``x``. Hence
    backward ``X_i = min(F_i, min_r (p_r + q_r X'))``; forward ``x' = min(X', min_m (P_m + Q_m x))``.
    """
    import jax.numpy as jnp

    am, bm, cm = up_a, up_b, up_c
    ar, br, cr = -lo_a, lo_b, lo_c  # ar = |a_r|
    up, low = am > 0, ar > 0
    inf = jnp.inf
    F = jnp.where(up & (cm < 0), bm / -cm, inf).min(axis=-1)  # pairs (0, m)
    K = am[..., None, :] * cr[..., :, None] + ar[..., :, None] * cm[..., None, :]  # pairs (r, m)
    num = am[..., None, :] * br[..., :, None] + ar[..., :, None] * bm[..., None, :]
    pair = low[..., :, None] & up[..., None, :] & (K < 0)
    Fp = jnp.where(pair, num / -K, inf).min(axis=(-2, -1))
    F = jnp.minimum(jnp.minimum(F, Fp), F0)
    back = low & (cr < 0)  # pairs (r, X')
    p = jnp.where(back, br / -cr, inf)
    qq = jnp.where(back, ar / -cr, 0.0)
    P = jnp.where(up, bm / am, inf)
    Q = jnp.where(up, cm / am, 0.0)
    return F, p, qq, P, Q


_BATCH = 8  # paths per call of the passes (`_profile`)


def _padded_intervals(M: int) -> int:
    """The interval count a path of ``M`` intervals is padded to in the passes (a power of two, ≥ 16)."""
    return 1 << max(4, (M - 1).bit_length())


def _passes(up_a, up_b, up_c, lo_a, lo_b, lo_c, F0, n):
    """σ² at the points of paths whose rows (`_ROW_FIELDS`) are padded to ``(B, L, ·)``, ``L`` a power of two (few
    compiled shapes), ``n (B,)`` points each: their coefficients (`_pass_coefficients`) and the backward and
    forward passes as one compiled program (float64, the pair arrays never stored). The passes' semantics::

        X[N-1] = 0;  X[i] = max(0, min(F[i], min_r p[i,r] + q[i,r] X[i+1]))   for i < n-1, else 0
        x[0] = 0;    x[i+1] = max(0, min(X[i+1], min_m P[i,m] + Q[i,m] x[i]))
    """
    import jax

    with jax.enable_x64(True):
        at_once = F0.size * lo_a.shape[-1] * up_a.shape[-1] <= _PAIRS_AT_ONCE
        _, x = _passes_jit(up_a, up_b, up_c, lo_a, lo_b, lo_c, F0, (n - 1).astype(np.int64), at_once=at_once)
        return np.asarray(x)


_PAIRS_AT_ONCE = 1 << 21
"""Up to this many (interval, row, row) pairs the coefficients of a batch are computed before the backward pass (a
single path ~3 % quicker than in the pass, a batch of 253 FANUC chart lines 1.3x); above it, interval by interval
in the pass (8 paths of 16,384 intervals: 230 MB more at once; ~16 MB per pair array at this bound)."""


def _passes_impl(up_a, up_b, up_c, lo_a, lo_b, lo_c, F0, m, at_once: bool):
    import jax
    import jax.numpy as jnp

    rows = (up_a, up_b, up_c, lo_a, lo_b, lo_c, F0)
    L = F0.shape[1]
    F, p, q, P, Q = _pass_coefficients(*rows)  # (F's pairs are computed only if used: ``at_once``)
    steps = (F, p, q) if at_once else rows

    def back(Xn, inp):
        i, step = inp[0], inp[1:]
        Fi, pi, qi = step if at_once else _pass_coefficients(*step)[:3]
        cand = jnp.minimum(Fi, jnp.min(pi + qi * Xn[:, None], axis=1))
        Xi = jnp.where(i < m, jnp.maximum(cand, 0.0), 0.0)
        return Xi, Xi

    zero = jnp.zeros(F0.shape[0], F0.dtype)
    _, Xb = jax.lax.scan(back, zero, (jnp.arange(L), *(jnp.moveaxis(a, 1, 0) for a in steps)), reverse=True)
    X = jnp.concatenate([Xb.T, zero[:, None]], axis=1)  # (B, L + 1)

    def fwd(xi, inp):
        Xn, Pi, Qi = inp
        nxt = jnp.maximum(jnp.minimum(Xn, jnp.min(Pi + Qi * xi[:, None], axis=1)), 0.0)
        return nxt, nxt

    _, xf = jax.lax.scan(fwd, zero, (X[:, 1:].T, jnp.moveaxis(P, 1, 0), jnp.moveaxis(Q, 1, 0)))
    x = jnp.concatenate([zero[:, None], xf.T], axis=1)
    return X, x


def _jit_passes():
    import jax

    return jax.jit(_passes_impl, static_argnames="at_once")


class _Lazy:
    fn = None

    def __call__(self, *a, **k):
        if _Lazy.fn is None:
            _Lazy.fn = _jit_passes()
        return _Lazy.fn(*a, **k)


_passes_jit = _Lazy()

_PAD_ROW = (0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0)
"""`_ROW_FIELDS` of the rows that pad a path in the passes: no constraint (``a = c = 0``, ``b = 1``), ``F0 = 0``."""


def _profile(grids: list[_Grid], rows: _Grid | None = None) -> list[np.ndarray]:
    """σ² at every point of every grid: one backward and one forward pass over the padded batch. ``rows``: their
    constraint rows stacked (as `_grids` gives them; default: stacked here)."""
    n = np.array([len(g.s) for g in grids])
    grids_ = [g for g in grids if len(g.s) > 1]
    out: list[np.ndarray] = [np.zeros(int(k)) for k in n]  # (a grid of one point: σ² = 0)
    if not grids_:
        return out
    if rows is None:
        rows = _Grid(*([None] * 5), *(np.concatenate([getattr(g, f) for g in grids_]) for f in _ROW_FIELDS))
    flat = [np.concatenate([getattr(rows, f), np.full((1,) + getattr(rows, f).shape[1:], v)])  # + one padding row
            for f, v in zip(_ROW_FIELDS, _PAD_ROW)]
    pad_row = len(flat[0]) - 1
    m_n = np.maximum(n - 1, 0)
    first = np.cumsum(m_n) - m_n  # each grid's first row in ``flat``
    # Paths of the same padded interval count go through the passes together, _BATCH at a time (a shorter chunk
    # padded with empty paths when it holds more than a few paths): two batch sizes per interval count compile.
    bucket = np.array([_padded_intervals(max(int(k), 1)) for k in m_n])
    for L in np.unique(bucket[m_n > 0]):
        members = np.flatnonzero((bucket == L) & (m_n > 0))
        for lo in range(0, len(members), _BATCH):
            r = members[lo: lo + _BATCH]
            groups = [r] if len(r) > _BATCH // 4 else [r[k: k + 1] for k in range(len(r))]
            for g in groups:
                b = _BATCH if len(g) > 1 else 1
                cols = np.arange(int(L))[None]
                gm, gf = np.zeros(b, np.int64), np.zeros(b, np.int64)
                gm[: len(g)], gf[: len(g)] = m_n[g], first[g]
                idx = np.where(cols < gm[:, None], gf[:, None] + cols, pad_row)
                x = _passes(*(a[idx] for a in flat), gm + 1)
                for k, i in enumerate(g):
                    out[i] = x[k, : n[i]]
    return out


def _bare_grid(q, t, s, xmax, seg) -> _Grid:
    """A grid without constraint rows (it needs no passes)."""
    e = np.zeros((0, 1))
    return _Grid(q, t, s, xmax, seg, e, e, e, e, e, e, e[:, 0])


def _line_profile(p: _Path, s: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> tuple[_Grid, np.ndarray]:
    """Grid and σ² of a path that is one straight edge (rest to rest), in closed form.

    On a straight edge every tangent is the edge direction ``u``, so each interval's rows reduce to
    ``|x' − x| ≤ 2ℓ A`` with ``A = min_j amax_j / |u_j|``, under ``x ≤ V² = min_j (vmax_j / |u_j|)²``; the backward
    and forward passes then give ``x(s) = min(V², 2 A s, 2 A (L − s))`` at every point: what `_profile` returns for
    it (tested), without building the rows or running the passes (~0.5 ms per path)."""
    u = p.U[0]
    L = float(p.S[-1])
    au = np.abs(u)
    with np.errstate(divide="ignore"):
        V2 = float(np.min((vmax / au) ** 2))
        A = float(np.min(amax / au))
    f = s / L
    q = p.W[0] + f[:, None] * (p.W[1] - p.W[0])
    q[0], q[-1] = p.W[0], p.W[1]
    x = np.minimum(V2, 2.0 * A * np.minimum(s, L - s))
    x[0] = x[-1] = 0.0
    seg = np.full(len(s), p.seg_of_wp[0], np.int64)
    seg[-1] = p.seg_of_wp[1]
    xmax = np.full(len(s), V2)
    xmax[0] = xmax[-1] = 0.0
    return _bare_grid(q, np.broadcast_to(u, q.shape).copy(), s, xmax, seg), np.maximum(x, 0.0)


def _line_trajectories(W: np.ndarray, seg: np.ndarray, labels: list, vmax: np.ndarray, amax: np.ndarray, names,
                       max_step: float, min_pieces: int) -> list[JointTrajectory]:
    """What `_initial_s`, `_line_profile` and `_build` give straight paths ``W (K, 2, dof)`` (distinct ends,
    segments ``seg (K, 2)``) one by one, for all at once: the same operations on ``(K, points)`` arrays padded to
    the longest (sequential sums per row, so every figure is the one-by-one figure)."""
    D = W[:, 1] - W[:, 0]
    L = np.linalg.norm(D, axis=1)
    u = D / L[:, None]
    n = np.maximum(np.maximum(np.ceil(L / max_step), 1).astype(np.int64), min_pieces)
    j = np.arange(int(n.max()) + 1)[None]
    end = j >= n[:, None]
    s = np.where(end, L[:, None], L[:, None] * (j / n[:, None]))
    au = np.abs(u)
    with np.errstate(divide="ignore"):
        V2 = np.min((vmax / au) ** 2, axis=1)
        A = np.min(amax / au, axis=1)
    f = s / L[:, None]
    q = W[:, :1] + f[..., None] * D[:, None]
    q[:, 0] = W[:, 0]
    q = np.where(end[..., None], W[:, 1:], q)
    x = np.minimum(V2[:, None], 2.0 * A[:, None] * np.minimum(s, L[:, None] - s))
    x[:, 0] = 0.0
    x = np.maximum(np.where(end, 0.0, x), 0.0)
    sig = np.sqrt(x)
    V = sig[..., None] * u[:, None]
    with np.errstate(invalid="ignore", divide="ignore"):  # (the padding: 0 / 0)
        dt = 2.0 * np.diff(s, axis=1) / (sig[:, :-1] + sig[:, 1:])
        Acc = np.zeros_like(V)
        Acc[:, :-1] = (V[:, 1:] - V[:, :-1]) / dt[..., None]
    time = np.concatenate([np.zeros((len(W), 1)), np.cumsum(dt, axis=1)], axis=1)
    out = []
    for k in range(len(W)):
        m = int(n[k]) + 1
        a = Acc[k, :m].copy()
        a[-1] = 0.0
        sg = np.full(m, seg[k, 0], np.int64)
        sg[-1] = seg[k, 1]
        out.append(JointTrajectory(names, q[k, :m].copy(), V[k, :m].copy(), a, time[k, :m].copy(), sg, labels[k]))
    return out


def _build(g: _Grid, x: np.ndarray, names, labels) -> tuple[JointTrajectory, np.ndarray]:
    sig = np.sqrt(x)
    V = sig[:, None] * g.t
    if len(g.s) == 1:
        z = np.zeros_like(g.q)
        return JointTrajectory(names, g.q, z, z.copy(), np.zeros(1), g.seg.astype(np.int64), labels), np.zeros(0)
    dt = 2.0 * np.diff(g.s) / (sig[:-1] + sig[1:])
    A = np.zeros_like(V)
    A[:-1] = (V[1:] - V[:-1]) / dt[:, None]
    time = np.concatenate([[0.0], np.cumsum(dt)])
    return JointTrajectory(names, g.q, V, A, time, g.seg.astype(np.int64), labels), dt


def _run(
    paths: list[np.ndarray],
    starts: list[np.ndarray],
    labels: list[tuple[str, ...]],
    vmax: np.ndarray,
    amax: np.ndarray,
    names: tuple[str, ...],
    dt: float | None,
    corner_angle: float,
    max_step: float,
    min_pieces: int,
    jmax: np.ndarray | None = None,
) -> list[JointTrajectory]:
    if jmax is None and dt is None:  # straight two-waypoint paths (direct motions) in one vectorized step
        lines = [i for i, W in enumerate(paths) if len(W) == 2 and np.linalg.norm(W[1] - W[0]) >= _DUP_TOL]
        if lines:  # (one line too: ~0.26 ms here against ~0.6 through `_prepare` … `_build`, the same figures)
            out: list = [None] * len(paths)
            segs = [np.searchsorted(starts[i], np.arange(2), side="right") - 1 for i in lines]
            for i, traj in zip(lines, _line_trajectories(np.stack([paths[i] for i in lines]), np.stack(segs),
                                                        [labels[i] for i in lines], vmax, amax, names, max_step,
                                                        min_pieces)):
                out[i] = traj
            rest = [i for i in range(len(paths)) if out[i] is None]
            for i, traj in zip(rest, _run([paths[i] for i in rest], [starts[i] for i in rest],
                                          [labels[i] for i in rest], vmax, amax, names, dt, corner_angle, max_step,
                                          min_pieces) if rest else []):
                out[i] = traj
            return out
    prepared = [_prepare(W, st, corner_angle) for W, st in zip(paths, starts)]
    if jmax is not None:
        return [
            _jerk_run(p, lab, vmax, amax, jmax, names, dt, max_step, min_pieces) if len(p.W) > 1
            else _run([p.W], [np.zeros(1, np.int64)], [lab], vmax, amax, names, None, corner_angle, max_step,
                      min_pieces)[0]
            for p, lab in zip(prepared, labels)
        ]
    svals = [_initial_s(p, max_step, min_pieces) if len(p.W) > 1 else np.zeros(1) for p in prepared]
    for _ in range(64):
        grids, xs = [], []
        passes = [i for i, p in enumerate(prepared) if len(p.W) > 2]
        made, rows = (_grids([prepared[i] for i in passes], [svals[i] for i in passes], vmax, amax) if passes
                      else ([], None))
        with_passes = dict(zip(passes, made))
        for i, (p, s) in enumerate(zip(prepared, svals)):
            if len(p.W) == 2:  # one straight edge: the passes' answer in closed form (`_line_profile`)
                g, x = _line_profile(p, s, vmax, amax)
                grids.append(g)
                xs.append(x)
                continue
            grids.append(with_passes[i] if i in with_passes else
                         _bare_grid(p.W.copy(), np.zeros_like(p.W), s, np.zeros(1), p.seg_of_wp))
            xs.append(np.zeros(1))
        if passes:
            for i, x in zip(passes, _profile([grids[i] for i in passes], rows)):
                xs[i] = x
        out = [_build(g, x, names, lab) for g, x, lab in zip(grids, xs, labels)]
        if dt is None:
            return [o[0] for o in out]
        done = True
        for i, (traj, steps) in enumerate(out):
            long = steps > dt * (1 + 1e-9)
            if long.any():
                done = False
                x = xs[i]
                ratio = steps / dt
                # near rest the step time grows like sqrt(length): split more there
                rest = (x[:-1] == 0) | (x[1:] == 0)
                m = np.where(rest, np.ceil(ratio**2), np.ceil(ratio)).astype(np.int64)
                svals[i] = _subdivide(svals[i], np.where(long, np.minimum(m, 4096), 1))
        if done:
            return [o[0] for o in out]
    raise RuntimeError(f"could not reach dt = {dt} s between points")  # pragma: no cover


def _check_options(dt, corner_angle, max_step, min_pieces):
    if dt is not None and not (np.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be positive and finite (or None), got {dt}")
    if not (np.isfinite(corner_angle) and 0 <= corner_angle < np.pi):
        raise ValueError(f"corner_angle must be in [0, pi) rad, got {corner_angle}")
    if not (np.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be positive and finite, got {max_step}")
    if not (isinstance(min_pieces, (int, np.integer)) and min_pieces >= 2):
        raise ValueError(f"min_pieces must be an integer >= 2, got {min_pieces!r}")


def parameterize(
    path: np.ndarray,
    vmax: np.ndarray,
    amax: np.ndarray,
    joint_names: Sequence[str],
    segments: Sequence[tuple[int, str]] | None = None,
    dt: float | None = None,
    *,
    corner_angle: float = math.radians(10.0),
    max_step: float = 0.02,
    min_pieces: int = 64,
    jerk: np.ndarray | None = None,
) -> JointTrajectory:
    """Time-parameterise a polyline ``path (T, dof)`` under ``vmax (dof,)`` [rad/s], ``amax (dof,)`` [rad/s²].

    Args:
        segments: ``[(start waypoint index, label), ...]`` of concatenated pieces (see
            :func:`concatenate_paths`); default one segment ``"path"``.
        dt: if given, the largest time [s] between consecutive points (intervals are subdivided and the
            profile recomputed until it holds).
        corner_angle: direction changes [rad] above this stop the motion at the waypoint.
        max_step: longest interval [rad of arc length] between points.
        min_pieces: fewest intervals on an edge that starts or ends at rest.
        jerk: optional ``(dof,)`` jerk limits [rad/s³] (see "Jerk limit" in the module docstring; the
            jerk is :meth:`JointTrajectory.jerks`). With it, ``dt`` is the spacing of the time samples
            added between waypoints (default: an eighth of the filter window, at most 0.02 s).
    """
    return parameterize_many([check_waypoints(path)], vmax, amax, joint_names, [segments], dt,
                             corner_angle=corner_angle, max_step=max_step, min_pieces=min_pieces, jerk=jerk)[0]


def parameterize_many(
    paths: Sequence[np.ndarray],
    vmax: np.ndarray,
    amax: np.ndarray,
    joint_names: Sequence[str],
    segments: Sequence[Sequence[tuple[int, str]] | None] | None = None,
    dt: float | None = None,
    *,
    corner_angle: float = math.radians(10.0),
    max_step: float = 0.02,
    min_pieces: int = 64,
    jerk: np.ndarray | None = None,
) -> list[JointTrajectory]:
    """:func:`parameterize` of many polylines ``paths[b] (T_b, dof)`` (their own lengths and ``segments[b]``) in
    one run: straight lines together, and the backward/forward passes of paths of similar length in one compiled
    call. Each result equals ``parameterize`` of that path alone."""
    paths = list(paths)
    segments = [None] * len(paths) if segments is None else list(segments)
    if len(segments) != len(paths):
        raise ValueError(f"segments must have one entry per path ({len(paths)}), got {len(segments)}")
    _check_options(dt, corner_angle, max_step, min_pieces)
    if not paths:
        return []
    W = [check_waypoints(P, f"paths[{b}]") for b, P in enumerate(paths)]
    dof = W[0].shape[1]
    bad = [b for b, P in enumerate(W) if P.shape[1] != dof]
    if bad:
        raise ValueError(f"paths[{bad[0]}] has {W[bad[0]].shape[1]} joints, paths[0] {dof}")
    vmax = _limits(vmax, dof, "vmax")
    amax = _limits(amax, dof, "amax")
    jmax = None if jerk is None else _limits(jerk, dof, "jerk")
    names = _names(joint_names, dof)
    starts, labels = zip(*(_segments(sg, len(P)) for sg, P in zip(segments, W)))
    return _run(W, list(starts), list(labels), vmax, amax, names, dt, corner_angle, max_step, min_pieces, jmax)


def corners_stop(path: np.ndarray, corner_angle: float = math.radians(10.0)) -> bool:
    """Whether `parameterize` stops at every interior waypoint of ``path (T, dof)`` (every direction change
    exceeds ``corner_angle``, no duplicate waypoints): then each edge is an independent rest-to-rest line
    and `parameterize_lines` times it exactly, in microseconds."""
    W = np.asarray(path, np.float64)
    d = np.diff(W, axis=0)
    n = np.linalg.norm(d, axis=1)
    if np.any(n <= _DUP_TOL):
        return False
    u = d / n[:, None]
    cos = np.sum(u[:-1] * u[1:], axis=1)
    return bool(np.all(cos < math.cos(corner_angle)))


def parameterize_lines(
    path: np.ndarray,
    vmax: np.ndarray,
    amax: np.ndarray,
    joint_names: Sequence[str],
    segments: Sequence[tuple[int, str]] | None = None,
) -> JointTrajectory:
    """The time-optimal motion along a polyline ``path (T, dof)`` that stops at every waypoint, in closed form.

    Each edge is a straight joint-space line: its path speed is bounded by ``min_j vmax_j / |u_j|`` and its
    path acceleration by ``min_j amax_j / |u_j|`` (``u`` the unit direction), so the time-optimal rest-to-rest
    profile is a trapezoid (a triangle for short edges): 2–4 points per edge with constant acceleration
    between them. It is what `parameterize` computes for such paths (`corners_stop`), without the passes."""
    W = check_waypoints(path)
    dof = W.shape[1]
    vmax = _limits(vmax, dof, "vmax")
    amax = _limits(amax, dof, "amax")
    names = _names(joint_names, dof)
    starts, labels = _segments(segments, len(W))
    seg_of = np.searchsorted(starts, np.arange(len(W)), side="right") - 1
    pos, vel, acc, time, seg = [W[:1]], [np.zeros((1, dof))], [], [0.0], [seg_of[0]]
    t0 = 0.0
    for k in range(len(W) - 1):
        d = W[k + 1] - W[k]
        L = float(np.linalg.norm(d))
        if L <= _DUP_TOL:
            continue
        u = d / L
        with np.errstate(divide="ignore"):
            vs = float(np.min(np.where(np.abs(u) > 0, vmax / np.abs(u), np.inf)))
            as_ = float(np.min(np.where(np.abs(u) > 0, amax / np.abs(u), np.inf)))
        ta = vs / as_
        if as_ * ta * ta >= L:  # triangle: never reaches cruise speed
            ta = math.sqrt(L / as_)
            vp = as_ * ta
            knots = [(ta, 0.5 * L, vp), (2 * ta, L, 0.0)]
        else:
            tc = (L - as_ * ta * ta) / vs
            knots = [(ta, 0.5 * as_ * ta * ta, vs), (ta + tc, L - 0.5 * as_ * ta * ta, vs), (2 * ta + tc, L, 0.0)]
        prev_t, prev_v = 0.0, 0.0
        for tk, sk, vk in knots:
            acc.append(u * (vk - prev_v) / (tk - prev_t))
            pos.append(W[k] + u * sk if sk < L else W[k + 1][None][0])
            vel.append(u * vk)
            time.append(t0 + tk)
            seg.append(seg_of[k] if sk < L else seg_of[k + 1])
            prev_t, prev_v = tk, vk
        t0 += knots[-1][0]
    acc.append(np.zeros(dof))
    P = np.vstack([np.atleast_2d(p) for p in pos])
    return JointTrajectory(names, P, np.vstack(vel), np.vstack(acc), np.asarray(time), np.asarray(seg, np.int64), labels)


def parameterize_batch(
    paths: np.ndarray,
    lengths: np.ndarray,
    vmax: np.ndarray,
    amax: np.ndarray,
    joint_names: Sequence[str],
    dt: float | None = None,
    *,
    corner_angle: float = math.radians(10.0),
    max_step: float = 0.02,
    min_pieces: int = 64,
    jerk: np.ndarray | None = None,
) -> list[JointTrajectory]:
    """:func:`parameterize` for padded ``paths (B, T, dof)``; path ``b`` is ``paths[b, :lengths[b]]``.

    Padding beyond ``lengths[b]`` is ignored (it may hold anything, even NaN); the paths are timed together
    as by :func:`parameterize_many`.
    """
    P = np.asarray(paths, dtype=np.float64)
    if P.ndim != 3 or P.shape[1] < 1 or P.shape[2] < 1:
        raise ValueError(f"paths must have shape (B, T, dof) with T >= 1, got shape {P.shape}")
    B, T, dof = P.shape
    n = np.asarray(lengths)
    if n.shape != (B,) or not np.issubdtype(n.dtype, np.integer):
        raise ValueError(f"lengths must be integers of shape (B,) = ({B},), got shape {n.shape} dtype {n.dtype}")
    bad = np.flatnonzero((n < 1) | (n > T))
    if len(bad):
        raise ValueError(f"lengths must be in [1, {T}], got lengths[{bad[0]}] = {n[bad[0]]}")
    return parameterize_many([P[b, : n[b]] for b in range(B)], vmax, amax, joint_names, None, dt,
                             corner_angle=corner_angle, max_step=max_step, min_pieces=min_pieces, jerk=jerk)


# ----------------------------------------------------------------------------------------------
# corner blends within a deviation bound


class Blend(NamedTuple):
    """A smoothed path from :func:`blend` (re-check it for collision and tilt before using it)."""

    path: np.ndarray
    """(M, dof) dense samples (≤ ``max_step`` per joint apart); first and last equal the input's."""
    deviation: float
    """Guaranteed bound [rad]: every point of the polyline through ``path`` (samples and the chords
    between them) lies within this Euclidean joint-space distance — hence also within it per joint — of
    the input polyline. At most the requested ``max_deviation``."""
    segments: list[tuple[int, str]]
    """The input ``segments`` as ``(first sample index, label)``; a join inside a blend moves to the
    sample where the blend passes it."""
    windows: list[tuple[int, int]]
    """``(first, last)`` sample index of each blend; outside them ``path`` lies on the input polyline, so
    a caller that has checked the input need only re-check ``path[first : last + 1]`` of each."""

    @property
    def corners(self) -> int:
        """Corners rounded."""
        return len(self.windows)


# Quintic Bézier blend A → P → C with control points at these fractions of the legs: three collinear
# control points at each end make the curvature zero there (G2 joins with the straight legs, so the
# acceleration stays continuous when the corner is passed at speed). a = 0.2, b = 0.7 gives about the
# same peak-curvature × deviation product as a parabolic (quadratic) blend for 30°–150° corners.
_BLEND_A, _BLEND_B = 0.2, 0.7
_BEZ5 = np.array([math.comb(5, k) for k in range(6)], np.float64)


def _bezier5(ctrl: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Quintic Bézier ``ctrl (6, dof)`` at parameters ``t (n,)`` → ``(n, dof)``."""
    k = np.arange(6)
    basis = _BEZ5 * t[:, None] ** k * (1.0 - t[:, None]) ** (5 - k)
    return basis @ ctrl


def _blend_ctrl(A: np.ndarray, P: np.ndarray, C: np.ndarray) -> np.ndarray:
    a, b = _BLEND_A, _BLEND_B
    return np.stack([A, A + a * (P - A), A + b * (P - A), C + b * (P - C), C + a * (P - C), C])


def _segment_distance(X: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> np.ndarray:
    """Euclidean distances ``(M, E)`` of points ``X (M, dof)`` to segments ``[P0_e, P1_e]`` (``(E, dof)``)."""
    D = P1 - P0
    L2 = np.einsum("ej,ej->e", D, D)
    R = X[:, None, :] - P0[None]
    t = np.clip(np.einsum("mej,ej->me", R, D) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
    return np.linalg.norm(R - t[..., None] * D[None], axis=-1)


def _chord_bound(X: np.ndarray, P0: np.ndarray, P1: np.ndarray) -> float:
    """Largest distance of the polyline through ``X (M, dof)`` to the union of segments ``[P0_e, P1_e]``.

    The distance to one segment is convex, so on the chord ``[x_m, x_{m+1}]`` it is at most
    ``max(d(x_m, e), d(x_{m+1}, e))`` for every segment ``e``; the bound takes the best ``e`` per chord.
    """
    d = _segment_distance(X, P0, P1)
    return float(np.maximum(d[:-1], d[1:]).min(axis=1).max()) if len(X) > 1 else float(d.min())


def _at_arc(p: _Path, s: np.ndarray) -> np.ndarray:
    """Points ``(n, dof)`` of the cleaned polyline at arc lengths ``s (n,)``."""
    k = np.clip(np.searchsorted(p.S, s, side="right") - 1, 0, len(p.U) - 1)
    return p.W[k] + (s - p.S[k])[:, None] * p.U[k]


def _dense_arcs(p: _Path, s: np.ndarray, max_step: float) -> np.ndarray:
    """Arc positions ``s (n,)`` (sorted, containing every waypoint between ``s[0]`` and ``s[-1]``) plus
    uniform subdivisions so that no joint moves more than ``max_step`` between consecutive ones."""
    if len(s) < 2:
        return s.copy()
    X = _at_arc(p, s)
    n = np.maximum(np.ceil(np.abs(np.diff(X, axis=0)).max(axis=1) / max_step - 1e-9), 1).astype(np.int64)
    return _subdivide(s, n)


def _blend_corner(p: _Path, k: int, d: float, max_step: float, max_turn: float, theta: float):
    """Blend of waypoint ``k`` over arc ``[S_k − d, S_k + d]``: samples ``(n, dof)`` from A to C inclusive,
    their input arc positions, and the deviation bound against the input edges of the window."""
    sA, sC = p.S[k] - d, p.S[k] + d
    A, C = _at_arc(p, np.array([sA, sC]))
    ctrl = _blend_ctrl(A, p.W[k], C)
    fine_t = np.linspace(0.0, 1.0, 257)
    fine = _bezier5(ctrl, fine_t)
    step = np.abs(np.diff(fine, axis=0))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(fine, axis=0), axis=1))])
    n = max(int(math.ceil(1.1 * step.sum(axis=0).max() / max_step)), int(math.ceil(theta / max_turn)), 2)
    while True:
        t = np.interp(np.linspace(0.0, arc[-1], n + 1), arc, fine_t)
        X = _bezier5(ctrl, t)
        X[0], X[-1] = A, C
        if np.abs(np.diff(X, axis=0)).max() <= max_step:
            break
        n *= 2
    e0 = max(int(np.searchsorted(p.S, sA, side="right")) - 1, 0)
    e1 = min(int(np.searchsorted(p.S, sC, side="left")), len(p.U))
    bound = _chord_bound(X, p.W[e0:e1], p.W[e0 + 1 : e1 + 1])
    s_in = sA + (sC - sA) * np.interp(t, fine_t, arc) / arc[-1]
    return X, s_in, bound


def blend(
    path: np.ndarray,
    max_deviation: float,
    segments: Sequence[tuple[int, str]] | None = None,
    *,
    min_angle: float = math.radians(1.0),
    max_step: float = math.radians(1.0),
    max_turn: float = math.radians(2.0),
) -> Blend:
    """Round the corners of a joint polyline ``path (T, dof)`` within ``max_deviation`` [rad].

    Every interior waypoint whose direction change exceeds ``min_angle`` is replaced by a quintic Bézier
    blend (G2: curvature zero where it leaves the polyline) over an arc ``±d`` around it; ``d`` is the
    largest that keeps the blend within ``max_deviation`` of the input and the windows of neighbouring
    corners apart (each takes at most half the arc between two rounded corners, and at most the arc to
    a path end). Samples are at most ``max_step`` apart per joint and turn by about ``max_turn`` at most,
    so :func:`parameterize` passes every sample at speed.

    Pure geometry, no collision knowledge: the caller re-checks ``Blend.path`` (collision, tool tilt)
    with its own checker and falls back to ``path`` if that fails. Deviation is the Euclidean joint-space
    distance to the input polyline (so also a per-joint bound); ``Blend.deviation`` is the guaranteed
    value (see :class:`Blend`). Endpoints are exact; corners at or below ``min_angle`` are kept.

    Args:
        segments: ``[(start waypoint index, label), ...]`` as for :func:`parameterize`; returned remapped.
    """
    W = check_waypoints(path)
    starts, labels = _segments(segments, len(W))
    if not (np.isfinite(max_deviation) and max_deviation >= 0):
        raise ValueError(f"max_deviation must be >= 0 and finite, got {max_deviation}")
    for name, v in (("min_angle", min_angle), ("max_turn", max_turn)):
        if not (np.isfinite(v) and 0 < v < np.pi):
            raise ValueError(f"{name} must be in (0, pi) rad, got {v}")
    if not (np.isfinite(max_step) and max_step > 0):
        raise ValueError(f"max_step must be positive and finite, got {max_step}")
    p = _prepare(W, starts, min_angle)
    if len(p.W) < 2:
        return Blend(W[:1].copy(), 0.0, [(0, lab) for lab in labels], [])
    S_start = p.S[np.searchsorted(p.seg_of_wp, np.arange(len(labels)))]  # arc at each segment start
    corners = np.flatnonzero(p.stop[1:-1]) + 1 if len(p.W) > 2 else np.zeros(0, np.int64)
    arcs, pieces, windows, bound = [], [], [], 0.0
    prev_end = p.S[0]
    if len(corners) and max_deviation > 0:
        theta = np.arccos(np.clip(np.einsum("kj,kj->k", p.U[corners - 1], p.U[corners]), -1.0, 1.0))
        gaps = np.diff(np.concatenate([[p.S[0]], p.S[corners], [p.S[-1]]]))
        room = gaps * 0.5
        room[0], room[-1] = gaps[0], gaps[-1]  # a blend may reach a path end, but shares the arc between corners
        avail = np.minimum(room[:-1], room[1:])
        for k, d, th in zip(corners, avail, theta):
            for _ in range(8):
                X, s_in, b = _blend_corner(p, int(k), float(d), max_step, max_turn, float(th))
                if b <= max_deviation:
                    break
                d *= min(0.98 * max_deviation / b, 0.9)
            else:  # pragma: no cover - the bound scales with d, so a few shrinks always suffice
                continue
            between = p.S[(p.S > prev_end) & (p.S < s_in[0])]
            s_line = _dense_arcs(p, np.unique(np.r_[prev_end, between, s_in[0]]), max_step)
            arcs.append(s_line[:-1])
            pieces.append(_at_arc(p, s_line[:-1]))
            i0 = sum(len(a) for a in arcs)
            windows.append((i0, i0 + len(X) - 1))
            arcs.append(s_in[:-1])
            pieces.append(X[:-1])
            bound, prev_end = max(bound, b), s_in[-1]
    s_line = _dense_arcs(p, np.unique(np.r_[prev_end, p.S[(p.S > prev_end) & (p.S < p.S[-1])], p.S[-1]]), max_step)
    arcs.append(s_line)
    pieces.append(_at_arc(p, s_line))
    out, s_out = np.concatenate(pieces), np.concatenate(arcs)
    out[0], out[-1] = W[0], W[-1]
    first = np.minimum(np.searchsorted(s_out, S_start, side="left"), len(out) - 1)
    first[0] = 0
    return Blend(out, bound, [(int(i), lab) for i, lab in zip(np.maximum.accumulate(first), labels)], windows)


def blendable(paths: Sequence[np.ndarray], min_angle: float = math.radians(1.0)) -> np.ndarray:
    """``(B,)``: whether :func:`blend` could round a corner of each polyline ``paths[b] (T_b, dof)`` (with this
    ``min_angle``); where not, it returns no window and the path unrounded. All paths' edges in one array
    operation (a blend call costs ~0.2 ms even when there is nothing to round; most of a FANUC batch's paths).

    Conservative: consecutive non-duplicate edges turning by more than ``min_angle`` less 1e-6 rad count
    (`jaxplan.paths.polyline_corners`; more than the merged nearly-collinear waypoints of a path of up to 10⁵ points
    can add), so a path `blend` would round is never called unblendable."""
    return polyline_corners(paths, min_angle - 1e-6) > 0


# ----------------------------------------------------------------------------------------------
# jerk limit: the path-parameter profile through a moving-average (FIR) filter, checked and corrected

_JERK_ACCEL_SCALES = (0.98, 0.6, 0.35)
"""Fractions of ``amax`` tried for the unfiltered profile: for short moves a gentler acceleration needs a
shorter filter, and the shortest result wins (0.98, not 1: the cubic motion between samples overshoots
the sampled acceleration slightly where the filtered profile reaches its plateau)."""
_JERK_ROUNDS = 8
_JERK_REACH = 0.75
"""Around a violation, σ² of the unfiltered profile is lowered within this many filter windows of travel."""
_RATIO_TOL = 1.0 + 1e-9
"""Limit ratios up to this count as kept (a limit that is active comes out at 1 ± rounding)."""


class _Profile:
    """A piecewise constant path-acceleration profile of one rest-to-rest portion, times from 0:
    node times ``t (n+1,)``, arc lengths ``s``, speeds ``v``, interval accelerations ``a (n,)``."""

    def __init__(self, s: np.ndarray, x: np.ndarray):
        self.s, self.v = s, np.sqrt(x)
        dt = 2.0 * np.diff(s) / (self.v[:-1] + self.v[1:])
        self.t = np.concatenate([[0.0], np.cumsum(dt)])
        self.a = np.diff(self.v) / dt
        seg = s[:-1] * dt + self.v[:-1] * dt**2 / 2 + self.a * dt**3 / 6
        self.I = np.concatenate([[0.0], np.cumsum(seg)])  # ∫ s dt at the nodes
        self.T = float(self.t[-1])

    def _at(self, t: np.ndarray):
        i = np.minimum(np.maximum(np.searchsorted(self.t, t, side="right") - 1, 0), len(self.a) - 1)
        return i, np.minimum(np.maximum(t, 0.0), self.T) - self.t[i]

    def accel(self, t: np.ndarray) -> np.ndarray:
        i, _ = self._at(t)
        return np.where((t < 0.0) | (t >= self.T), 0.0, self.a[i])

    def filtered(self, t: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """Arc length and speed of the moving average of ``s`` over ``[t − τ, t]`` (``s`` held at its end
        values outside ``[0, T]``): ``(S(t) − S(t − τ)) / τ`` with ``S = ∫ s``, and
        ``(s(t) − s(t − τ)) / τ``.
        The average keeps speed and acceleration bounds (a mean of feasible values) and bounds the path
        jerk by ``max |α(t) − α(t − τ)| / τ``."""
        u = np.stack([t, t - tau])
        i, h = self._at(u)
        s = self.s[i] + self.v[i] * h + 0.5 * self.a[i] * h**2
        S = self.I[i] + self.s[i] * h + self.v[i] * h**2 / 2 + self.a[i] * h**3 / 6
        S = np.where(u < 0.0, self.s[0] * u, np.where(u > self.T, self.I[-1] + self.s[-1] * (u - self.T), S))
        return (S[0] - S[1]) / tau, (s[0] - s[1]) / tau


def _tangent_at(g: _Grid, s: np.ndarray) -> np.ndarray:
    """|reported tangent| ``(*n, dof)`` of the grid point at or before arc ``s``."""
    i = np.clip(np.searchsorted(g.s, s, side="right") - 1, 0, len(g.s) - 1)
    return np.abs(g.t[i])


def _filter_length(pr: _Profile, g: _Grid, jmax: np.ndarray) -> float:
    """Shortest window τ (from a geometric ladder) for which the filter's path-jerk term
    ``|t_j| |α(t) − α(t − τ)| / τ`` stays within ``jmax_j``; checked just after every time where the
    difference changes (the nodes and the nodes + τ), for all rungs at once."""
    amax_s = float(np.abs(pr.a).max()) if len(pr.a) else 0.0
    if amax_s == 0.0:
        return 1e-3
    js = float(np.min(jmax / np.maximum(np.abs(g.t).max(axis=0), 1e-12)))
    taus = np.unique(np.concatenate([np.geomspace(0.5, 2.0001, 25), [1.0001]])) * (amax_s / js)  # (R,)
    eps = 1e-9 * max(pr.T, 1.0)
    tt = np.concatenate([np.broadcast_to(pr.t + eps, (len(taus), len(pr.t))), pr.t[None] + taus[:, None] + eps], axis=1)
    d = np.abs(pr.accel(tt) - pr.accel(tt - taus[:, None]))  # (R, m)
    s_f, _ = pr.filtered(tt, taus[:, None])
    ok = np.all(d[..., None] * _tangent_at(g, s_f) <= jmax * taus[:, None, None], axis=(1, 2))
    return float(taus[np.argmax(ok)] if ok.any() else taus[-1])


def _limit_ratios(traj: JointTrajectory, vmax, amax, jmax) -> np.ndarray:
    """Per point, the worst limit ratio ``(N,)`` of a trajectory in units of σ²: ``max(v², a, j^(2/3))``
    over joints, with ``a`` the reported, the executed (:meth:`JointTrajectory.sample`, along the chord) and a
    controller's (the cubic per joint through the points' positions and velocities) acceleration. Dividing σ² by it around a point fixes that point; dividing every σ² by
    the maximum — a uniform time scaling by its square root — fixes every limit (velocities scale by
    1/k, accelerations by 1/k², jerks by 1/k³)."""
    r = (np.abs(traj.velocities) / vmax).max(axis=1) ** 2
    r = np.maximum(r, (np.abs(traj.accelerations) / amax).max(axis=1))
    if len(traj) > 1:  # JointTrajectory.sample: cubic along the chord, acceleration linear in time
        sig = np.linalg.norm(traj.velocities, axis=1)
        dt = np.diff(traj.time_from_start)
        D = np.diff(traj.positions, axis=0)
        ell = np.linalg.norm(D, axis=1)
        mean = ell / dt
        ends = np.abs(np.stack([6 * mean - 4 * sig[:-1] - 2 * sig[1:], 4 * sig[1:] + 2 * sig[:-1] - 6 * mean])) / dt
        a_exec = (np.abs(D) / ell[:, None]) * ends.max(axis=0)[:, None]
        a_exec = np.maximum(a_exec, np.abs(traj.controller_accelerations()).max(axis=1))  # a controller's cubics
        r[:-1] = np.maximum(r[:-1], (a_exec / amax).max(axis=1))
        r[1:] = np.maximum(r[1:], (a_exec / amax).max(axis=1))
    return np.maximum(r, (np.abs(traj.jerks()) / jmax).max(axis=1) ** (2.0 / 3.0))


def _filter_path(p: _Path, g: _Grid, x: np.ndarray, jmax: np.ndarray, dt: float | None):
    """Filter each rest-to-rest portion of the profile ``x (N,)`` on grid ``g`` and sample it exactly.

    Returns arc positions, times and path speeds of the output points (every waypoint, at the time the
    filtered motion passes it, plus samples every ``h`` of time), the duration and the longest window.
    """
    stops = np.flatnonzero(x == 0.0)
    s_parts, t_parts, v_parts = [g.s[:1]], [np.zeros(1)], [np.zeros(1)]
    start, tau_max = 0.0, 0.0
    for i0, i1 in zip(stops[:-1], stops[1:]):
        pr = _Profile(g.s[i0 : i1 + 1], x[i0 : i1 + 1])
        tau = _filter_length(pr, g, jmax)
        T = pr.T + tau
        h = min(max(tau / 8.0, T / 4000.0), 0.02, dt if dt is not None else np.inf)
        ts = np.linspace(0.0, T, max(int(math.ceil(T / h)), 2) + 1)
        ss, _ = pr.filtered(ts, tau)
        ss = np.maximum.accumulate(ss)
        # waypoints inside the portion: the time the filtered motion passes them (Newton)
        wp = p.S[(p.S > pr.s[0]) & (p.S < pr.s[-1])]
        k = np.clip(np.searchsorted(ss, wp), 1, len(ts) - 1)
        lo, hi = ts[k - 1], ts[k]
        tw = lo + (hi - lo) * (wp - ss[k - 1]) / np.maximum(ss[k] - ss[k - 1], 1e-300)
        for _ in range(6):  # Newton on s_f(t) = wp (s_f' = v_f > 0 inside), kept in the bracket
            sw, vw = pr.filtered(tw, tau)
            tw = np.clip(tw - (sw - wp) / np.maximum(vw, 1e-300), lo, hi)
        inner = ts[1:-1]
        if len(tw):  # time samples only where the waypoints are sparser than h (no tiny intervals)
            inner = inner[np.abs(inner[:, None] - np.r_[tw, T][None]).min(axis=1) > 0.5 * h]
        t_all = np.concatenate([inner, tw, ts[-1:]])
        order = np.argsort(t_all, kind="stable")
        t_all = t_all[order]
        s_all, v_all = pr.filtered(t_all, tau)
        is_wp = np.concatenate([np.zeros(len(inner), bool), np.ones(len(tw), bool), [True]])[order]
        s_all[is_wp] = np.concatenate([wp, pr.s[-1:]])  # exactly on the waypoints (sorted alike)
        v_all[-1] = 0.0
        s_parts.append(s_all)
        t_parts.append(start + t_all)
        v_parts.append(v_all)
        start += T
        tau_max = max(tau_max, tau)
    return np.concatenate(s_parts), np.concatenate(t_parts), np.concatenate(v_parts), start, tau_max


def _filtered_duration(g: _Grid, x: np.ndarray, jmax: np.ndarray) -> float:
    """Duration [s] of the filtered profile ``x`` (each portion's time plus its window)."""
    stops = np.flatnonzero(x == 0.0)
    total = 0.0
    for i0, i1 in zip(stops[:-1], stops[1:]):
        pr = _Profile(g.s[i0 : i1 + 1], x[i0 : i1 + 1])
        total += pr.T + _filter_length(pr, g, jmax)
    return total


def _build_timed(g: _Grid, sig: np.ndarray, time: np.ndarray, names, labels) -> JointTrajectory:
    """Trajectory through the grid points at the given times with path speeds ``sig``; accelerations
    are the interval differences of the reported velocities (so ``v_i + a_i Δt_i = v_{i+1}``)."""
    V = sig[:, None] * g.t
    A = np.zeros_like(V)
    A[:-1] = np.diff(V, axis=0) / np.diff(time)[:, None]
    return JointTrajectory(names, g.q, V, A, time, g.seg.astype(np.int64), labels)


def _capped(g: _Grid, xcap: np.ndarray) -> _Grid:
    return dataclasses.replace(g, xmax=np.minimum(g.xmax, xcap), F0=np.minimum(g.F0, xcap[:-1]))


def _speed_caps(g: _Grid, x: np.ndarray, jmax: np.ndarray) -> np.ndarray:
    """σ² caps ``(N,)`` that give each rest-to-rest portion of ``x`` a cruise of at least one filter
    window: for a straight move of length ``L`` with path limits ``A``, ``J`` the peak speed
    ``V = A (√(w² + 4L/A) − w) / 2``, ``w = A/J``, makes the filtered (S-curve) profile time-optimal
    (Biagiotti & Melchiorri 2012, FIR filters for online trajectory planning)."""
    cap = np.full(len(x), np.inf)
    stops = np.flatnonzero(x == 0.0)
    for i0, i1 in zip(stops[:-1], stops[1:]):
        if i1 - i0 < 2:
            continue
        pr = _Profile(g.s[i0 : i1 + 1], x[i0 : i1 + 1])
        A = float(np.abs(pr.a).max())
        J = float(np.min(jmax / np.maximum(np.abs(g.t[i0 : i1 + 1]).max(axis=0), 1e-12)))
        w = 1.02 * A / J + 2.0 * float(np.diff(pr.t).max())  # the cruise a little longer than the window
        V = A * (math.sqrt(w**2 + 4.0 * float(pr.s[-1] - pr.s[0]) / A) - w) / 2.0
        cap[i0 + 1 : i1] = V * V
    return cap


def _jerk_run(p: _Path, labels, vmax, amax, jmax, names, dt, max_step, min_pieces) -> JointTrajectory:
    """Jerk-limited trajectory of one prepared path (module docstring, "Jerk limit")."""
    s0 = _initial_s(p, max_step, min_pieces)
    base = [_grid(p, s0, vmax, amax * c) for c in _JERK_ACCEL_SCALES]
    # candidates: each acceleration scale, without and with the cruise-making speed cap; the shortest
    # filtered profile wins
    free = _profile(base)
    caps = [_speed_caps(g, x, jmax) for g, x in zip(base, free)]
    capped = _profile([_capped(g, c) for g, c in zip(base, caps)])
    cands = [(i, np.full(len(s0), np.inf), x) for i, x in enumerate(free)]
    cands += [(i, caps[i], x) for i, x in enumerate(capped)]
    choice, xcap, x = min(cands, key=lambda c: _filtered_duration(base[0], c[2], jmax))
    xcap = np.minimum(base[choice].xmax, xcap)
    for rnd in range(_JERK_ROUNDS):
        if rnd:
            x = _profile([_capped(base[choice], xcap)])[0]
        s_out, t_out, v_out, _, tau = _filter_path(p, base[0], x, jmax, dt)
        g_out = _grid(p, s_out, vmax, amax)
        traj = _build_timed(g_out, v_out, t_out, names, labels)
        r = _limit_ratios(traj, vmax, amax, jmax)
        worst = float(r.max())
        if worst <= _RATIO_TOL:
            return traj
        # slow the unfiltered profile down around each violation (where the window averages it): there
        # its σ² is divided by the ratio
        bad = np.flatnonzero(r > _RATIO_TOL)
        x_ref = np.maximum(v_out, np.maximum(np.r_[v_out[1:], 0.0], np.r_[0.0, v_out[:-1]]))[bad] ** 2
        reach = np.sqrt(x_ref) * tau * _JERK_REACH + max_step
        near = np.abs(base[0].s[:, None] - s_out[bad][None]) <= reach[None]
        shrink = np.where(near, 1.0 / (1.02 * r[bad])[None], 1.0).min(axis=1)
        xcap = np.minimum(xcap, np.where(shrink < 1.0, x * shrink, np.inf))
    # uniform time scaling by k = sqrt(worst) fixes every limit exactly
    k = math.sqrt(worst) * (1.0 + 1e-12)
    return _build_timed(g_out, v_out / k, t_out * k, names, labels)
