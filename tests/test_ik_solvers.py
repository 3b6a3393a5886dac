"""Closed-form IK (UR, OPW): FK(IK(pose)) == pose, recovery of the sampled q, conventions against plain-numpy
URDF chains (robots.md §1.3, §2.3), shapes, jit, NaN-safety, and py-opw-kinematics as an independent reference."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxplan
from jaxplan.ik.common import atan2
from jaxplan.ik.opw import R_FLANGE_TOOL0, opw_fk, opw_ik, opw_wrist
from jaxplan.ik.ur import ur_fk_dh, ur_ik

N = 10_000
# The parameters of the shipped robot files (robots/*/robot.toml [ik]), not a second copy of them.
UR = jaxplan.load_robot("ur10").ik_params
FANUC = jaxplan.load_robot("fanuc_m20ia20m").ik_params


# ---------------------------------------------------------------- plain-numpy URDF chains (float64)


def _rpy(r, p, y):
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    Rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _axis_angle(axis, q):
    """(*batch, 3, 3) rotation about a unit axis (Rodrigues)."""
    a = np.asarray(axis, float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    s, c = np.sin(q)[..., None, None], np.cos(q)[..., None, None]
    return np.eye(3) + s * K + (1 - c) * (K @ K)


def _chain_fk(chain, q):
    """Compose ``origin(xyz, rpy) @ rot(axis, q_i)`` over a URDF joint list; q (n, 6) -> R (n,3,3), p (n,3)."""
    n = q.shape[0]
    R = np.broadcast_to(np.eye(3), (n, 3, 3)).copy()
    p = np.zeros((n, 3))
    for i, (xyz, rpy, axis) in enumerate(chain):
        p = p + R @ np.asarray(xyz, float)
        R = R @ _rpy(*rpy) @ _axis_angle(axis, q[:, i])
    return R, p


# robots.md §1.3 (variant A), from base_link_inertia to wrist_3_link.
UR10_URDF_A = [
    ((0, 0, 0.1273), (0, 0, 0), (0, 0, 1)),
    ((0, 0, 0), (1.570796327, 0, 0), (0, 0, 1)),
    ((-0.612, 0, 0), (0, 0, 0), (0, 0, 1)),
    ((-0.5723, 0, 0.163941), (0, 0, 0), (0, 0, 1)),
    ((0, -0.1157, -2.37e-11), (1.570796327, 0, 0), (0, 0, 1)),
    ((0, 0.0922, -1.89e-11), (1.570796326589793, math.pi, math.pi), (0, 0, 1)),
]
# robots.md §2.3, from base_link to link_6 (= flange).
FANUC_URDF = [
    ((0, 0, 0.525), (0, 0, 0), (0, 0, 1)),
    ((0.150, 0, 0), (0, 0, 0), (0, 1, 0)),
    ((0, 0, 0.790), (0, 0, 0), (0, -1, 0)),
    ((0, 0, 0.150), (0, 0, 0), (-1, 0, 0)),
    ((0.860, 0, 0), (0, 0, 0), (0, -1, 0)),
    ((0.100, 0, 0), (0, 0, 0), (-1, 0, 0)),
]


def _rot_err(Ra, Rb):
    """Geodesic angle between rotations (float64, accurate near 0)."""
    M = np.einsum("...ji,...jk->...ik", np.asarray(Ra, np.float64), np.asarray(Rb, np.float64))
    w = np.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    return np.arctan2(0.5 * np.linalg.norm(w, axis=-1), 0.5 * (np.trace(M, axis1=-2, axis2=-1) - 1.0))


def _angle_diff(a, b):
    return np.abs((np.asarray(a, np.float64) - np.asarray(b, np.float64) + np.pi) % (2 * np.pi) - np.pi)


SOLVERS = {
    "ur": (UR, ur_fk_dh, ur_ik),
    "opw": (FANUC, opw_fk, opw_ik),
}


# ---------------------------------------------------------------- conventions


def test_ur_dh_fk_equals_urdf_variant_a():
    """DH frame 0/6 == base_link_inertia / wrist_3_link, and q_urdf == q_dh (no offsets, no signs)."""
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (N, 6))
    R_ref, p_ref = _chain_fk(UR10_URDF_A, q)
    with jax.enable_x64(True):
        R, p = ur_fk_dh(UR, jnp.asarray(q))
    np.testing.assert_allclose(np.asarray(p), p_ref, atol=1e-9)
    np.testing.assert_allclose(np.asarray(R), R_ref, atol=1e-9)


def test_opw_fk_equals_urdf_flange():
    """opw_fk is the pose of link_6/flange in base_link in URDF joint terms; tool0 is the OPW tool frame."""
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, (N, 6))
    R_ref, p_ref = _chain_fk(FANUC_URDF, q)
    with jax.enable_x64(True):
        R, p = opw_fk(FANUC, jnp.asarray(q))
    np.testing.assert_allclose(np.asarray(p), p_ref, atol=1e-9)
    np.testing.assert_allclose(np.asarray(R), R_ref, atol=1e-9)
    np.testing.assert_allclose(R_FLANGE_TOOL0, _rpy(math.pi, -math.pi / 2, 0), atol=1e-12)
    # At q = 0: flange at (1.110, 0, 1.465) with base_link axes (robots.md §2.3).
    R0, p0 = opw_fk(FANUC, np.zeros(6))
    np.testing.assert_allclose(np.asarray(p0), [1.110, 0.0, 1.465], atol=1e-6)
    np.testing.assert_allclose(np.asarray(R0), np.eye(3), atol=1e-6)


def test_fast_atan2_accuracy():
    rng = np.random.default_rng(2)
    y = rng.normal(size=100_000).astype(np.float32)
    x = rng.normal(size=100_000).astype(np.float32)
    y[:8] = [0, 0, 0, 1, -1, 1, -1, 0]
    x[:8] = [0, 1, -1, 0, 0, 1, -1, 2]
    got = np.asarray(jax.jit(atan2)(y, x))
    ref = np.arctan2(y.astype(np.float64), x.astype(np.float64))
    assert _angle_diff(got, ref).max() < 3e-7
    assert np.all(np.abs(got) <= np.float32(np.pi))


# ---------------------------------------------------------------- round trips (float32)


@pytest.fixture(scope="module", params=list(SOLVERS))
def roundtrip(request):
    params, fk, ik = SOLVERS[request.param]
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (N, 6)).astype(np.float32)
    R, p = fk(params, q)
    qs, valid = ik(params, R, p)
    return request.param, params, fk, q, R, p, qs, valid


def test_roundtrip_every_valid_branch(roundtrip):
    _, params, fk, q, R, p, qs, valid = roundtrip
    assert qs.shape == (N, 8, 6) and valid.shape == (N, 8)
    assert qs.dtype == jnp.float32 and valid.dtype == jnp.bool_
    assert np.isfinite(np.asarray(qs)).all()
    assert np.all(np.abs(np.asarray(qs)) <= np.float32(np.pi))
    R2, p2 = fk(params, qs)
    v = np.asarray(valid)
    pe = np.linalg.norm(np.asarray(p2, np.float64) - np.asarray(p, np.float64)[:, None], axis=-1)
    re = _rot_err(R2, np.asarray(R)[:, None])
    assert pe[v].max() < 1e-4
    assert re[v].max() < 1e-3
    assert v.any(-1).all()  # every sampled pose is reachable by at least its own branch


def test_roundtrip_recovers_sampled_q(roundtrip):
    _, _, _, q, _, _, qs, valid = roundtrip
    match = (_angle_diff(qs, q[:, None]).max(-1) < 1e-3) & np.asarray(valid)
    assert match.any(-1).mean() >= 0.999


def test_wrist_singularity_is_valid():
    """q5 = 0 exactly: still a valid, exact solution (the q4/q6 split is arbitrary)."""
    rng = np.random.default_rng(4)
    for params, fk, ik in SOLVERS.values():
        q = rng.uniform(-np.pi, np.pi, (N, 6)).astype(np.float32)
        q[:, 4] = 0.0  # UR: q5 = 0; FANUC: raw OPW theta5 = -q5 = 0
        R, p = fk(params, q)
        qs, valid = ik(params, R, p)
        v = np.asarray(valid)
        assert v.any(-1).all()
        R2, p2 = fk(params, qs)
        assert np.linalg.norm(np.asarray(p2) - np.asarray(p)[:, None], axis=-1)[v].max() < 1e-4
        assert _rot_err(R2, np.asarray(R)[:, None])[v].max() < 1e-3


# ---------------------------------------------------------------- unreachable, NaN-safety, shapes, jit


@pytest.mark.parametrize("name", list(SOLVERS))
def test_unreachable_is_invalid_and_finite(name):
    params, fk, ik = SOLVERS[name]
    rng = np.random.default_rng(5)
    R, _ = fk(params, rng.uniform(-np.pi, np.pi, (N, 6)).astype(np.float32))
    far = rng.normal(size=(N, 3)).astype(np.float32)
    far = 5.0 * far / np.linalg.norm(far, axis=-1, keepdims=True)
    qs, valid = ik(params, R, far)
    assert not np.asarray(valid).any()
    assert np.isfinite(np.asarray(qs)).all() and not np.asarray(qs).any()
    # Degenerate inputs: wrist centre on the J1 axis, at the origin, and at J2.
    R_d = np.broadcast_to(np.eye(3, dtype=np.float32), (5, 3, 3))
    p_d = np.array([[0, 0, 0], [0, 0, 1.0], [0, 0, 0.5], [0, 0, 0.1273], [0.15, 0, 0.525]], np.float32)
    qs, valid = ik(params, R_d, p_d)
    assert np.isfinite(np.asarray(qs)).all()


@pytest.mark.parametrize("name", list(SOLVERS))
def test_batch_shapes_and_broadcast(name):
    params, fk, ik = SOLVERS[name]
    rng = np.random.default_rng(6)
    q = rng.uniform(-np.pi, np.pi, (3, 4, 6)).astype(np.float32)
    R, p = fk(params, q)
    ik_j = ik
    full_q, full_v = ik_j(params, R, p)
    assert full_q.shape == (3, 4, 8, 6) and full_v.shape == (3, 4, 8)
    q0, v0 = ik_j(params, R[1, 2], p[1, 2])
    assert q0.shape == (8, 6) and v0.shape == (8,)
    np.testing.assert_allclose(np.asarray(q0), np.asarray(full_q[1, 2]), atol=1e-6)
    idx = np.array([0, 1, 2, 3, 0])
    q5, v5 = ik_j(params, R[0][idx], p[0][idx])
    assert q5.shape == (5, 8, 6) and v5.shape == (5, 8)
    # One orientation for a (3, 4) grid of positions: R (3, 3) broadcasts against p (3, 4, 3).
    qb, vb = ik_j(params, R[0, 0], p)
    assert qb.shape == (3, 4, 8, 6) and vb.shape == (3, 4, 8)
    qr, vr = ik_j(params, np.broadcast_to(np.asarray(R[0, 0]), (3, 4, 3, 3)), p)
    np.testing.assert_array_equal(np.asarray(vb), np.asarray(vr))
    np.testing.assert_allclose(np.asarray(qb), np.asarray(qr), atol=1e-6)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_params_are_traced_not_static(name):
    """A new robot of the same structure does not recompile (params are pytree leaves)."""
    params, fk, ik = SOLVERS[name]
    traces = []

    def counted(pr, R, p):
        traces.append(1)
        return ik(pr, R, p)

    f = jax.jit(counted)
    R, p = fk(params, np.zeros((5, 6), np.float32))
    f(params, R, p)
    other = jax.tree_util.tree_map(lambda x: x * 1.01, params)
    f(other, R, p)
    assert len(traces) == 1
    assert len(jax.tree_util.tree_leaves(params)) == (6 if name == "ur" else 9)


@pytest.mark.parametrize("name", list(SOLVERS))
def test_float64(name):
    params, fk, ik = SOLVERS[name]
    with jax.enable_x64(True):
        q = np.random.default_rng(7).uniform(-np.pi, np.pi, (N, 6))
        R, p = fk(params, jnp.asarray(q))
        qs, valid = ik(params, R, p)
        assert qs.dtype == jnp.float64
        R2, p2 = fk(params, qs)
        v = np.asarray(valid)
        assert np.linalg.norm(np.asarray(p2) - np.asarray(p)[:, None], axis=-1)[v].max() < 1e-10
        assert _rot_err(R2, np.asarray(R)[:, None])[v].max() < 1e-9
        match = (_angle_diff(qs, q[:, None]).max(-1) < 1e-8) & v
        assert match.any(-1).mean() >= 0.99


def test_bad_shapes_raise():
    with pytest.raises(ValueError, match=r"R must have shape \(\*batch, 3, 3\), got \(3, 4\)"):
        ur_ik(UR, np.zeros((3, 4)), np.zeros(3))
    with pytest.raises(ValueError, match=r"p must have shape \(\*batch, 3\), got \(2,\)"):
        opw_ik(FANUC, np.eye(3), np.zeros(2))


# ---------------------------------------------------------------- OPW wrist-only


def test_opw_wrist_reproduces_orientation():
    rng = np.random.default_rng(8)
    q = rng.uniform(-np.pi, np.pi, (N, 6)).astype(np.float32)
    R, _ = opw_fk(FANUC, q)
    w, valid = opw_wrist(FANUC, q[:, :3], R)
    assert w.shape == (N, 2, 3) and valid.shape == (N, 2) and np.asarray(valid).all()
    q_full = np.concatenate([np.broadcast_to(q[:, None, :3], (N, 2, 3)), np.asarray(w)], -1)
    R2, _ = opw_fk(FANUC, q_full)
    assert _rot_err(R2, np.asarray(R)[:, None]).max() < 1e-3
    assert ((_angle_diff(w, q[:, None, 3:]).max(-1) < 1e-3).any(-1)).mean() >= 0.999
    # Tool pointing straight down (the pick use case), q123 broadcast against one orientation.
    R_down = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]], np.float32)  # flange x = -z_world
    w, _ = opw_wrist(FANUC, q[:5, :3], R_down)
    q_full = np.concatenate([np.broadcast_to(q[:5, None, :3], (5, 2, 3)), np.asarray(w)], -1)
    R2, _ = opw_fk(FANUC, q_full)
    assert _rot_err(R2, R_down).max() < 1e-3


def test_opw_wrist_matches_full_ik():
    rng = np.random.default_rng(9)
    q = rng.uniform(-np.pi, np.pi, (N, 6)).astype(np.float32)
    R, p = opw_fk(FANUC, q)
    qs, valid = opw_ik(FANUC, R, p)
    w, _ = opw_wrist(FANUC, np.asarray(qs)[:, 0, :3], R)
    v = np.asarray(valid)[:, 0]
    np.testing.assert_allclose(_angle_diff(w[:, 0], qs[:, 0, 3:])[v], 0.0, atol=2e-3)
    np.testing.assert_allclose(_angle_diff(w[:, 1], qs[:, 4, 3:])[v], 0.0, atol=2e-3)


# ---------------------------------------------------------------- py-opw-kinematics reference


def test_opw_matches_py_opw_kinematics():
    po = pytest.importorskip("py_opw_kinematics")
    from scipy.spatial.transform import RigidTransform

    model = po.KinematicModel(
        a1=0.15, a2=-0.15, b=0.0, c1=0.525, c2=0.79, c3=0.86, c4=0.10,
        offsets=tuple(float(x) for x in FANUC.offsets),
        flip_axes=tuple(bool(s < 0) for s in FANUC.signs),
    )  # fmt: skip
    robot = po.Robot(model, degrees=False)
    q = np.random.default_rng(10).uniform(-np.pi, np.pi, (N, 6))
    R, p = opw_fk(FANUC, q.astype(np.float32))
    T = np.zeros((N, 4, 4))
    T[:, :3, :3] = np.asarray(R, np.float64) @ R_FLANGE_TOOL0  # py-opw poses are of the OPW tool (= tool0)
    T[:, :3, 3] = np.asarray(p, np.float64)
    T[:, 3, 3] = 1.0
    ref = robot.reach(RigidTransform.from_matrix(T)).joints  # (N, 8, 6), NaN rows = no branch
    ref_valid = ~np.isnan(ref).any(-1)
    qs, valid = opw_ik(FANUC, R, p)
    v = np.asarray(valid)
    assert (v == ref_valid).mean() >= 0.999  # disagreements only at the reach boundary
    both = v & ref_valid
    same = _angle_diff(qs, np.nan_to_num(ref)).max(-1) < 1e-3
    assert same[both].mean() >= 0.999  # same slots, same solutions
