"""Time parameterisation: limits, on-path, continuity at joins, optimality, FollowJointTrajectory JSON, errors."""

import json

import numpy as np
import pytest

import jaxplan
from jaxplan.timing import blend, parameterize, parameterize_batch
from jaxplan.trajectory import JointTrajectory, concatenate_paths

TOL = 1e-6


@pytest.fixture(scope="module", params=("ur10", "fanuc_m20ia20m"))
def limits(request):
    r = jaxplan.load_robot(request.param)
    return np.asarray(r.velocity, np.float64), np.asarray(r.acceleration, np.float64), r.joint_names


def dense_curve(rng, dof=6, step=np.radians(1.0)):
    """A smooth random joint curve sampled so that no joint moves more than ``step`` between waypoints."""
    amp, freq, phase = rng.uniform(0.2, 1.0, dof), rng.uniform(0.3, 1.5, dof), rng.uniform(0, 2 * np.pi, dof)
    u = np.linspace(0.0, 2.0, 4001)[:, None]
    Q = amp * np.sin(freq * np.pi * u + phase)
    keep = [0]  # resample at ≤ step per joint
    for i in range(1, len(Q)):
        if np.max(np.abs(Q[i] - Q[keep[-1]])) > step:
            keep.append(i - 1)
    keep.append(len(Q) - 1)
    return Q[np.unique(keep)]


def coarse_path(rng, dof=6, n=5):
    return rng.uniform(-2.0, 2.0, (n, dof))


def polyline_position(path, P):
    """For each point of ``P``, (distance to the polyline, arc-length position), matched in order along it."""
    A, D = path[:-1], np.diff(path, axis=0)
    L2 = np.einsum("kj,kj->k", D, D)
    S = np.concatenate([[0.0], np.cumsum(np.sqrt(L2))])
    dist, where = np.empty(len(P)), np.empty(len(P))
    k = 0
    for i, p in enumerate(P):
        f = np.clip(np.einsum("kj,kj->k", p - A[k:], D[k:]) / np.where(L2[k:] > 0, L2[k:], 1), 0, 1)
        d = np.linalg.norm(A[k:] + f[:, None] * D[k:] - p, axis=1)
        j = int(np.argmax(d < TOL)) if np.any(d < TOL) else int(np.argmin(d))  # first edge (in order) it is on
        k += j
        dist[i], where[i] = d[j], S[k] + f[j] * np.sqrt(L2[k])
    return dist, where


def check(traj: JointTrajectory, path, vmax, amax):
    t = traj.time_from_start
    assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert np.all(np.abs(traj.velocities) <= vmax * (1 + TOL))
    assert np.all(np.abs(traj.accelerations) <= amax * (1 + TOL))
    np.testing.assert_array_equal(traj.velocities[[0, -1]], 0.0)
    np.testing.assert_array_equal(traj.accelerations[-1], 0.0)
    np.testing.assert_allclose(traj.positions[[0, -1]], path[[0, -1]], atol=1e-12)
    # the constant-acceleration model is consistent: v_i + a_i Δt_i = v_{i+1} (velocity continuous everywhere)
    np.testing.assert_allclose(
        traj.velocities[:-1] + traj.accelerations[:-1] * np.diff(t)[:, None], traj.velocities[1:], atol=1e-9
    )
    dist, s = polyline_position(path, traj.positions)
    assert dist.max() < TOL
    assert np.all(np.diff(s) > -1e-12)
    # every waypoint is reached
    assert polyline_position(traj.positions, path)[0].max() < TOL


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_dense_paths(limits, seed):
    vmax, amax, names = limits
    path = dense_curve(np.random.default_rng(seed))
    traj = parameterize(path, vmax, amax, names)
    check(traj, path, vmax, amax)
    # dense smooth paths are not stopped at every waypoint
    interior = np.isin(traj.positions, path).all(axis=1)
    interior[[0, -1]] = False
    assert np.mean(np.linalg.norm(traj.velocities[interior], axis=1) > 0) > 0.95
    # and a limit is active somewhere (no needless slowness)
    assert max(np.max(np.abs(traj.velocities) / vmax), np.max(np.abs(traj.accelerations) / amax)) > 0.999


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_coarse_paths_stop_at_corners(limits, seed):
    vmax, amax, names = limits
    path = coarse_path(np.random.default_rng(seed))
    traj = parameterize(path, vmax, amax, names)
    check(traj, path, vmax, amax)
    for w in path[1:-1]:  # large random corners: at rest there
        i = np.flatnonzero(np.all(traj.positions == w, axis=1))
        assert len(i) == 1 and np.all(traj.velocities[i[0]] == 0.0)


