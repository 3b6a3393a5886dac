"""Frozen dataclasses registered as JAX pytrees.

Fields marked ``static()`` are part of the tree structure (hashable: names, topology, index tuples);
every other field is a leaf (arrays of numbers), so a jitted function sees a new robot or scene of the
same structure without recompiling.
"""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

import jax

T = TypeVar("T")


def static(**kwargs: Any) -> Any:
    """A dataclass field that is static pytree metadata (must be hashable)."""
    return dataclasses.field(metadata={"static": True}, **kwargs)


def pytree_dataclass(cls: type[T]) -> type[T]:
    """Make ``cls`` a frozen dataclass and register it with JAX (static fields as metadata)."""
    cls = dataclasses.dataclass(frozen=True)(cls)
    fields = dataclasses.fields(cls)
    data = [f.name for f in fields if not f.metadata.get("static", False)]
    meta = [f.name for f in fields if f.metadata.get("static", False)]
    return jax.tree_util.register_dataclass(cls, data_fields=data, meta_fields=meta)


def tree_fingerprint(tree: Any) -> str:
    """A digest of a pytree's structure (static fields included) and of every leaf's dtype, shape and bytes."""
    import hashlib

    import numpy as np

    leaves, treedef = jax.tree_util.tree_flatten(tree)
    h = hashlib.sha256(str(treedef).encode())
    for leaf in leaves:
        a = np.asarray(leaf)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()
