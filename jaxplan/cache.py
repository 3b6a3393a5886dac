"""JAX's persistent compilation cache, so that a second process reuses the first one's compiled code."""

from __future__ import annotations

import os
from pathlib import Path


def enable_compilation_cache(directory: str | os.PathLike | None = None) -> Path:
    """Turn on the persistent cache in ``directory`` (default: ``$JAX_COMPILATION_CACHE_DIR``, else
    ``~/.cache/jaxplan/jax``) for every compilation, however short (a new process that loads a planner reads
    dozens of small programs: compiling them again cost ~0.4 s of its start-up); returns the directory."""
    import jax

    d = Path(directory or os.environ.get("JAX_COMPILATION_CACHE_DIR") or Path.home() / ".cache" / "jaxplan" / "jax")
    d.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(d))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return d


__all__ = ["enable_compilation_cache"]