def test_sample_follows_path(limits):
    vmax, amax, names = limits
    path = dense_curve(np.random.default_rng(5))[:80]
    traj = parameterize(path, vmax, amax, names)
    np.testing.assert_allclose(traj.sample(traj.time_from_start), traj.positions, atol=1e-12)
    ts = np.linspace(0, traj.duration, 3001)
    Q = traj.sample(ts)
    assert Q.shape == (3001, 6)
    dist, s = polyline_position(path, Q)
    assert dist.max() < TOL and np.all(np.diff(s) > -1e-12)
    assert traj.sample(np.array([[-1.0, 1e9]])).shape == (1, 2, 6)


@pytest.mark.parametrize("d", [[1.0, -0.5, 0.3, 0.0, 0.0, 0.2], [0.02, 0.01, 0, 0, 0, 0], [0, 0, 0, 3.0, -6.0, 0.5]])
def test_straight_segment_is_time_optimal(limits, d):
    vmax, amax, names = limits
    q0 = np.array([0.1, -1.2, 0.4, 0.0, 1.0, -0.3])
    q1 = q0 + np.asarray(d)
    traj = parameterize(np.stack([q0, q1]), vmax, amax, names)
    check(traj, np.stack([q0, q1]), vmax, amax)

    def t_min(dist, v, a):  # rest-to-rest, bang-bang (triangular) or trapezoidal
        return 2 * np.sqrt(dist / a) if dist < v * v / a else dist / v + v / a

    optimum = max(t_min(abs(x), v, a) for x, v, a in zip(d, vmax, amax) if x != 0)
    assert optimum <= traj.duration * (1 + 1e-9) <= optimum * 1.01


@pytest.mark.parametrize("smooth", [True, False])
def test_stored_online_join_is_continuous(limits, smooth):
    vmax, amax, names = limits
    rng = np.random.default_rng(7)
    curve = dense_curve(rng)
    m = len(curve) // 2
    stored = curve[: m + 1]
    online = curve[m:] if smooth else stored[-1] + np.linspace(0, 1, 30)[:, None] * rng.uniform(-0.5, 0.5, 6)
    path, segments = concatenate_paths([(stored, "stored"), (online, "online")])
    assert segments == [(0, "stored"), (m, "online")] and len(path) == len(stored) + len(online) - 1
    traj = parameterize(path, vmax, amax, names, segments=segments)
    check(traj, path, vmax, amax)
    assert traj.segment_labels == ("stored", "online")
    j = int(np.flatnonzero(np.all(traj.positions == stored[-1], axis=1))[0])
    assert traj.segment[j] == 1 and np.all(traj.segment[:j] == 0) and np.all(traj.segment[j:] == 1)
    dt = traj.time_from_start[j] - traj.time_from_start[j - 1]
    v_in = traj.velocities[j - 1] + traj.accelerations[j - 1] * dt
    np.testing.assert_allclose(v_in, traj.velocities[j], atol=1e-9)  # same coming in and going out
    if smooth:
        assert np.linalg.norm(traj.velocities[j]) > 0.05  # a smooth join is passed at speed
    else:
        np.testing.assert_array_equal(traj.velocities[j], 0.0)  # a sharp one at rest


