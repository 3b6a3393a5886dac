"""Timing: limits from sampling (with and without a jerk limit), blends within their bound, no stop at a
blended corner, stops without blends, agreement with toppra and Ruckig on straight segments."""

import math

import numpy as np
import pytest

import jaxplan
from jaxplan.timing import Blend, blend, parameterize, parameterize_batch

TOL = 1e-6


@pytest.fixture(scope="module", params=("ur10", "fanuc_m20ia20m"))
def limits(request):
    r = jaxplan.load_robot(request.param)
    vmax, amax = np.asarray(r.velocity, np.float64), np.asarray(r.acceleration, np.float64)
    return vmax, amax, 5.0 * amax, r.joint_names


def corner_path(angle_deg: float, legs=(0.6, 0.5), dof: int = 6) -> np.ndarray:
    """Three waypoints with one corner turning by ``angle_deg`` (in the plane of joints 0 and 1)."""
    a = math.radians(angle_deg)
    q0 = np.array([0.1, -1.2, 0.4, 0.2, 1.0, -0.3])[:dof]
    u1 = np.zeros(dof)
    u1[0] = 1.0
    u2 = np.zeros(dof)
    u2[0], u2[1] = math.cos(a), math.sin(a)
    q1 = q0 + legs[0] * u1
    return np.stack([q0, q1, q1 + legs[1] * u2])


