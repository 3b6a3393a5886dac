"""One grid worker per core: a worker process binds itself to a core that no other worker holds, before JAX starts.

A worker runs one thread of work (`jaxplan.grid.worker.SINGLE_THREAD_XLA`), yet the JAX CPU client sizes its own
thread pool by the cores the process may use, and the scheduler moves the threads between cores. Measured on this
2-core VM (the default UR10 grid in one process, two rounds): unbound, it kept 1.13 cores busy and took 9.2–9.5 s;
bound to one core from its start, 1.00 cores and 7.2–7.4 s; two bound processes at once on the two cores, 7.6–8.6 s
each. Bound only after JAX had started (its pool sized for both cores): 8.5–8.9 s alone, 8.4–11.7 s as a pair, so
the binding happens when the worker module is imported, before any JAX array exists.

Which core: the first of the process's allowed cores whose claim is free — an abstract Unix socket per core, held
for the life of the process and released by the kernel when it ends (killed or not), so no file is left behind and
a crashed worker frees its core. With more workers than cores the rest stay unbound. Linux only (elsewhere nothing
is bound).
"""

from __future__ import annotations

import contextlib
import os
import socket

PIN_ENV = "JAXPLAN_WORKER_CORE"
"""A worker process's environment variable: when set (to a claim group's name, `GROUP` by default) the process binds
itself at import of `jaxplan.grid.worker`, claiming among the processes of that group; ``0`` or empty: unbound.
`jaxplan.grid.worker.single_thread_env` sets it for pool processes and Ray tasks, keeping the parent's value (set
``JAXPLAN_WORKER_CORE=0`` to leave the workers to the scheduler)."""

GROUP = "grid"
"""The claim group of grid workers."""

_CLAIM_PREFIX = "\0jaxplan-core-"  # (an abstract socket's name: no file; released when its process ends)

_held: list[socket.socket] = []
_core: list[int] = []


def claimed_core() -> int | None:
    """The core this process is bound to (`claim_core`), None if it is not."""
    return _core[0] if _core else None


def claim_core(group: str = GROUP, cores: list[int] | None = None) -> int | None:
    """Bind every thread of this process (and the threads it starts later) to the first core of ``cores`` (default:
    the process's allowed cores, if more than one) that no other process of ``group`` has claimed; returns it, or
    None if every core is claimed (or the platform cannot bind). Claiming again returns the same core."""
    if _core:
        return _core[0]
    if not hasattr(os, "sched_setaffinity") or not hasattr(socket, "AF_UNIX"):
        return None
    allowed = cores is None
    cores = sorted(os.sched_getaffinity(0)) if allowed else list(cores)
    if allowed and len(cores) < 2:  # one core: nothing to choose, nothing to move between
        return None
    for c in cores:
        claim = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        try:
            claim.bind(f"{_CLAIM_PREFIX}{group}-{c}")
        except OSError:  # another process holds this core
            claim.close()
            continue
        for tid in os.listdir("/proc/self/task"):
            with contextlib.suppress(OSError):  # (a thread that ended meanwhile)
                os.sched_setaffinity(int(tid), {c})
        _held.append(claim)
        _core.append(c)
        return c
    return None


def claim_core_if_asked(environ=os.environ) -> int | None:
    """`claim_core` in the group ``environ`` names (`PIN_ENV`), else None."""
    group = environ.get(PIN_ENV, "")
    return claim_core(group) if group not in ("", "0") else None


__all__ = ["GROUP", "PIN_ENV", "claim_core", "claim_core_if_asked", "claimed_core"]