def test_json_round_trip(tmp_path, ur10):
    vmax, amax = np.asarray(ur10.velocity), np.asarray(ur10.acceleration)
    rng = np.random.default_rng(3)
    stored = coarse_path(rng, n=3)
    path, segments = concatenate_paths([(stored, "stored"), (np.stack([stored[-1], stored[-1] + 0.4]), "online")])
    traj = parameterize(path, vmax, amax, ur10.joint_names, segments=segments)
    out = tmp_path / "sub" / "goal.json"
    traj.to_json(out)
    assert [p.name for p in out.parent.iterdir()] == ["goal.json"]  # no temporary file left behind
    d = json.loads(out.read_text())
    assert d == json.loads(json.dumps(traj.to_dict()))
    assert d["trajectory"]["joint_names"] == list(ur10.joint_names)
    pts = d["trajectory"]["points"]
    assert len(pts) == len(traj)
    assert set(pts[0]) == {"positions", "velocities", "accelerations", "time_from_start"}
    assert set(pts[0]["time_from_start"]) == {"sec", "nanosec"}
    stamps = [p["time_from_start"] for p in pts]
    assert all(isinstance(s["sec"], int) and isinstance(s["nanosec"], int) for s in stamps)
    assert all(0 <= s["nanosec"] < 10**9 for s in stamps)
    ns = [p["time_from_start"]["sec"] * 10**9 + p["time_from_start"]["nanosec"] for p in pts]
    assert ns[0] == 0 and all(b > a for a, b in zip(ns, ns[1:]))
    assert [s["label"] for s in d["segments"]] == ["stored", "online"]
    assert sum(s["num_points"] for s in d["segments"]) == len(traj) and d["segments"][0]["first_point"] == 0
    assert all(p["accelerations"] == [] for p in pts)  # (`to_dict`: a controller then interpolates cubics)
    back = JointTrajectory.from_dict(d)
    np.testing.assert_array_equal(back.positions, traj.positions)
    np.testing.assert_array_equal(back.velocities, traj.velocities)
    np.testing.assert_allclose(back.time_from_start, traj.time_from_start, atol=1e-9)
    np.testing.assert_allclose(back.accelerations, traj.accelerations, rtol=1e-6, atol=1e-6)  # recomputed
    assert back.segment_labels == traj.segment_labels and np.array_equal(back.segment, traj.segment)
    full = traj.to_dict(accelerations=True)
    assert full["trajectory"]["points"][1]["accelerations"] == traj.accelerations[1].tolist()
    np.testing.assert_array_equal(JointTrajectory.from_dict(full).accelerations, traj.accelerations)


