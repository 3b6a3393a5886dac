"""Closed-form inverse kinematics of the Universal Robots family (UR3/5/10, CB3 and e-Series).

The UR arms have three parallel axes (shoulder lift, elbow, wrist 1) and a non-spherical wrist, which
gives up to eight solutions in closed form. The derivation follows

    K. P. Hawkins, "Analytic Inverse Kinematics for the Universal Robots UR-5/UR-10 Arms",
    Georgia Institute of Technology, technical report, 2013. https://hdl.handle.net/1853/50782

with two numerical changes for float32: ``q5`` is taken from ``atan2(|s5|, c5)`` with
``|s5| = |(x6 · z1, y6 · z1)|`` instead of ``acos(c5)``, and ``cos/sin`` of ``q1`` and ``q6`` are
formed algebraically from the pose instead of evaluating trigonometric functions of angles.

Conventions
-----------
The pose is that of the standard UR DH frame 6 in DH frame 0 (``A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``,
``alpha = (pi/2, 0, 0, pi/2, -pi/2, 0)``). In the modern ros-industrial URDF (robots.md §1.3, "variant A")
the link frames *are* the DH frames: DH frame 0 = ``base_link_inertia`` (``base_link`` rotated by pi about
z) and DH frame 6 = ``wrist_3_link``, and ``q_urdf == q_dh`` with no offsets or sign changes
(checked in ``tests/test_ik_solvers.py`` against a numpy implementation of the URDF chain).

Branch order (slot ``s`` of the ``8`` axis): ``s = 4 * shoulder + 2 * wrist + elbow`` with
shoulder 0/1 the two roots of ``q1``, wrist 0 ``q5 >= 0`` / wrist 1 ``q5 <= 0``, elbow 0 ``q3 >= 0`` /
elbow 1 ``q3 <= 0``.

At the wrist singularity (``|sin q5| < 1e-5`` in float32, ``1e-10`` in float64) the UR arm has a self-motion:
``q6`` is free, but it moves the wrist-1 origin on a circle of radius ``d5``, so ``q6 = 0`` may be out of
reach. There ``q6`` is chosen such that ``z4`` is radial in the arm plane, pointing the wrist-1 origin towards
the middle of the reachable annulus; ``q2, q3, q4`` follow from it and the branch stays valid (orientation
error ``O(|sin q5|)``). Both wrist branches then coincide up to the sign of ``q5``. Elsewhere ``q2, q3, q4``
are always computed from the returned ``q6``, so the solution is consistent even close to the singularity.

Numerics and speed (shared with :mod:`jaxplan.ik.opw`)
-------------------------------------------------------
* A branch is valid if its 2R sub-problem is reachable to within ``len_tol = 16 ulp * arm length``
  (~2e-6 m in float32); the cosine is then clipped, so every valid branch reproduces the pose to
  about that distance. ``1 -+ cos`` are formed from the squared distances to the reach limits, which keeps
  the elbow angle accurate near the stretched and folded arm.
* The eight branches are three leading broadcast axes of size 2 (``(2, 2, 2, n)``) over the flattened pose
  batch, so the graph holds each formula once (2.5x faster compiles than an unrolled Python loop) and
  XLA vectorises along the poses.
* ``atan2`` is a polynomial (:func:`atan2`) in float32 because XLA:CPU calls scalar libm for it.
* ~2 M poses/s (all 8 branches) on the 2-core dev CPU; see ``scripts/_ik_scratch/bench_ik.py``.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from jaxplan._pytree import pytree_dataclass
from jaxplan.errors import InvalidInput
from jaxplan.ik.common import as_float, assemble, atan2, branch_signs, check_pose, flatten_pose

__all__ = ["URParams", "ur_fk_dh", "ur_ik"]


@pytree_dataclass
class URParams:
    """Standard UR DH lengths in metres (``a1 = a4 = a5 = a6 = d2 = d3 = 0``). All fields are pytree leaves."""

    d1: float | jax.Array
    """Base to shoulder-lift axis height."""
    a2: float | jax.Array
    """Upper-arm length (negative in UR's convention, e.g. -0.612 for the UR10)."""
    a3: float | jax.Array
    """Forearm length (negative, e.g. -0.5723 for the UR10)."""
    d4: float | jax.Array
    """Shoulder offset along the parallel axes (wrist 1 frame)."""
    d5: float | jax.Array
    """Wrist 1 to wrist 2 distance."""
    d6: float | jax.Array
    """Wrist 2 to flange distance."""


def ur_ik(params: URParams, R: jax.Array, p: jax.Array) -> tuple[jax.Array, jax.Array]:
    """All eight closed-form IK branches of a UR arm.

    Args:
        params: DH lengths.
        R: ``(*batch, 3, 3)`` orientation of DH frame 6 (``wrist_3_link``) in DH frame 0 (``base_link_inertia``).
        p: ``(*batch, 3)`` position of the same frame. The batch shapes of ``R`` and ``p`` broadcast.

    Returns:
        ``q``: ``(*batch, 8, 6)`` joint angles wrapped to [-pi, pi] (URDF == DH convention), branch order in the
        module docstring; invalid branches are filled with 0.
        ``valid``: ``(*batch, 8)`` bool; False where the pose is out of reach for that branch.
    """
    R, p = as_float(R, p)
    check_pose(R, p)
    R, p, batch = flatten_pose(R, p)
    q, valid = _ur_ik_flat(params, R, p)
    return q.reshape(batch + (8, 6)), valid.reshape(batch + (8,))


@jax.jit
def _ur_ik_flat(params, R: jax.Array, p: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Core of :func:`ur_ik` on a flat batch: ``R (n, 3, 3)``, ``p (n, 3)`` -> ``(n, 8, 6)``, ``(n, 8)``."""
    batch = R.shape[:1]
    dt = R.dtype
    eps = float(jnp.finfo(dt).eps)
    d1, a2, a3, d4, d5, d6 = (
        jnp.asarray(v, dt) for v in (params.d1, params.a2, params.a3, params.d4, params.d5, params.d6)
    )

    # Per-pose scalars are (n,) arrays; the branch sign arrays of shape (2, 1, 1, 1), (1, 2, 1, 1), (1, 1, 2, 1)
    # (shoulder, wrist, elbow) broadcast every formula over the 8 branches at once.
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (R[:, i, j] for i in range(3) for j in range(3))
    px, py, pz = (p[:, i] for i in range(3))

    # Frame 5 origin: p05 = p - d6 z6.
    p5x, p5y, p5z = px - d6 * r02, py - d6 * r12, pz - d6 * r22

    # q1 from p05 . z1 = d4 with z1 = (s1, -c1, 0): two roots (Hawkins eq. for theta1).
    rho2 = p5x * p5x + p5y * p5y
    t2 = rho2 - d4 * d4
    # Reach tests are in length units: ``len_tol`` (16 ulp of the arm length) beyond a limit is accepted and
    # clipped, so an accepted branch is off by at most ``len_tol`` in position.
    len_tol = 16.0 * eps * (jnp.abs(a2) + jnp.abs(a3) + jnp.abs(d4))
    ok1 = t2 >= -2.0 * len_tol * d4
    T = jnp.sqrt(jnp.maximum(t2, 0.0))
    degenerate = rho2 <= jnp.finfo(dt).tiny * 1e6
    inv_rho2 = 1.0 / jnp.where(degenerate, 1.0, rho2)

    sing_tol = 1e-5 if dt == jnp.float32 else 1e-10
    r_mid = jnp.maximum(jnp.abs(a2), jnp.abs(a3))  # middle of the 2R annulus [|a2 - a3|, |a2 + a3|]
    inv_2a2a3 = 0.5 / (a2 * a3)
    up_, dn_ = 2.0 * jnp.abs(a2 + a3), 2.0 * jnp.abs(a2 - a3)
    up2 = (a2 + a3) * (a2 + a3)
    dn2 = (a2 - a3) * (a2 - a3)

    sh = branch_signs(dt, 0)  # (2, 1, 1, 1): the two roots of q1
    c1 = jnp.where(degenerate, 1.0, (sh * p5x * T - p5y * d4) * inv_rho2)
    s1 = jnp.where(degenerate, 0.0, (sh * p5y * T + p5x * d4) * inv_rho2)
    q1 = atan2(s1, c1)

    # z1 in frame 6 is (c6 s5, -s6 s5, c5): A = x6 . z1, B = y6 . z1, c5 = z6 . z1.
    A = r00 * s1 - r10 * c1
    B = r01 * s1 - r11 * c1
    c5 = r02 * s1 - r12 * c1
    n5 = jnp.sqrt(A * A + B * B)  # |s5|
    q5p = atan2(n5, c5)
    # Wrist singularity (s5 ~ 0): the orientation no longer fixes q6, but q6 moves the wrist-1 origin
    # on a circle of radius d5, so an arbitrary q6 (e.g. 0, or the rounding noise in A, B) can leave the
    # 2R sub-problem out of reach. Choose q6 so that z4 is radial in the arm plane (towards the middle
    # of the reachable annulus); the orientation error of that choice is O(s5) < sing_tol.
    sing = n5 <= sing_tol
    X5 = c1 * p5x + s1 * p5y
    Y5 = p5z - d1
    rr2 = X5 * X5 + Y5 * Y5
    inv_rr = jax.lax.rsqrt(jnp.where(rr2 > 0, rr2, 1.0))
    ux = jnp.where(rr2 > 0, X5 * inv_rr, 1.0)
    uy = jnp.where(rr2 > 0, Y5 * inv_rr, 0.0)
    inward = jnp.where(rr2 > r_mid * r_mid, 1.0, -1.0)
    zsx, zsy, zsz = inward * ux * c1, inward * ux * s1, inward * uy  # chosen z4
    s6s = -(zsx * r00 + zsy * r10 + zsz * r20)  # z4 = -s6 x6 - c6 y6
    c6s = -(zsx * r01 + zsy * r11 + zsz * r21)
    inv_s = jax.lax.rsqrt(jnp.maximum(s6s * s6s + c6s * c6s, jnp.finfo(dt).tiny))
    s6s, c6s = s6s * inv_s, c6s * inv_s
    inv_n5 = 1.0 / jnp.where(sing, 1.0, n5)
    c6r = A * inv_n5
    s6r = -B * inv_n5

    wr = branch_signs(dt, 1)  # (1, 2, 1, 1): q5 >= 0 / q5 <= 0
    # The q5 <= 0 branch negates s5, c6, s6 (away from the singularity).
    q5 = wr * q5p
    c6 = jnp.where(sing, c6s, wr * c6r)
    s6 = jnp.where(sing, s6s, wr * s6r)
    q6 = atan2(s6, c6)
    # x4 = c5 c6 x6 - c5 s6 y6 - s5 z6,   z4 = -s6 x6 - c6 y6  (frame 0)
    s5 = wr * n5
    x4x = c5 * (c6 * r00 - s6 * r01) - s5 * r02
    x4y = c5 * (c6 * r10 - s6 * r11) - s5 * r12
    x4z = c5 * (c6 * r20 - s6 * r21) - s5 * r22
    z4x = -s6 * r00 - c6 * r01
    z4y = -s6 * r10 - c6 * r11
    z4z = -s6 * r20 - c6 * r21
    # q2 + q3 + q4 from x4 . (x1, y1), x1 = (c1, s1, 0), y1 = (0, 0, 1).
    q234 = atan2(x4z, c1 * x4x + s1 * x4y)
    # Frame 4 origin p04 = p05 - d5 z4, in frame 1 (planar 2R problem for q2, q3).
    qx = p5x - d5 * z4x
    qy = p5y - d5 * z4y
    qz = p5z - d5 * z4z
    X = c1 * qx + s1 * qy
    Y = qz - d1
    # c3 = (X^2 + Y^2 - a2^2 - a3^2) / (2 a2 a3); 1 -+ c3 from the distances to the reach limits
    # (a2 +- a3)^2 keep s3 accurate near the stretched / folded arm.
    r2 = X * X + Y * Y
    omc = (up2 - r2) * inv_2a2a3  # 1 - c3
    opc = (r2 - dn2) * inv_2a2a3  # 1 + c3
    ok3 = (omc >= -len_tol * up_ * inv_2a2a3) & (opc >= -len_tol * dn_ * inv_2a2a3)
    omc = jnp.maximum(omc, 0.0)
    opc = jnp.maximum(opc, 0.0)
    s3p = jnp.sqrt(omc * opc)
    c3 = jnp.clip(jnp.where(opc < omc, opc - 1.0, 1.0 - omc), -1.0, 1.0)
    q3p = atan2(s3p, c3)
    ok = ok1 & ok3
    el = branch_signs(dt, 2)  # (1, 1, 2, 1): q3 >= 0 / q3 <= 0
    s3 = el * s3p
    q3 = el * q3p
    # q2 = atan2(Y, X) - atan2(a3 s3, a2 + a3 c3), as one atan2.
    u = a2 + a3 * c3
    w = a3 * s3
    q2 = atan2(Y * u - X * w, X * u + Y * w)
    q4 = q234 - q2 - q3

    return assemble((q1, q2, q3, q4, q5, q6), ok, batch)


def _dh(q: jax.Array, d: jax.Array, a: jax.Array, ca: float, sa: float):
    """``Rz(q) Tz(d) Tx(a) Rx(alpha)`` as (R rows, p) with ``ca = cos(alpha)``, ``sa = sin(alpha)``."""
    c, s = jnp.cos(q), jnp.sin(q)
    R = ((c, -s * ca, s * sa), (s, c * ca, -c * sa), (0.0, sa, ca))
    p = (a * c, a * s, d)
    return R, p


def _mul(Ta, Tb):
    Ra, pa = Ta
    Rb, pb = Tb
    R = tuple(tuple(sum(Ra[i][k] * Rb[k][j] for k in range(3)) for j in range(3)) for i in range(3))
    p = tuple(sum(Ra[i][k] * pb[k] for k in range(3)) + pa[i] for i in range(3))
    return R, p


@jax.jit
def ur_fk_dh(params: URParams, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Reference FK: pose of DH frame 6 in DH frame 0 for ``q`` of shape ``(*batch, 6)``.

    Returns ``R`` ``(*batch, 3, 3)`` and ``p`` ``(*batch, 3)``.
    """
    (q,) = as_float(q)
    if q.shape[-1:] != (6,):
        raise InvalidInput(f"q must have shape (*batch, 6), got {q.shape}")
    dt = q.dtype
    z = jnp.zeros((), dt)
    ds = (params.d1, z, z, params.d4, params.d5, params.d6)
    as_ = (z, params.a2, params.a3, z, z, z)
    alphas = ((0.0, 1.0), (1.0, 0.0), (1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (1.0, 0.0))  # (cos, sin)
    T = None
    for i in range(6):
        Ti = _dh(q[..., i], jnp.asarray(ds[i], dt), jnp.asarray(as_[i], dt), *alphas[i])
        T = Ti if T is None else _mul(T, Ti)
    R, p = T
    shape = q.shape[:-1]
    R = jnp.stack(
        [jnp.stack([jnp.broadcast_to(jnp.asarray(R[i][j], dt), shape) for j in range(3)], -1) for i in range(3)], -2
    )
    p = jnp.stack([jnp.broadcast_to(jnp.asarray(p[i], dt), shape) for i in range(3)], -1)
    return R, p
