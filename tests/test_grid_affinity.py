"""Grid workers bind themselves to a core each (`jaxplan.grid.affinity`), before JAX starts."""

import os
import subprocess
import sys
import time
import uuid

import pytest

from jaxplan.grid.affinity import PIN_ENV, claimed_core

CORES = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
needs_two = pytest.mark.skipif(len(CORES) < 2, reason="binding needs two or more cores")

# A worker as a pool or Ray starts it: PIN_ENV in its environment, then the worker module imported; it reports its
# core, whether JAX had started when it claimed it, and (after JAX has run) every thread's allowed cores; then it
# holds its claim until its stdin closes.
WORKER = r"""
import os, sys
import jaxplan.grid.worker
from jaxplan.grid.affinity import claimed_core
from jax._src import xla_bridge
started = xla_bridge.backends_are_initialized()
import jax.numpy as jnp
jnp.ones(64).sum().block_until_ready()
allowed = {tuple(sorted(os.sched_getaffinity(int(t)))) for t in os.listdir("/proc/self/task")}
print(claimed_core(), started, sorted(allowed), flush=True)
sys.stdin.read()
"""


def _start(group: str) -> subprocess.Popen:
    env = {**os.environ, PIN_ENV: group}
    return subprocess.Popen([sys.executable, "-c", WORKER], env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _report(p: subprocess.Popen):
    line = p.stdout.readline()
    assert line, p.stderr.read()
    core, started, allowed = line.split(" ", 2)
    return (None if core == "None" else int(core)), started == "True", eval(allowed)


def _stop(*procs: subprocess.Popen) -> None:
    for p in procs:
        p.stdin.close()
        p.wait(timeout=60)


@needs_two
def test_workers_claim_distinct_cores_before_jax_starts_and_free_them_when_they_end():
    group = f"test-{uuid.uuid4().hex[:12]}"
    procs = [_start(group) for _ in CORES]
    try:
        reports = [_report(p) for p in procs]
        assert sorted(r[0] for r in reports) == CORES  # one core each
        for core, started, allowed in reports:
            assert not started  # claimed before JAX's client sized its thread pool
            assert allowed == [(core,)]  # every thread, JAX's included, on that core
        extra = _start(group)  # every core claimed: the next worker stays unbound
        core, _, allowed = _report(extra)
        assert core is None and allowed == [tuple(CORES)]
        _stop(extra)
        freed = reports[0][0]
        _stop(procs[0])  # a worker that ends frees its core for the next one
        again = _start(group)
        assert _report(again)[0] == freed
        _stop(again)
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()


def test_unasked_or_switched_off_a_process_stays_unbound():
    for value in ("0", ""):
        p = _start(value)
        try:
            core, _, allowed = _report(p)
        finally:
            _stop(p)
        assert core is None and allowed == [tuple(CORES)]
    assert claimed_core() is None  # (this test process imported the worker module without PIN_ENV)


@needs_two
def test_claim_core_is_idempotent_in_a_process():
    code = ("import os\nfrom jaxplan.grid.affinity import claim_core\n"
            f"a = claim_core('test-{uuid.uuid4().hex[:12]}', cores={CORES[1:2]!r})\nb = claim_core('other')\n"
            "print(a, b, sorted(os.sched_getaffinity(0)))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split(" ", 2) == [str(CORES[1]), str(CORES[1]), f"[{CORES[1]}]\n"]


@needs_two
def test_pool_workers_run_on_a_core_each(monkeypatch):
    from jaxplan.grid.executors import LocalExecutor

    monkeypatch.setenv(PIN_ENV, f"test-{uuid.uuid4().hex[:12]}")  # (kept by single_thread_env: this test's group)
    ex = LocalExecutor(2)
    try:
        got = list(ex.map_tasks(_where, [(1.0,), (1.0,)]))  # (each task long enough for both workers to take one)
    finally:
        ex.close()
    cores = {stats["pid"]: (out, stats["core"]) for _, out, stats in got}
    assert len(cores) == 2, got
    assert sorted(c for (c, _), _ in cores.values()) == CORES[:2]
    for (core, allowed), reported in cores.values():
        assert allowed == [core] and reported == core


def _where(delay: float):
    time.sleep(delay)
    return claimed_core(), sorted(os.sched_getaffinity(0))