def _hermite_peaks(traj: JointTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """Per joint, the largest |acceleration| of the cubic through each interval's end positions and velocities
    (what a controller given positions and velocities only interpolates), and of the quintic that also takes the
    points' accelerations (what it does when they are given)."""
    q, v, a, t = traj.positions, traj.velocities, traj.accelerations, traj.time_from_start
    h = np.diff(t)[:, None]
    dq = q[1:] - q[:-1]
    cubic = np.maximum(np.abs(6 * dq - (4 * v[:-1] + 2 * v[1:]) * h), np.abs(6 * dq - (2 * v[:-1] + 4 * v[1:]) * h)) / h**2
    np.testing.assert_allclose(cubic.max(0), np.abs(traj.controller_accelerations()).max((0, 1)), rtol=1e-9)
    u = np.linspace(0.0, 1.0, 17)[:, None, None]
    basis = [-60 * u + 180 * u**2 - 120 * u**3, -36 * u + 96 * u**2 - 60 * u**3, 1 - 9 * u + 18 * u**2 - 10 * u**3,
             3 * u - 12 * u**2 + 10 * u**3, -24 * u + 84 * u**2 - 60 * u**3, 60 * u - 180 * u**2 + 120 * u**3]
    quintic = (basis[0] * q[:-1] + basis[1] * v[:-1] * h + basis[2] * a[:-1] * h**2 + basis[3] * a[1:] * h**2
               + basis[4] * v[1:] * h + basis[5] * q[1:]) / h**2
    return cubic.max(0), np.abs(quintic).max((0, 1))


def test_a_controller_interpolating_the_json_keeps_the_limits(limits):
    """The JSON leaves the accelerations out (`JointTrajectory.to_dict`): the cubics a controller fits to positions
    and velocities keep the limits — on straight motions they are this trajectory's constant-acceleration
    intervals; at corners passed at speed the timing bounds them (they reached 2.3x the limit there). With the
    interval accelerations given, its quintics overshoot the limit."""
    vmax, amax, names = limits
    rng = np.random.default_rng(8)
    curve = dense_curve(rng)  # corners of about a degree, passed at speed
    b = blend(coarse_path(rng, n=4), 0.03)
    for path in (coarse_path(rng, n=2), coarse_path(rng, n=4), curve, b.path):  # straight; stops; at speed; blends
        traj = parameterize(path, vmax, amax, names)
        cubic, quintic = _hermite_peaks(traj)
        assert np.all(cubic <= amax * (1 + 1e-6))
        assert np.any(quintic > 1.2 * amax)  # why the accelerations are not written
        cubic, _ = _hermite_peaks(JointTrajectory.from_dict(traj.to_dict()))
        assert np.all(cubic <= amax * (1 + 1e-3))  # (the JSON's times are whole nanoseconds)


def test_batch_equals_loop(limits):
    vmax, amax, names = limits
    rng = np.random.default_rng(11)
    paths = [dense_curve(rng)[:60], coarse_path(rng, n=4), np.zeros((1, 6)), dense_curve(rng)[:25]]
    T = max(len(p) for p in paths)
    padded = np.full((len(paths), T, 6), np.nan)
    for b, p in enumerate(paths):
        padded[b, : len(p)] = p
    batch = parameterize_batch(padded, np.array([len(p) for p in paths]), vmax, amax, names)
    for p, tb in zip(paths, batch):
        tl = parameterize(p, vmax, amax, names)
        for f in ("positions", "velocities", "accelerations", "time_from_start", "segment"):
            np.testing.assert_allclose(getattr(tb, f), getattr(tl, f), rtol=1e-12, atol=1e-12)
        if len(p) > 1:
            check(tb, p, vmax, amax)


def test_dt_bounds_the_step(ur10):
    vmax, amax = np.asarray(ur10.velocity), np.asarray(ur10.acceleration)
    path = coarse_path(np.random.default_rng(4), n=3)
    coarse = parameterize(path, vmax, amax, ur10.joint_names)
    fine = parameterize(path, vmax, amax, ur10.joint_names, dt=0.01)
    assert np.diff(fine.time_from_start).max() <= 0.01 * (1 + 1e-9)
    check(fine, path, vmax, amax)
    assert abs(fine.duration - coarse.duration) < 0.01 * coarse.duration


def test_single_waypoint_and_duplicates(ur10):
    vmax, amax, names = np.asarray(ur10.velocity), np.asarray(ur10.acceleration), ur10.joint_names
    q = np.array([[0.1, -1.0, 1.0, 0.0, -1.5, 0.0]])
    traj = parameterize(q, vmax, amax, names)
    assert len(traj) == 1 and traj.duration == 0.0 and np.all(traj.velocities == 0)
    np.testing.assert_array_equal(traj.sample(np.array([0.0, 1.0])), np.repeat(q, 2, axis=0))
    assert parameterize(np.repeat(q, 3, axis=0), vmax, amax, names).positions.shape == (1, 6)
    path = np.array([q[0], q[0], q[0] + 0.3, q[0] + 0.3, q[0] + 0.6])  # duplicates are one waypoint
    check(parameterize(path, vmax, amax, names), path, vmax, amax)


def test_bad_inputs(ur10):
    vmax, amax, names = np.asarray(ur10.velocity), np.asarray(ur10.acceleration), ur10.joint_names
    good = np.zeros((3, 6))
    good[1:, 0] = [0.5, 1.0]
    nan = good.copy()
    nan[1, 2] = np.nan
    cases = [
        (dict(path=nan), r"path has a non-finite value at waypoint 1, joint 2: nan"),
        (dict(path=np.zeros((0, 6))), r"path must have shape \(T, dof\) with T >= 1, got shape \(0, 6\)"),
        (dict(path=np.zeros(6)), r"path must have shape \(T, dof\)"),
        (dict(vmax=vmax[:5]), r"vmax must have shape \(dof,\) = \(6,\), got shape \(5,\)"),
        (dict(amax=np.r_[amax[:3], 0.0, amax[4:]]), r"amax must be positive and finite, got amax\[3\] = 0.0"),
        (dict(vmax=-vmax), r"vmax must be positive and finite, got vmax\[0\] = -2.09"),
        (dict(joint_names=names[:5]), r"joint_names must be 6 strings"),
        (dict(segments=[(1, "a")]), r"segments\[0\] must start at waypoint 0, got 1"),
        (dict(segments=[(0, "a"), (3, "b")]), r"segments\[1\] start must be a waypoint index in \[0, 2\], got 3"),
        (dict(segments=[(0, "a"), (2, "b"), (1, "c")]), r"segment starts must be non-decreasing"),
        (dict(dt=0.0), r"dt must be positive and finite"),
    ]
    for over, message in cases:
        kw = dict(path=good, vmax=vmax, amax=amax, joint_names=names) | over
        with pytest.raises(ValueError, match=message):
            parameterize(**kw)
    a = np.zeros((2, 6))
    b = np.ones((2, 6))
    meet = r"pieces\[0\] \('stored'\) and pieces\[1\] \('online'\) do not meet: gap 1 rad"
    with pytest.raises(ValueError, match=meet):
        concatenate_paths([(a, "stored"), (b, "online")])
    b = np.zeros((2, 6))
    b[0, 4] = 2e-6
    with pytest.raises(ValueError, match=r"gap 2e-06 rad at joint 4"):
        concatenate_paths([(a, "stored"), (b, "online")])
    b[0, 4] = 5e-7  # within tolerance
    assert concatenate_paths([(a, "stored"), (b, "online")])[1] == [(0, "stored"), (1, "online")]
    with pytest.raises(ValueError, match=r"lengths must be in \[1, 3\], got lengths\[1\] = 0"):
        parameterize_batch(np.zeros((2, 3, 6)), np.array([3, 0]), vmax, amax, names)
    with pytest.raises(ValueError, match=r"paths\[0\] has a non-finite value at waypoint 1, joint 2"):
        parameterize_batch(nan[None], np.array([3]), vmax, amax, names)
    with pytest.raises(ValueError, match=r"lengths must be integers of shape \(B,\) = \(1,\)"):
        parameterize_batch(good[None], np.array([3.0]), vmax, amax, names)


def test_a_controllers_cubics_stay_next_to_the_checked_chords(limits):
    """Between two points a controller's cubic (positions and velocities of the JSON) leaves the straight chord the
    dense check covered only at corners passed at speed, by less than 2e-4 rad (measured ≤ 1e-4 here, ≤ 8.4e-5 on
    planned UR10 approaches): a fraction of a millimetre at the arm's reach, inside the check's margin."""
    vmax, amax, names = limits
    rng = np.random.default_rng(8)
    u = np.linspace(0.0, 1.0, 11)[None, :, None]
    for path in (coarse_path(rng, n=2), coarse_path(rng, n=4), dense_curve(rng), blend(coarse_path(rng, n=4), 0.03).path):
        tr = parameterize(path, vmax, amax, names)
        q, v, h = tr.positions, tr.velocities, np.diff(tr.time_from_start)[:, None, None]
        q0, q1, v0, v1 = q[:-1, None], q[1:, None], v[:-1, None], v[1:, None]
        H = ((2 * u**3 - 3 * u**2 + 1) * q0 + (u**3 - 2 * u**2 + u) * h * v0 + (-2 * u**3 + 3 * u**2) * q1
             + (u**3 - u**2) * h * v1)
        d = q1 - q0
        f = ((H - q0) * d).sum(-1, keepdims=True) / np.maximum((d * d).sum(-1, keepdims=True), 1e-300)
        off = np.linalg.norm(H - (q0 + np.clip(f, 0.0, 1.0) * d), axis=-1)  # to the chord segment
        assert off.max() < 2e-4
