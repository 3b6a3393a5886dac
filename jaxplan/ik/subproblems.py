"""Paden–Kahan rotation subproblems, batched (Murray, Li, Sastry, "A Mathematical Introduction to Robotic
Manipulation", 1994, §3.2.2). Axes pass through the origin and are unit vectors; inputs broadcast.

They solve the wrist of *any* serial arm for a desired tool orientation in closed form: given the first
three joints, the last three rotate the tool by ``Rot(a4, q4) Rot(a5, q5) Rot(a6, q6)``, which is
subproblem 2 for ``(q4, q5)`` followed by subproblem 1 for ``q6`` (`jaxplan.planning.chart`, family
``generic``).
"""

from __future__ import annotations

import jax.numpy as jnp

from jaxplan.ik.common import atan2


def _dot(a, b):
    return jnp.sum(a * b, -1)


def rotate(axis: jnp.ndarray, theta: jnp.ndarray, v: jnp.ndarray) -> jnp.ndarray:
    """``Rot(axis, theta) v`` (Rodrigues): ``axis (*B, 3)`` unit, ``theta (*B,)``, ``v (*B, 3)``."""
    c, s = jnp.cos(theta)[..., None], jnp.sin(theta)[..., None]
    return v * c + jnp.cross(axis, v) * s + axis * _dot(axis, v)[..., None] * (1.0 - c)


def rotation_matrix(axis: jnp.ndarray, theta: jnp.ndarray) -> jnp.ndarray:
    """``Rot(axis, theta)`` as ``(*B, 3, 3)``."""
    x, y, z = axis[..., 0], axis[..., 1], axis[..., 2]
    c, s = jnp.cos(theta), jnp.sin(theta)
    C = 1.0 - c
    rows = [
        [c + x * x * C, x * y * C - z * s, x * z * C + y * s],
        [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
        [z * x * C - y * s, z * y * C + x * s, c + z * z * C],
    ]
    return jnp.stack([jnp.stack(r, -1) for r in rows], -2)


def subproblem1(axis: jnp.ndarray, p: jnp.ndarray, q: jnp.ndarray) -> jnp.ndarray:
    """The angle ``theta`` with ``Rot(axis, theta) p = q`` (for the components normal to the axis)."""
    pp = p - axis * _dot(axis, p)[..., None]
    qq = q - axis * _dot(axis, q)[..., None]
    return atan2(_dot(axis, jnp.cross(pp, qq)), _dot(pp, qq))


def subproblem2(w1: jnp.ndarray, w2: jnp.ndarray, p: jnp.ndarray, q: jnp.ndarray, sign: float | jnp.ndarray
                ) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """``(theta1, theta2, valid)`` with ``Rot(w1, theta1) Rot(w2, theta2) p = q``; ``sign`` (±1) picks one of the
    two solutions. ``valid`` is False where none exists (the intermediate point would be complex)."""
    c12 = _dot(w1, w2)
    den = c12 * c12 - 1.0
    den = jnp.where(jnp.abs(den) < 1e-12, -1e-12, den)  # parallel axes: no unique solution (degenerate)
    alpha = (c12 * _dot(w2, p) - _dot(w1, q)) / den
    beta = (c12 * _dot(w1, q) - _dot(w2, p)) / den
    n = jnp.cross(w1, w2)
    g2 = (_dot(p, p) - alpha * alpha - beta * beta - 2.0 * alpha * beta * c12) / jnp.maximum(_dot(n, n), 1e-12)
    valid = g2 >= -1e-6
    gamma = sign * jnp.sqrt(jnp.maximum(g2, 0.0))
    z = alpha[..., None] * w1 + beta[..., None] * w2 + gamma[..., None] * n
    theta2 = subproblem1(w2, p, z)
    theta1 = subproblem1(w1, z, q)
    return theta1, theta2, valid


__all__ = ["rotate", "rotation_matrix", "subproblem1", "subproblem2"]