def poly_distance(X, W):
    """Distance of each point ``X`` to the polyline ``W`` (independent of the library's helper)."""
    out = []
    for x in X:
        best = np.inf
        for a, b in zip(W[:-1], W[1:]):
            d = b - a
            t = np.clip(np.dot(x - a, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
            best = min(best, np.linalg.norm(x - a - t * d))
        out.append(best)
    return np.asarray(out)


def sampled_limits(traj, h=1e-4, n=4000):
    """Largest |velocity| and |acceleration| per joint from central differences of ``sample``."""
    t = np.linspace(h, traj.duration - h, n)
    q0, q1, q2 = traj.sample(t - h), traj.sample(t), traj.sample(t + h)
    return np.abs(q2 - q0).max(axis=0) / (2 * h), np.abs(q2 - 2 * q1 + q0).max(axis=0) / h**2


def check_limits(traj, vmax, amax, jmax=None, sampled=True):
    t = traj.time_from_start
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    np.testing.assert_array_equal(traj.velocities[[0, -1]], 0.0)
    assert np.all(np.abs(traj.velocities) <= vmax * (1 + TOL))
    assert np.all(np.abs(traj.accelerations) <= amax * (1 + TOL))
    np.testing.assert_allclose(traj.velocities[:-1] + traj.accelerations[:-1] * np.diff(t)[:, None],
                               traj.velocities[1:], atol=1e-9)
    if jmax is not None:
        assert np.all(np.abs(traj.jerks()) <= jmax * (1 + TOL))
    if sampled:  # the executed motion (JointTrajectory.sample), differentiated numerically
        v, a = sampled_limits(traj)
        assert np.all(v <= vmax * (1 + 1e-4)), v / vmax
        assert np.all(a <= amax * (1 + 1e-3)), a / amax


@pytest.mark.parametrize("seed", [0, 1])
def test_random_polylines_keep_limits(limits, seed):
    vmax, amax, jmax, names = limits
    path = np.random.default_rng(seed).uniform(-1.5, 1.5, (4, 6))
    check_limits(parameterize(path, vmax, amax, names), vmax, amax)
    traj = parameterize(path, vmax, amax, names, jerk=jmax)
    check_limits(traj, vmax, amax, jmax)
    np.testing.assert_allclose(traj.positions[[0, -1]], path[[0, -1]], atol=1e-12)
    assert poly_distance(traj.positions, path).max() < TOL  # on the path


def test_jerks_definition():
    """Slopes of the acceleration through the interval midpoints, zero acceleration at both ends."""
    from jaxplan.trajectory import JointTrajectory

    t = np.array([0.0, 1.0, 3.0, 4.0])
    acc = np.array([[2.0], [-1.0], [4.0], [0.0]])
    z = np.zeros((4, 1))
    traj = JointTrajectory(("j",), z, z, acc, t, np.zeros(4, np.int64), ("path",))
    # nodes: (0, 0), (0.5, 2), (2, -1), (3.5, 4), (4, 0)
    np.testing.assert_allclose(traj.jerks()[:, 0], [4.0, -2.0, 5.0 / 1.5, -8.0])


def test_blend_within_bound_endpoints_exact(limits):
    vmax, amax, _, names = limits
    rng = np.random.default_rng(3)
    path = rng.uniform(-1.0, 1.0, (6, 6))
    for dev in (0.005, 0.05):
        b = blend(path, dev)
        assert isinstance(b, Blend) and b.corners == 4 and 0 < b.deviation <= dev
        np.testing.assert_array_equal(b.path[[0, -1]], path[[0, -1]])
        assert np.abs(np.diff(b.path, axis=0)).max() <= math.radians(1.0) + 1e-12  # dense: ≤ 1° per joint
        # every point of the dense polyline, chords included, within the bound (independently measured)
        f = np.linspace(0.0, 1.0, 5)[:, None, None]
        chords = (b.path[:-1] + f * np.diff(b.path, axis=0)).reshape(-1, 6)
        assert poly_distance(chords, path).max() <= b.deviation + 1e-12
        # outside the windows the samples lie on the input polyline
        inside = np.zeros(len(b.path), bool)
        for i0, i1 in b.windows:
            inside[i0 + 1 : i1] = True
        assert poly_distance(b.path[~inside], path).max() < 1e-12
        check_limits(parameterize(b.path, vmax, amax, names), vmax, amax, sampled=False)


def test_no_stop_at_blended_30deg_corner(limits):
    vmax, amax, jmax, names = limits
    path = corner_path(30.0)
    raw = parameterize(path, vmax, amax, names)
    i = int(np.flatnonzero(np.all(raw.positions == path[1], axis=1))[0])
    np.testing.assert_array_equal(raw.velocities[i], 0.0)  # without blends: at rest at the corner
    b = blend(path, 0.01)
    (i0, i1), = b.windows
    for traj in (parameterize(b.path, vmax, amax, names), parameterize(b.path, vmax, amax, names, jerk=jmax)):
        speed = np.linalg.norm(traj.velocities, axis=1)
        # the trajectory points inside the blend window: all passed at speed
        lo, hi = (np.flatnonzero(np.all(traj.positions == b.path[k], axis=1))[0] for k in (i0, i1))
        assert speed[lo : hi + 1].min() > 0.05
        assert np.all(speed[1:-1] > 0)
    assert parameterize(b.path, vmax, amax, names).duration < raw.duration


@pytest.mark.parametrize("angle", [12.0, 45.0, 120.0])
def test_sharp_corners_stop_without_blends(limits, angle):
    vmax, amax, _, names = limits
    path = corner_path(angle)
    traj = parameterize(path, vmax, amax, names)
    i = np.flatnonzero(np.all(traj.positions == path[1], axis=1))
    assert len(i) == 1 and np.all(traj.velocities[i[0]] == 0.0)
    check_limits(traj, vmax, amax)


def test_blend_keeps_segments_and_falls_back_cleanly(ur10):
    from jaxplan.trajectory import concatenate_paths

    stored = corner_path(90.0)[:2]
    online = np.stack([stored[-1], stored[-1] + np.array([0.0, 0.3, 0.0, 0.0, 0.0, 0.0])])
    path, segments = concatenate_paths([(stored, "stored"), (online, "online")])
    b = blend(path, 0.02, segments)
    (i0, i1), = b.windows
    assert [lab for _, lab in b.segments] == ["stored", "online"] and b.segments[0][0] == 0
    assert i0 < b.segments[1][0] < i1  # the join moves to where the blend passes it
    traj = parameterize(b.path, np.asarray(ur10.velocity), np.asarray(ur10.acceleration), ur10.joint_names,
                        b.segments)
    assert traj.segment_labels == ("stored", "online") and traj.segment[0] == 0 and traj.segment[-1] == 1
    # nothing to round: the path comes back densified, no windows, zero deviation
    straight = np.stack([stored[0], stored[0] + 0.5])
    b0 = blend(straight, 0.02)
    assert b0.windows == [] and b0.deviation == 0.0 and poly_distance(b0.path, straight).max() < 1e-12
    assert blend(path, 0.0).windows == []
    with pytest.raises(ValueError, match=r"max_deviation must be >= 0 and finite, got -1"):
        blend(path, -1)
    with pytest.raises(ValueError, match=r"jerk must be positive and finite, got jerk\[2\] = 0.0"):
        parameterize(path, np.asarray(ur10.velocity), np.asarray(ur10.acceleration), ur10.joint_names,
                     jerk=[1.0, 1.0, 0.0, 1.0, 1.0, 1.0])


@pytest.mark.parametrize("d", [[1.0, -0.5, 0.3, 0.0, 0.0, 0.2], [0.05, 0.02, 0, 0, 0, 0], [0, 0, 0, 3.0, -6.0, 0.5]])
def test_straight_segment_agrees_with_toppra(limits, d):
    toppra = pytest.importorskip("toppra")
    import toppra.algorithm as ta
    import toppra.constraint as tc

    vmax, amax, _, names = limits
    q0 = np.array([0.1, -1.2, 0.4, 0.0, 1.0, -0.3])
    W = np.stack([q0, q0 + np.asarray(d)])
    ours = parameterize(W, vmax, amax, names).duration
    spline = toppra.SplineInterpolator([0.0, 1.0], W)
    cons = [tc.JointVelocityConstraint(np.c_[-vmax, vmax]), tc.JointAccelerationConstraint(np.c_[-amax, amax])]
    theirs = ta.TOPPRA(cons, spline, parametrizer="ParametrizeConstAccel").compute_trajectory().duration
    assert 0.9 < ours / theirs < 1.1


@pytest.mark.parametrize("d", [[1.0, -0.5, 0.3, 0.0, 0.0, 0.2], [0.3, 0, 0, 0, 0, 0], [0, 0, 0, 3.0, -6.0, 0.5]])
def test_jerk_straight_segment_near_ruckig(limits, d):
    ruckig = pytest.importorskip("ruckig")
    vmax, amax, jmax, names = limits
    q0 = np.array([0.1, -1.2, 0.4, 0.0, 1.0, -0.3])
    q1 = q0 + np.asarray(d)
    traj = parameterize(np.stack([q0, q1]), vmax, amax, names, jerk=jmax)
    check_limits(traj, vmax, amax, jmax)
    inp = ruckig.InputParameter(6)
    inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax.tolist(), amax.tolist(), jmax.tolist()
    inp.synchronization = ruckig.Synchronization.Phase  # straight line, time-optimal
    ref = ruckig.Trajectory(6)
    ruckig.Ruckig(6).calculate(inp, ref)
    assert 0.99 < traj.duration / ref.duration < 1.1


def test_jerk_on_blended_path_and_batch(limits):
    vmax, amax, jmax, names = limits
    path = corner_path(60.0)
    b = blend(path, 0.02)
    traj = parameterize(b.path, vmax, amax, names, jerk=jmax)
    check_limits(traj, vmax, amax, jmax, sampled=False)
    assert poly_distance(traj.positions, b.path).max() < TOL
    paths = [path, corner_path(20.0)[:2], np.zeros((1, 6))]
    padded = np.zeros((3, 3, 6))
    for k, p in enumerate(paths):
        padded[k, : len(p)], padded[k, len(p) :] = p, p[-1]
    batch = parameterize_batch(padded, np.array([3, 2, 1]), vmax, amax, names, jerk=jmax)
    for p, tb in zip(paths, batch):
        tl = parameterize(p, vmax, amax, names, jerk=jmax)
        np.testing.assert_allclose(tb.time_from_start, tl.time_from_start, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("seed", range(6))
def test_straight_edge_closed_form_is_the_passes_answer(limits, seed):
    """A one-edge path is timed in closed form (`_line_profile`): same grid and σ² as the rows + passes."""
    from jaxplan import timing as tm

    vmax, amax, _, names = limits
    rng = np.random.default_rng(seed)
    a = rng.uniform(-2, 2, len(vmax))
    b = a + rng.uniform(-1, 1, len(vmax)) * rng.choice([1e-3, 0.1, 3.0])
    b[rng.integers(len(vmax))] = a[rng.integers(len(vmax))] if seed % 2 else b[0]  # some joints still
    W = np.linspace(a, b, int(rng.integers(2, 40)))  # a densified straight line: one edge after _prepare
    p = tm._prepare(W, np.zeros(1, np.int64), math.radians(10.0))
    assert len(p.W) == 2
    for max_step, pieces in ((0.05, 32), (0.02, 64), (0.5, 2)):
        s = tm._initial_s(p, max_step, pieces)
        g_fast, x_fast = tm._line_profile(p, s, vmax, amax)
        g = tm._grid(p, s, vmax, amax)
        (x,) = tm._profile([g])
        np.testing.assert_allclose(x_fast, x, rtol=1e-9, atol=1e-12 * max(1.0, x.max()))
        for k in ("q", "t", "s", "xmax", "seg"):
            np.testing.assert_allclose(getattr(g_fast, k), getattr(g, k), rtol=1e-12, atol=1e-12, err_msg=k)
    traj = parameterize(W, vmax, amax, names, dt=0.01)
    assert np.all(np.diff(traj.time_from_start) <= 0.01 * (1 + 1e-9))
    assert np.all(np.abs(traj.velocities) <= vmax * (1 + 1e-9)) and np.all(np.abs(traj.accelerations) <= amax * (1 + 1e-6))


def test_many_equals_one_by_one(limits, monkeypatch):
    """`parameterize_many` gives each path what `parameterize` gives it alone: paths of mixed lengths (several in
    one padded interval count, so they share the passes, and single ones), segments, a line, a point."""
    from jaxplan import timing as tm

    vmax, amax, _, names = limits
    rng = np.random.default_rng(4)
    paths, segments = [], []
    for k in range(13):
        n = [3, 3, 4, 5, 12][k % 5]
        W = np.cumsum(rng.uniform(-0.4, 0.4, (n, len(vmax))) * (1 + 3 * (k % 3)), axis=0)
        paths.append(W)
        segments.append([(0, "stored"), (n // 2, "online")] if k % 2 else None)
    # Straight lines (timed together, vectorized): short and long, a joint that stays, a segment that starts at
    # the end point; a point.
    for k, scale in enumerate((1e-3, 0.05, 0.7, 2.5, 6.0)):
        a = rng.uniform(-2, 2, len(vmax))
        b = a + rng.uniform(-1, 1, len(vmax)) * scale
        b[k] = a[k]
        paths.append(np.stack([a, b]))
        segments.append([(0, "online"), (1, "end")] if k == 2 else None)
    paths += [paths[1][:1]]
    segments += [None]
    calls = []
    passes = tm._passes
    monkeypatch.setattr(tm, "_passes", lambda *a: calls.append(a[0].shape[0]) or passes(*a))
    many = tm.parameterize_many(paths, vmax, amax, names, segments, max_step=0.05, min_pieces=32)
    assert max(calls) == tm._BATCH and 1 in calls and len(calls) < 13  # batched chunks and single paths
    for P, sg, tb in zip(paths, segments, many):
        tl = tm.parameterize(P, vmax, amax, names, sg, max_step=0.05, min_pieces=32)
        np.testing.assert_allclose(tb.time_from_start, tl.time_from_start, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(tb.positions, tl.positions, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(tb.segment, tl.segment)
        assert tb.segment_labels == tl.segment_labels
    with pytest.raises(ValueError, match="segments must have one entry per path"):
        tm.parameterize_many(paths, vmax, amax, names, segments[:2])
    assert tm.parameterize_many([], vmax, amax, names) == []

def test_coefficients_in_the_pass_equal_those_at_once(limits, monkeypatch):
    """Above `_PAIRS_AT_ONCE` pairs the passes compute each interval's coefficients inside the backward pass (long
    paths); both routes give the same profile (here forced on ordinary paths, which take the other route)."""
    from jaxplan import timing as tm

    vmax, amax, _, names = limits
    rng = np.random.default_rng(7)
    paths = [np.cumsum(rng.uniform(-0.3, 0.3, (n, len(vmax))), axis=0) for n in (3, 9, 30, 30, 30, 30)]
    at_once = tm.parameterize_many(paths, vmax, amax, names, max_step=0.05, min_pieces=32)
    monkeypatch.setattr(tm, "_PAIRS_AT_ONCE", 0)
    in_pass = tm.parameterize_many(paths, vmax, amax, names, max_step=0.05, min_pieces=32)
    for a, b in zip(at_once, in_pass):
        np.testing.assert_allclose(a.time_from_start, b.time_from_start, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(a.velocities, b.velocities, rtol=1e-12, atol=1e-12)


def test_vectorized_lines_equal_the_per_path_route(limits):
    """Straight paths (a single one too) go through `_line_trajectories`; each equals the per-path route
    (`_prepare`, `_initial_s`, `_line_profile`, `_build`) to rounding."""
    from jaxplan import timing as tm

    vmax, amax, _, names = limits
    rng = np.random.default_rng(11)
    for scale in (1e-3, 0.3, 4.0):
        a = rng.uniform(-2, 2, len(vmax))
        W = np.stack([a, a + rng.uniform(-1, 1, len(vmax)) * scale])
        st, lab = tm._segments(None, 2)
        p = tm._prepare(W, st, math.radians(10.0))
        g, x = tm._line_profile(p, tm._initial_s(p, 0.05, 32), vmax, amax)
        ref, _ = tm._build(g, x, names, lab)
        (fast,) = tm.parameterize_many([W], vmax, amax, names, max_step=0.05, min_pieces=32)
        np.testing.assert_allclose(fast.time_from_start, ref.time_from_start, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(fast.positions, ref.positions, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast.velocities, ref.velocities, rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(fast.segment, ref.segment)


def test_blendable_says_where_blend_has_something_to_round():
    """`blendable` lets the planner skip `blend` where it would return no window: never False for a path `blend`
    rounds (corners just above and below its 1° threshold, duplicates, densified straight runs, one-edge paths),
    and the same for a batch as path by path."""
    from jaxplan.timing import blendable

    rng = np.random.default_rng(5)
    paths, rounded = [], []
    for trial in range(120):
        k = int(rng.integers(2, 6))
        P = [rng.uniform(-1, 1, 6)]
        d = rng.normal(size=6)
        for _ in range(k - 1):
            turn = np.radians(rng.choice([0.0, 0.5, 0.999, 1.001, 1.5, 20.0]))
            e = rng.normal(size=6)
            e -= (e @ d) / (d @ d) * d
            d = np.cos(turn) * d / np.linalg.norm(d) + np.sin(turn) * e / np.linalg.norm(e)
            step = d * rng.uniform(0.05, 0.4)
            n = int(rng.integers(1, 4))  # a densified edge: collinear waypoints
            P += [P[-1] + step * (j + 1) / n for j in range(n)]
            if rng.random() < 0.2:
                P.append(P[-1].copy())  # a duplicate waypoint
        P = np.array(P)
        paths.append(P)
        rounded.append(bool(blend(P, 0.02).windows))
    flags = blendable(paths)
    assert not np.any(np.array(rounded) & ~flags)  # never skips a path blend rounds
    assert np.array_equal(flags, [blendable([P])[0] for P in paths])
    assert flags.sum() > sum(rounded) / 2 and (~flags).sum() > 10  # both kinds occur
    assert not blendable([np.zeros((2, 6)), np.linspace(0, 1, 9)[:, None] * np.ones(6)]).any()
