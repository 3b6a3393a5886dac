"""Where the commands keep their files by default: the source checkout jaxplan runs from, else the current
directory.

From a checkout (``python scripts/…``, or an editable install) grids go to ``<checkout>/grids/``,
recordings to ``<checkout>/out/``, benchmark figures to ``<checkout>/benchmarks/`` and compiled code to
``<checkout>/.jax_cache/``, wherever the command is started. From an installed wheel they go to
``./grids/``, ``./out/`` and ``./benchmarks/`` of the current directory, compiled code to
``~/.cache/jaxplan/jax`` (`jaxplan.cache`). Every such default can be overridden by the command's flags
(``--out``, ``--rrd``, ``--json``, ``$JAX_COMPILATION_CACHE_DIR``).
"""

from __future__ import annotations

import os
from pathlib import Path


def checkout() -> Path | None:
    """The source checkout holding this ``jaxplan`` package (its parent has ``pyproject.toml`` and
    ``robots/``), or None for an installed package."""
    root = Path(__file__).resolve().parent.parent
    return root if (root / "pyproject.toml").is_file() and (root / "robots").is_dir() else None


def workdir() -> Path:
    """The directory under which the commands' default outputs go: `checkout`, else the current directory."""
    return checkout() or Path.cwd()


def use_compilation_cache() -> Path:
    """Turn on JAX's persistent compilation cache for this process and the worker processes it starts:
    ``$JAX_COMPILATION_CACHE_DIR``, else ``<checkout>/.jax_cache`` from a checkout, else
    ``~/.cache/jaxplan/jax``; returns the directory."""
    from jaxplan.cache import enable_compilation_cache

    root = checkout()
    if root is not None:
        os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(root / ".jax_cache"))
    d = enable_compilation_cache()
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(d))  # worker processes read it at start-up
    return d


__all__ = ["checkout", "use_compilation_cache", "workdir"]
