"""What every benchmark shares: median timings, the machine's description, the commit, the JSON file."""

from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import time
from pathlib import Path
from typing import Callable

from jaxplan.workdir import checkout


def median_time(fn: Callable[[], object], repeats: int = 20, warmup: int = 2) -> float:
    """Median wall time [s] of ``fn()`` over ``repeats`` calls after ``warmup`` untimed ones."""
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def pct(a, p) -> float:
    """The ``p``-th percentile of ``a`` (NaN for no values)."""
    import math

    import numpy as np

    return float(np.percentile(np.asarray(a, np.float64), p)) if len(a) else math.nan


def alternating(fns: dict, repeats: int = 5) -> tuple[dict, dict]:
    """Run each of ``fns`` once (warm), then ``repeats`` rounds alternating forward/backward order;
    results of the warm run and median milliseconds per name."""
    out = {k: f() for k, f in fns.items()}
    ts = {k: [] for k in fns}
    names = list(fns)
    for r in range(repeats):
        for k in names if r % 2 == 0 else names[::-1]:
            t = time.perf_counter()
            fns[k]()
            ts[k].append(time.perf_counter() - t)
    return out, {k: statistics.median(v) * 1e3 for k, v in ts.items()}


def machine() -> dict:
    """CPU model, core count, Python and JAX versions."""
    import jax

    cpu = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(), "jax": jax.__version__}


def speed() -> dict:
    """Milliseconds of three fixed workloads on this machine now (medians of 5): pure Python, a NumPy matrix
    product, 1,000 calls of a tiny compiled JAX function. This VM's speed changes over a session by tens of
    percent; a benchmark records these before and after its run, so that two runs can be told apart from two
    machine states."""
    import time

    import jax
    import jax.numpy as jnp
    import numpy as np

    f = jax.jit(lambda x: jnp.sin(x) * 2.0 + 1.0)
    x = jnp.ones(64, jnp.float32)
    f(x).block_until_ready()
    a = np.random.default_rng(0).random((256, 256))

    def python():
        sum(i * i for i in range(200_000))

    def numpy():
        for _ in range(20):
            a @ a

    def jax_calls():
        y = x
        for _ in range(1000):
            y = f(y)
        y.block_until_ready()

    out = {}
    for name, fn in (("python_ms", python), ("numpy_ms", numpy), ("jax_calls_ms", jax_calls)):
        ts = []
        for _ in range(5):
            t = time.perf_counter()
            fn()
            ts.append((time.perf_counter() - t) * 1e3)
        out[name] = float(np.median(ts))
    return out


PAIR_WORKLOADS = {
    "cpu": "sum(i * i for i in range(12_000_000))",
    "memory": "import numpy as np\na = np.ones(4_000_000)\nfor _ in range(75):\n    a = np.sqrt(a * a + 1.0)",
}
"""`pair_slowdown`'s workloads: pure Python, which stays in a core's caches, and NumPy streaming 32 MB arrays, which
does not (~1 s each here)."""

_PAIR_RUNNER = """
import sys, time
code, start = sys.argv[1], float(sys.argv[2])
while time.time() < start:
    pass
t = time.perf_counter()
exec(compile(code, "<workload>", "exec"), {})
print(time.perf_counter() - t)
"""


def pair_slowdown(rounds: int = 3, workloads: dict[str, str] | None = None) -> dict:
    """How much longer a single-threaded workload takes in two processes at once than in one alone, per workload
    (`PAIR_WORKLOADS`): ``{name: {"alone_s", "pair_s", "slowdown"}}``, medians over ``rounds`` (alone and pair in
    alternating order; the two processes start on the same wall-clock instant). On a machine with two free cores
    both slowdowns are ~1; the ``cpu`` one above 1 says the machine does not give two processes a core each (a
    virtual machine's vCPUs on a busy host), the ``memory`` one above ``cpu`` that they share caches and memory
    bandwidth. What 2 workers can reach (`jaxplan.bench.scaling`'s ``efficiency_2``) is bounded by these."""
    import sys

    def launch(code: str, n: int) -> list[float]:
        start = time.time() + 1.0  # after the interpreters' start-up (~0.1 s each here)
        procs = [subprocess.Popen([sys.executable, "-c", _PAIR_RUNNER, code, repr(start)], stdout=subprocess.PIPE,
                                  text=True) for _ in range(n)]
        out = []
        for p in procs:
            stdout, _ = p.communicate()
            if p.returncode != 0:
                raise RuntimeError(f"pair_slowdown workload exited with {p.returncode}")
            out.append(float(stdout.strip().splitlines()[-1]))
        return out

    result = {}
    for name, code in (workloads or PAIR_WORKLOADS).items():
        alone, pair = [], []
        for r in range(rounds):
            for n in ((1, 2) if r % 2 == 0 else (2, 1)):
                ts = launch(code, n)
                (alone if n == 1 else pair).append(statistics.median(ts))
        a, b = statistics.median(alone), statistics.median(pair)
        result[name] = {"alone_s": a, "pair_s": b, "slowdown": b / a}
    return result


def commit() -> str:
    """Short commit of the checkout jaxplan runs from ("" for an installed package or without git)."""
    root = checkout()
    if root is None:
        return ""
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True,
                              text=True).stdout.strip()
    except OSError:
        return ""


def write_json(path: Path | None, figures: dict) -> None:
    """Print ``figures`` as JSON and, when ``path`` is given, write them there atomically."""
    print(json.dumps(figures, indent=1))
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(figures, indent=1))
        tmp.replace(path)
        print(f"-> {path}")


__all__ = ["PAIR_WORKLOADS", "commit", "machine", "median_time", "pair_slowdown", "speed", "write_json"]
