"""Closed-form inverse kinematics of ortho-parallel arms with a spherical wrist (OPW).

Follows

    M. Brandstötter, A. Angerer, M. Hofbaur, "An analytical solution of the inverse kinematics problem of
    industrial serial manipulators with an ortho-parallel basis and a spherical wrist",
    Proc. Austrian Robotics Workshop 2014, pp. 7-11.

with the joint conventions of ros-industrial ``opw_kinematics`` (J. Meyer) and rs-opw-kinematics /
py-opw-kinematics::

    q_urdf = (q_opw + joint_offsets) * sign_corrections        q_opw = q_urdf * sign_corrections - joint_offsets

(both forms are the same map; checked numerically against py-opw-kinematics with an offset on a
``+1``-signed joint). Numerical changes for float32: ``cos/sin`` of ``q1, q2, q2 + q3`` are formed
algebraically from the geometry instead of via trigonometric functions of angles, and the wrist is solved
as ``q5 = atan2(|(w02, w12)|, w22)``, ``q4 = atan2(w12, w02)``, ``q6`` from the rows of ``Rz(-q4) W`` so the
three wrist angles are consistent with each other also near ``q5 = 0`` (no separate singular branch
needed; at ``q5 = 0`` exactly, ``q4 = 0`` in OPW convention).

Frames
------
The pose passed to :func:`opw_ik` and returned by :func:`opw_fk` is that of the URDF ``flange`` frame
(= ``link_6`` at ``q``; x axis out of the flange along the J6 axis, axes equal to ``base_link`` at
``q = 0``) in ``base_link``. The OPW "tool" frame of the paper (z out of the flange, c4 included) is the
URDF ``tool0`` frame: ``R_tool0 = R_flange @ R_FLANGE_TOOL0`` with
``R_FLANGE_TOOL0 = [[0, 0, 1], [0, -1, 0], [1, 0, 0]]`` (``rpy = (pi, -pi/2, 0)``), same origin. This was
checked for the FANUC M-20iA/20M against the robots.md §2.3 URDF chain.

Branch order (slot ``s`` of the ``8`` axis): ``s = 4 * wrist_flip + 2 * shoulder + elbow``, the slot order of
py-opw-kinematics ``Robot.reach``: shoulder 0 = front (``q1 = atan2(cy, cx) - atan2(b, .)``), 1 = reaching
back; elbow 0 = ``+acos`` root of the raw ``theta3``; wrist_flip 0 = raw ``theta5 >= 0``.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._pytree import pytree_dataclass
from jaxplan.errors import InvalidInput
from jaxplan.ik.common import as_float, assemble, atan2, branch_signs, check_pose, flatten_pose, wrap_pi

__all__ = ["OPWParams", "R_FLANGE_TOOL0", "opw_ik", "opw_fk", "opw_wrist"]

R_FLANGE_TOOL0 = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
"""Rotation of the OPW tool frame (URDF ``tool0``) in the URDF ``flange`` frame."""


@pytree_dataclass
class OPWParams:
    """OPW geometry (metres) and joint conventions. All fields are pytree leaves.

    Names as in Brandstötter et al. 2014 and ros-industrial ``opw_parameters_*.yaml``.
    """

    a1: float | jax.Array
    """J1 axis to J2 axis, horizontal."""
    a2: float | jax.Array
    """J3 to J4 axis offset (negative when the forearm sits above J3, as on FANUC)."""
    b: float | jax.Array
    """Lateral offset (0 for most arms)."""
    c1: float | jax.Array
    """Base to J2 axis height."""
    c2: float | jax.Array
    """Upper-arm length J2 to J3."""
    c3: float | jax.Array
    """Forearm length J3 to the wrist centre."""
    c4: float | jax.Array
    """Wrist centre to flange."""
    offsets: jax.Array
    """(6,) ``joint_offsets`` [rad]."""
    signs: jax.Array
    """(6,) ``joint_sign_corrections`` (+1 or -1)."""


def _tool_rows(R: jax.Array):
    """Entries of ``R_tool = R_flange @ R_FLANGE_TOOL0`` as a 3x3 nested tuple (columns: z_fl, -y_fl, x_fl)."""
    return tuple((R[..., i, 2], -R[..., i, 1], R[..., i, 0]) for i in range(3))


def _wrist(e, c1, s1, c23, s23):
    """Raw OPW wrist angles for the ``theta5 >= 0`` branch (the other is ``(q4 + pi, -q5, q6 - pi)``).

    ``e`` is the tool rotation (nested 3x3), ``(c1, s1)`` and ``(c23, s23)`` cos/sin of ``theta1`` and
    ``theta2 + theta3``. ``W = Ry(theta23)^T Rz(theta1)^T e = Rz(q4) Ry(q5) Rz(q6)``.
    """
    # Q = Rz(-theta1) e (rows 0 and 1), W = Ry(-theta23) Q.
    q0 = [c1 * e[0][j] + s1 * e[1][j] for j in range(3)]
    w1 = [c1 * e[1][j] - s1 * e[0][j] for j in range(3)]
    w0 = [c23 * q0[j] - s23 * e[2][j] for j in range(3)]
    w22 = s23 * q0[2] + c23 * e[2][2]
    n = jnp.sqrt(w0[2] * w0[2] + w1[2] * w1[2])  # sin(q5) >= 0
    q4 = atan2(w1[2], w0[2])
    q5 = atan2(n, w22)
    inv_n = 1.0 / jnp.where(n > 0, n, 1.0)
    c4 = jnp.where(n > 0, w0[2] * inv_n, 1.0)
    s4 = jnp.where(n > 0, w1[2] * inv_n, 0.0)
    # Row 1 of Rz(-q4) W is row 1 of Rz(q6): (s6, c6, 0).
    q6 = atan2(c4 * w1[0] - s4 * w0[0], c4 * w1[1] - s4 * w0[1])
    return q4, q5, q6


def opw_ik(params: OPWParams, R: jax.Array, p: jax.Array) -> tuple[jax.Array, jax.Array]:
    """All eight OPW IK branches.

    Args:
        params: OPW geometry and joint conventions.
        R: ``(*batch, 3, 3)`` orientation of the URDF ``flange`` frame in ``base_link``.
        p: ``(*batch, 3)`` position of the flange in ``base_link``. Batch shapes of ``R`` and ``p`` broadcast.

    Returns:
        ``q`` ``(*batch, 8, 6)`` in URDF joint convention, wrapped to [-pi, pi] (joint limits are not applied;
        invalid branches filled with 0), and ``valid`` ``(*batch, 8)``.
    """
    R, p = as_float(R, p)
    check_pose(R, p)
    R, p, batch = flatten_pose(R, p)
    q, valid = _opw_ik_flat(params, R, p)
    return q.reshape(batch + (8, 6)), valid.reshape(batch + (8,))


@jax.jit
def _opw_ik_flat(params, R: jax.Array, p: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Core of :func:`opw_ik` on a flat batch: ``R (n, 3, 3)``, ``p (n, 3)`` -> ``(n, 8, 6)``, ``(n, 8)``."""
    batch = R.shape[:1]
    dt = R.dtype
    eps = float(jnp.finfo(dt).eps)
    a1, a2, b, C1, C2, C3, C4 = (
        jnp.asarray(v, dt) for v in (params.a1, params.a2, params.b, params.c1, params.c2, params.c3, params.c4)
    )
    offsets = jnp.asarray(params.offsets, dt)
    signs = jnp.asarray(params.signs, dt)

    e = _tool_rows(R)
    # Wrist centre c = p - c4 * z_tool (z_tool = x_flange).
    cx = p[:, 0] - C4 * e[0][2]
    cy = p[:, 1] - C4 * e[1][2]
    cz = p[:, 2] - C4 * e[2][2]

    rho2 = cx * cx + cy * cy
    t2 = rho2 - b * b
    # Reach tests are in length units: ``len_tol`` (16 ulp of the arm length) beyond a limit is accepted and
    # clipped, so an accepted branch is off by at most ``len_tol`` in position.
    len_tol = 16.0 * eps * (jnp.abs(a1) + jnp.abs(C2) + jnp.abs(C3) + jnp.abs(a2) + jnp.abs(b))
    ok1 = t2 >= -2.0 * len_tol * jnp.abs(b)
    T = jnp.sqrt(jnp.maximum(t2, 0.0))  # = n_x1 + a1 of the paper
    degenerate = rho2 <= jnp.finfo(dt).tiny * 1e6
    inv_rho2 = 1.0 / jnp.where(degenerate, 1.0, rho2)
    v = cz - C1
    k2 = a2 * a2 + C3 * C3
    k = jnp.sqrt(k2)
    inv_k = 1.0 / k
    inv_2c2k = 0.5 / (C2 * k)
    up_, dn_ = 2.0 * (C2 + k), 2.0 * jnp.abs(C2 - k)
    up2 = (C2 + k) * (C2 + k)
    dn2 = (C2 - k) * (C2 - k)
    psi3 = atan2(a2, C3)

    # Branch axes (wrist flip, shoulder, elbow) lead, the pose batch is last (see jaxplan.ik.ur.assemble).
    sh = branch_signs(dt, 1)  # (1, 2, 1, 1): front / back
    sg = branch_signs(dt, 2)  # (1, 1, 2, 1): elbow +acos / -acos
    # theta1 = atan2(cy, cx) - atan2(b, T) (front) or atan2(cy, cx) + atan2(b, T) - pi (back).
    c1 = jnp.where(degenerate, sh, (sh * cx * T + cy * b) * inv_rho2)
    s1 = jnp.where(degenerate, 0.0, (sh * cy * T - cx * b) * inv_rho2)
    h = sh * T - a1
    th1 = atan2(s1, c1)
    # Planar 2R in the arm plane: wrist centre at (h, v) from J2 (horizontal, vertical).
    d2 = h * h + v * v
    # cb = cos of the elbow angle (paper: theta3 = +-acos(cb) - psi3). 1 -+ cb are formed from the
    # differences to the reach limits (c2 +- k)^2, which keeps sin(beta) accurate near the boundaries.
    omc = (up2 - d2) * inv_2c2k  # 1 - cb
    opc = (d2 - dn2) * inv_2c2k  # 1 + cb
    ok = ok1 & (omc >= -len_tol * up_ * inv_2c2k) & (opc >= -len_tol * dn_ * inv_2c2k)
    omc = jnp.maximum(omc, 0.0)
    opc = jnp.maximum(opc, 0.0)
    sb = jnp.sqrt(omc * opc)
    cb = jnp.clip(jnp.where(opc < omc, opc - 1.0, 1.0 - omc), -1.0, 1.0)
    acb = atan2(sb, cb)
    th3 = sg * acb - psi3
    # (x, y) = J2 -> wrist centre at theta2 = 0 given theta3; theta2 rotates it onto (h, v). Taking theta2
    # from theta3 (instead of the paper's separate acos) keeps the pair consistent at the reach boundary,
    # where independent roundings would cost ~1e-3 rad in float32.
    x = sg * k * sb
    y = C2 + k * cb
    ns = h * y - v * x
    nc = v * y + h * x
    th2 = atan2(ns, nc)
    nn = ns * ns + nc * nc
    r2 = jax.lax.rsqrt(jnp.maximum(nn, jnp.finfo(dt).tiny))
    s2 = jnp.where(nn > 0, ns * r2, 0.0)
    c2 = jnp.where(nn > 0, nc * r2, 1.0)
    # cos/sin(theta3) = cos/sin(sg * beta - psi3), then theta2 + theta3 by angle addition.
    c3_ = (cb * C3 + sg * sb * a2) * inv_k
    s3_ = (sg * sb * C3 - cb * a2) * inv_k
    c23 = c2 * c3_ - s2 * s3_
    s23 = s2 * c3_ + c2 * s3_
    q4, q5, q6 = _wrist(e, c1, s1, c23, s23)
    # Wrist flip (axis 0): (q4 + pi, -q5, q6 - pi).
    flip = branch_signs(dt, 0)  # (2, 1, 1, 1): [1, -1]
    half = 0.5 * math.pi * (1.0 - flip)  # [0, pi]
    return assemble((th1, th2, th3, q4 + half, flip * q5, q6 - half), ok, batch, offsets, signs)


