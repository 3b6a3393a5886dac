"""Elementwise helpers shared by the closed-form IK solvers (`jaxplan.ik.ur`, `jaxplan.ik.opw`).

The solvers lay the eight branches out as three leading broadcast axes of size 2 over a flattened pose
batch (``(2, 2, 2, n)``); these helpers build those axes, flatten and re-assemble the batch, and provide an
``atan2`` that is fast in float32 on the CPU.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan.errors import InvalidInput

TWO_PI = 2.0 * math.pi


# atan(t) = t * P(t^2) on [0, 1]: minimax (Lawson-reweighted least squares) fit, max error 3.7e-8 rad in
# float64 arithmetic and 1.4e-7 rad when evaluated in float32 (the ulp of pi is 2.4e-7).
_ATAN_COEFFS = (
    0.99999934, -0.33329861, 0.19946566, -0.13908629, 0.09642197, -0.05591232, 0.02186295, -0.00405457,
)  # fmt: skip


def atan2(y: jax.Array, x: jax.Array) -> jax.Array:
    """``arctan2`` that is fast on the CPU in float32; exact ``jnp.arctan2`` for other dtypes.

    XLA:CPU lowers ``atan2`` to a scalar libm call (~40 ns per element on this machine, 30x a ``sin``),
    which dominated the IK. This is a range reduction to ``[0, 1]`` plus an odd polynomial, all
    vectorisable elementwise ops; ``atan2(0, 0) = 0``, result in ``[-pi, pi]``.
    """
    dt = jnp.result_type(y, x)
    if dt != jnp.float32:
        return jnp.arctan2(y, x)
    ax, ay = jnp.abs(x), jnp.abs(y)
    mx = jnp.maximum(ax, ay)
    mn = jnp.minimum(ax, ay)
    t = mn / jnp.where(mx > 0, mx, 1.0)
    z = t * t
    acc = jnp.float32(_ATAN_COEFFS[-1])
    for c in _ATAN_COEFFS[-2::-1]:
        acc = acc * z + jnp.float32(c)
    r = acc * t
    r = jnp.where(ay > ax, (0.5 * math.pi) - r, r)
    r = jnp.where(x < 0, math.pi - r, r)
    return jnp.where(y < 0, -r, r)


def branch_signs(dtype, axis: int) -> jax.Array:
    """``[1, -1]`` along leading branch axis ``axis``: shape (2, 1, 1, 1), (1, 2, 1, 1) or (1, 1, 2, 1).

    The last axis is the flattened pose batch: keeping it innermost lets XLA vectorise over poses.
    """
    shape = [1, 1, 1, 1]
    shape[axis] = 2
    return jnp.asarray(np.array([1.0, -1.0]).reshape(shape), dtype)


def flatten_pose(R: jax.Array, p: jax.Array) -> tuple[jax.Array, jax.Array, tuple[int, ...]]:
    """Broadcast ``R (*b, 3, 3)`` and ``p (*b, 3)`` to a common batch and flatten it: ``(n, 3, 3)``, ``(n, 3)``."""
    batch = jnp.broadcast_shapes(R.shape[:-2], p.shape[:-1])
    R = jnp.broadcast_to(R, batch + (3, 3)).reshape(-1, 3, 3)
    p = jnp.broadcast_to(p, batch + (3,)).reshape(-1, 3)
    return R, p, batch


def assemble(qs, ok, batch, offsets=None, signs=None) -> tuple[jax.Array, jax.Array]:
    """Six ``(2, 2, 2, n)``-broadcastable joint arrays and validity -> ``q (*batch, 8, 6)``, ``valid (*batch, 8)``.

    Applies ``q = (q + offsets) * signs`` when given, wraps to [-pi, pi] and zeroes invalid branches.
    """
    shape = jnp.broadcast_shapes(*(jnp.shape(x) for x in qs), jnp.shape(ok))
    n = shape[-1]
    valid = jnp.broadcast_to(ok, shape).reshape(8, n).T.reshape(batch + (8,))
    q = jnp.stack([jnp.broadcast_to(x, shape).reshape(8, n) for x in qs], axis=-1)  # (8, n, 6)
    if offsets is not None:
        q = (q + offsets) * signs
    q = wrap_pi(q)
    q = jnp.transpose(q, (1, 0, 2)).reshape(batch + (8, 6))
    return jnp.where(valid[..., None], q, 0.0), valid


def wrap_pi(q: jax.Array) -> jax.Array:
    """Wrap to [-pi, pi] (one multiply and a round; no trigonometric calls)."""
    return q - TWO_PI * jnp.round(q * (1.0 / TWO_PI))


def as_float(*xs: jax.Array) -> list[jax.Array]:
    xs = [jnp.asarray(x) for x in xs]
    dtype = jnp.result_type(*[x.dtype for x in xs], jnp.float32)
    if not jnp.issubdtype(dtype, jnp.floating):
        dtype = jnp.float32
    return [x.astype(dtype) for x in xs]


def check_pose(R: jax.Array, p: jax.Array) -> None:
    if R.shape[-2:] != (3, 3):
        raise InvalidInput(f"R must have shape (*batch, 3, 3), got {R.shape}")
    if p.shape[-1:] != (3,):
        raise InvalidInput(f"p must have shape (*batch, 3), got {p.shape}")



__all__ = ["TWO_PI", "as_float", "assemble", "atan2", "branch_signs", "check_pose", "flatten_pose", "wrap_pi"]
