"""Damped-least-squares IK for any serial URDF chain (the fallback when no closed form is known).

Levenberg–Marquardt style steps ``Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e`` with the geometric Jacobian from the
batched SoA kinematics, a step-size cap and joint-limit clamping, for a fixed number of iterations so the
whole batch runs as one compiled loop (Buss 2004, "Introduction to inverse kinematics with Jacobian
transpose, pseudoinverse and damped least squares methods").
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp

from jaxplan.kinematics import jacobian_soa
from jaxplan.robot import Robot


def rotation_error(R_target: jax.Array, R: jax.Array) -> jax.Array:
    """Axis-angle vector ``log(R_target Rᵀ)`` in the world, ``(*B, 3)``; NaN-free near 0 and π."""
    E = R_target @ jnp.swapaxes(R, -1, -2)
    v = jnp.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]], -1)
    cos = jnp.clip((jnp.trace(E, axis1=-2, axis2=-1) - 1.0) * 0.5, -1.0, 1.0)
    ang = jnp.arccos(cos)
    s = jnp.linalg.norm(v, axis=-1) * 0.5
    scale = jnp.where(s > 1e-6, ang / jnp.maximum(2.0 * s, 1e-12), 0.5)
    # Near π the antisymmetric part vanishes: take the axis from the symmetric part instead.
    diag = jnp.stack([E[..., 0, 0], E[..., 1, 1], E[..., 2, 2]], -1)
    axis_pi = jnp.sqrt(jnp.clip((diag + 1.0) * 0.5, 0.0, 1.0))
    near_pi = (cos < -0.999) & (s < 1e-3)
    return jnp.where(near_pi[..., None], axis_pi * ang[..., None], v * scale[..., None])


@partial(jax.jit, static_argnames=("iterations",))
def ik_numeric_core(
    robot: Robot,
    T_target: jax.Array,
    q0: jax.Array,
    iterations: int = 40,
    damping: float = 0.02,
    max_step: float = 0.4,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Solve for ``T_target`` ``(B, 4, 4)`` from seeds ``q0`` ``(B, dof)``.

    Returns ``q (B, dof)``, position error ``(B,)`` [m] and rotation error ``(B,)`` [rad].
    """
    lam2 = damping * damping

    def err(q):
        tool, J = jacobian_soa(robot, q.T)
        R = jnp.stack([jnp.stack(tool[0][3 * a : 3 * a + 3], -1) for a in range(3)], -2)
        p = jnp.stack(tool[1], -1)
        e = jnp.concatenate([T_target[:, :3, 3] - p, rotation_error(T_target[:, :3, :3], R)], -1)
        return e, jnp.moveaxis(J, (0, 1), (-2, -1))

    def step(_, q):
        e, J = err(q)
        A = J @ jnp.swapaxes(J, -1, -2) + lam2 * jnp.eye(6)
        dq = jnp.einsum("bji,bj->bi", J, jnp.linalg.solve(A, e[..., None])[..., 0])
        n = jnp.max(jnp.abs(dq), -1, keepdims=True)
        dq = dq * jnp.minimum(1.0, max_step / jnp.maximum(n, 1e-12))
        return jnp.clip(q + dq, robot.lower, robot.upper)

    q = jax.lax.fori_loop(0, iterations, step, q0)
    e, _ = err(q)
    return q, jnp.linalg.norm(e[:, :3], axis=-1), jnp.linalg.norm(e[:, 3:], axis=-1)