@jax.jit
def opw_fk(params: OPWParams, q: jax.Array) -> tuple[jax.Array, jax.Array]:
    """Pose of the URDF ``flange`` frame in ``base_link`` for URDF joint angles ``q`` ``(*batch, 6)``.

    Returns ``R`` ``(*batch, 3, 3)`` (flange axes: x out of the flange) and ``p`` ``(*batch, 3)``.
    """
    (q,) = as_float(q)
    if q.shape[-1:] != (6,):
        raise InvalidInput(f"q must have shape (*batch, 6), got {q.shape}")
    dt = q.dtype
    a1, a2, b, C1, C2, C3, C4 = (
        jnp.asarray(v, dt) for v in (params.a1, params.a2, params.b, params.c1, params.c2, params.c3, params.c4)
    )
    t = q * jnp.asarray(params.signs, dt) - jnp.asarray(params.offsets, dt)
    c = [jnp.cos(t[..., i]) for i in range(6)]
    s = [jnp.sin(t[..., i]) for i in range(6)]
    t23 = t[..., 1] + t[..., 2]
    c23, s23 = jnp.cos(t23), jnp.sin(t23)
    # Wrist centre (paper, forward kinematics).
    cx1 = C2 * s[1] + C3 * s23 + a2 * c23 + a1
    cz1 = C2 * c[1] + C3 * c23 - a2 * s23
    cx0 = cx1 * c[0] - b * s[0]
    cy0 = cx1 * s[0] + b * c[0]
    cz0 = cz1 + C1
    # R_0c = Rz(t1) Ry(t23), R_ce = Rz(t4) Ry(t5) Rz(t6).
    R0c = ((c[0] * c23, -s[0], c[0] * s23), (s[0] * c23, c[0], s[0] * s23), (-s23, 0.0, c23))
    c4_, s4_, c5_, s5_, c6_, s6_ = c[3], s[3], c[4], s[4], c[5], s[5]
    Rce = (
        (c4_ * c5_ * c6_ - s4_ * s6_, -c4_ * c5_ * s6_ - s4_ * c6_, c4_ * s5_),
        (s4_ * c5_ * c6_ + c4_ * s6_, -s4_ * c5_ * s6_ + c4_ * c6_, s4_ * s5_),
        (-s5_ * c6_, s5_ * s6_, c5_),
    )
    Rt = [[sum(R0c[i][k] * Rce[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    px = cx0 + C4 * Rt[0][2]
    py = cy0 + C4 * Rt[1][2]
    pz = cz0 + C4 * Rt[2][2]
    # Flange = tool @ R_FLANGE_TOOL0^T: columns (x_fl, y_fl, z_fl) = (z_t, -y_t, x_t).
    shape = q.shape[:-1]
    rows = [[Rt[i][2], -Rt[i][1], Rt[i][0]] for i in range(3)]
    Rf = jnp.stack([jnp.stack([jnp.broadcast_to(x, shape) for x in row], -1) for row in rows], -2)
    return Rf, jnp.stack([px, py, pz], -1)


@jax.jit
def opw_wrist(params: OPWParams, q123: jax.Array, R: jax.Array) -> tuple[jax.Array, jax.Array]:
    """The two spherical-wrist solutions for given arm joints and a desired flange orientation.

    Args:
        params: OPW geometry and joint conventions.
        q123: ``(*batch, 3)`` URDF joints 1-3.
        R: ``(*batch, 3, 3)`` desired ``flange`` orientation in ``base_link``. Batch shapes broadcast.

    Returns:
        ``q456`` ``(*batch, 2, 3)`` URDF joints 4-6 wrapped to [-pi, pi] (slot 0: raw ``theta5 >= 0``, slot 1:
        flipped), and ``valid`` ``(*batch, 2)`` (every orientation is reachable by a spherical wrist, so this
        is False only for non-finite input; joint limits are not applied).
        The flange *position* follows from ``q123`` and the orientation (``opw_fk``).
    """
    q123, R = as_float(q123, R)
    if q123.shape[-1:] != (3,):
        raise InvalidInput(f"q123 must have shape (*batch, 3), got {q123.shape}")
    if R.shape[-2:] != (3, 3):
        raise InvalidInput(f"R must have shape (*batch, 3, 3), got {R.shape}")
    dt = R.dtype
    offsets = jnp.asarray(params.offsets, dt)
    signs = jnp.asarray(params.signs, dt)
    t = q123 * signs[:3] - offsets[:3]
    c1, s1 = jnp.cos(t[..., 0]), jnp.sin(t[..., 0])
    t23 = t[..., 1] + t[..., 2]
    c23, s23 = jnp.cos(t23), jnp.sin(t23)
    q4, q5, q6 = _wrist(_tool_rows(R), c1, s1, c23, s23)
    w = jnp.stack(
        [
            jnp.stack(jnp.broadcast_arrays(q4, q5, q6), -1),
            jnp.stack(jnp.broadcast_arrays(q4 + math.pi, -q5, q6 - math.pi), -1),
        ],
        -2,
    )
    w = wrap_pi((w + offsets[3:]) * signs[3:])
    finite = jnp.all(jnp.isfinite(w), axis=-1)
    w = jnp.where(finite[..., None], w, 0.0)
    return w, finite
