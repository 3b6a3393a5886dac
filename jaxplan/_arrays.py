"""Host arrays onto the device without compiling anything (start-up time of a new process)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np


def device_f32(x: object) -> jax.Array:
    """``x`` as a float32 JAX array. A host value (NumPy, sequences) is rounded by NumPy and copied with
    `jax.device_put`: `jnp.asarray` of a host array runs a small conversion program, lowered and loaded (or
    compiled) once per shape, ~20 ms each in a new process. A JAX array (or tracer) is converted on the device."""
    if isinstance(x, jax.Array):
        return x if x.dtype == jnp.float32 else x.astype(jnp.float32)
    return jax.device_put(np.asarray(x, np.float32))


__all__ = ["device_f32"]
