"""`jaxplan bench scaling`: a UR10 grid on one process pool, and in workspace tiles on a pool and on Ray (issues 6, 14).

    jaxplan bench scaling --json benchmarks/scaling.json   (pip install 'jaxplan[ray]')
    jaxplan bench scaling --density dense --json benchmarks/scaling_dense.json

The grid is the default workspace, or with ``--density dense`` the same box at the densest step of the density
benchmark (3.5 cm, 7 cm, 4 yaws: ~40,000 poses). Four runs, each computing and saving the whole grid from an
empty checkpoint directory:

- ``local``: one pipeline, its OMPL fill-in on a pool of 2 processes (what ``jaxplan grid`` does by default);
- ``tiles_local``: the workspace in ``--tiles`` blocks, each block's whole pipeline a task on a pool of 2
  single-threaded processes (`jaxplan.grid.tiles`);
- ``ray_1``, ``ray_2``: the same tiles as Ray tasks on a local instance of 1 and 2 CPUs (one single-threaded
  worker per CPU), started before the timer as a cluster would be (``ray_init_s`` apart).

``efficiency_2`` = ray_1 / (2 × ray_2): how well the work divides over workers; ``core_efficiency_2`` the same per
core actually used (`core_efficiency`). The N-machine extrapolation
replays the 1-worker run's task times: the driver's own time (the 1-worker wall minus its task times: dispatch,
merge, save) plus Ray's schedule of the tasks, in submission order, on N worker cores, each worker paying once the
start-up (`pool_startup_s`: how much longer the pool run's second worker took for its first tile than the
1-worker run took for it), and every task slowed by ``contention``:
how much longer the same tiles took two at a time on one machine (the ``tiles_local`` pool of 2) than one at a
time (``ray_1``), over the tiles no worker ran first in either run (`first_tiles`: a first tile carries its
worker's start-up), because the two cores of a machine share its caches and memory bandwidth. The machine's own part
of that is probed before and after the runs (``pair_slowdown_*``: a pure-Python and a memory-streaming workload
in two processes at once against one alone; ``cpu_pair_slowdown``, ``memory_pair_slowdown`` their means): above 1,
two workers cannot double the throughput of one, whatever the code. ``task_cores_*``: the cores a tile task
kept busy (its process's CPU seconds over its wall seconds; above 1, XLA's and the libraries' threads work beside
the single-threaded worker's main thread, and take from the other worker). ``model_error``, the
model's error on the measured 2-worker Ray run (which the model does not see), says whether the extrapolation may
be quoted. Untimed runs of the same grid first fill the
compilation cache (untiled and tiled: the tile workers run single-threaded XLA programs). The timed runs go in
rounds (``--runs``, default 2): the first in a random order, each next one in the reverse order of the one before
(`mirrored_order`, reported), so that a machine that gets faster or slower over the benchmark's span favours no
run; each figure is from the medians over the rounds (per tile, for the task times).
"""

from __future__ import annotations

import hashlib
import heapq
import math
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

CORES_PER_MACHINE = 2
MACHINES = (1, 2, 4, 8, 16, 32)
RUNS = ("local", "tiles_local", "ray_1", "ray_2")
TILES = {"default": 4, "dense": 32}


def _grid_run(robot, spec, params, work: Path, **kw) -> tuple[float, dict, object]:
    from jaxplan.grid import compute_grid

    t0 = time.perf_counter()
    g = compute_grid(robot, spec, params, checkpoint_dir=work / "ck", **kw)
    t1 = time.perf_counter()
    g.save(work / "grid")
    t2 = time.perf_counter()
    tm = dict(g.params["timings"])
    tm["save_s"] = t2 - t1
    return t2 - t0, tm, g


def core_efficiency(fig: dict) -> float:
    """The 1-worker run's work in CPU seconds (its tasks' ``cpu_s``) over the 2 cores × wall seconds of the 2-worker
    run: `efficiency_2` per core actually used (a "single-threaded" worker alone keeps ~1.1 cores busy: XLA's and
    the libraries' threads beside its main thread, which two workers on two cores cannot both have)."""
    return fig["task_s_sum_ray_1"] * fig["task_cores_ray_1"] / (2 * fig["wall_s_ray_2"])


def mirrored_order(runs: tuple[str, ...], rounds: int, seed: int) -> list[str]:
    """``rounds`` rounds of ``runs``: a seeded random order, then each round the reverse of the one before (every
    run's mean position the same: a linear drift of the machine's speed favours none)."""
    import numpy as np

    first = [str(k) for k in np.random.default_rng(seed).permutation(list(runs))]
    return [k for r in range(rounds) for k in (first if r % 2 == 0 else first[::-1])]


def median_tasks(rounds: list[list[dict]]) -> list[dict]:
    """Per tile, the median over rounds of its ``task_s`` and ``cpu_s`` (`compute_tile` stats of the same tiles in
    each round), in the first round's order."""
    by_tile: dict[int, list[dict]] = {}
    for tasks in rounds:
        for t in tasks:
            by_tile.setdefault(t["tile"], []).append(t)
    return [{"tile": t["tile"], "task_s": statistics.median(x["task_s"] for x in by_tile[t["tile"]]),
             "cpu_s": statistics.median(x["cpu_s"] for x in by_tile[t["tile"]])} for t in rounds[0]]


def grid_digest(g, fields: tuple[str, ...]) -> str:
    """A digest of a grid's arrays ``fields``: equal digests, identical grids (without keeping every run's grid)."""
    import numpy as np

    h = hashlib.sha256()
    for f in fields:
        a = np.ascontiguousarray(getattr(g, f))
        h.update(f"{f}{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def startup_s(task_s: list[float]) -> float:
    """A worker's start-up (process, imports, compiled programs), from one worker's task times in run order:
    its first task's time minus the median of the others (0 with fewer than two tasks)."""
    if len(task_s) < 2:
        return 0.0
    return max(0.0, task_s[0] - statistics.median(task_s[1:]))


def pool_startup_s(alone: list[dict], beside: list[dict], slowdown: float = 1.0) -> float | None:
    """A worker's start-up from a run of several workers (``beside``: `compute_tile` stats with ``pid``, in finishing
    order) against a 1-worker run of the same tiles (``alone``): how much longer a worker's first tile took than that
    tile alone (× ``slowdown``, `contention`), median over the workers whose first tile was not the 1-worker run's
    first (whose time there includes the start-up too); None if there is no such worker. (`startup_s` of the 1-worker
    run alone counts the first tile's own weight as start-up, and the tiles go heaviest first.)"""
    a = {t["tile"]: t["task_s"] for t in alone}
    firsts: dict[int, dict] = {}
    for t in beside:
        firsts.setdefault(t["pid"], t)
    gaps = [max(0.0, f["task_s"] - slowdown * a[f["tile"]]) for f in firsts.values()
            if alone and f["tile"] != alone[0]["tile"] and f["tile"] in a]
    return statistics.median(gaps) if gaps else None


def first_tiles(rounds: list[list[dict]]) -> set[int]:
    """The tiles some worker ran first, in any round (`compute_tile` stats with ``pid``, in finishing order): their
    times include the worker's start-up."""
    out: set[int] = set()
    for tasks in rounds:
        firsts: dict[int, int] = {}
        for t in tasks:
            firsts.setdefault(t["pid"], t["tile"])
        out |= set(firsts.values())
    return out


def contention(alone: list[dict], beside: list[dict], exclude: set[int] | frozenset[int] = frozenset()) -> float:
    """How much longer the same tiles take two at a time on one machine than one at a time: the ratio of their
    summed task times (`compute_tile` stats ``{"tile", "task_s"}`` of a 1-worker and a 2-worker run, matched by
    tile, the tiles ``exclude`` left out; 1 when they share none). Leave out the tiles a worker ran first
    (`first_tiles`): a worker's start-up lands in its first tile, which the two runs need not share (the default
    grid: the pool's second worker started with its heaviest tile, 10.5–11.9 s against 5.2–6.1 s for that tile as
    the 1-worker run's second)."""
    a = {t["tile"]: t["task_s"] for t in alone}
    b = {t["tile"]: t["task_s"] for t in beside}
    common = sorted((set(a) & set(b)) - set(exclude))
    den = sum(a[k] for k in common)
    return sum(b[k] for k in common) / den if den > 0 else 1.0


def extrapolate(serial_s: float, task_s: list[float], cores: int, slowdown: float = 1.0,
                startup: float | None = None) -> float:
    """Wall time on ``cores`` single-threaded workers from one worker's task times ``task_s`` (submission
    order): ``serial_s`` + the makespan of list scheduling (each task to the first free worker), each
    worker's first task costing ``startup`` more (default `startup_s`; the 1-worker run's first task is taken to
    include it), every task (not the start-ups) taking ``slowdown`` times as long when it shares its machine
    (``cores`` > 1 on machines of `CORES_PER_MACHINE`: `contention`)."""
    if not task_s:
        return serial_s
    w = startup_s(task_s) if startup is None else min(startup, task_s[0])
    slow = slowdown if cores > 1 else 1.0
    base = [slow * (task_s[0] - w)] + [slow * t for t in task_s[1:]]
    free = [(0.0, k) for k in range(cores)]
    started: set[int] = set()
    end = 0.0
    for t in base:
        at, k = heapq.heappop(free)
        t_end = at + t + (w if k not in started else 0.0)
        started.add(k)
        end = max(end, t_end)
        heapq.heappush(free, (t_end, k))
    return serial_s + end


RECORD_KEYS = tuple(f"walls_s_{k}" for k in RUNS) + tuple(f"tasks_{k}" for k in RUNS[1:]) + (
    "phases_s_local", "phases_s_tiles_local", "pair_slowdown_before", "pair_slowdown_after")
"""The measurements of a `measure` record that `figures` derives its figures from."""


def malformed(record: dict) -> str | None:
    """What is wrong with the measurements of a stored record (`RECORD_KEYS`), None if nothing: every key there;
    walls lists of positive seconds, one per round; tasks per round lists of ``{"tile", "task_s", "cpu_s", "pid"}``;
    phases and pair slowdowns objects."""
    from jaxplan.bench.common import PAIR_WORKLOADS

    missing = [k for k in RECORD_KEYS if k not in record]
    if missing:
        return f"lacks the measurement {missing[0]!r} (written by an older version of the benchmark: run it again)"
    num = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)  # noqa: E731
    for name in RUNS:
        w = record[f"walls_s_{name}"]
        if not isinstance(w, list) or not w or not all(num(x) and x > 0 for x in w):
            return f"walls_s_{name} must be a non-empty list of positive seconds, got {w!r}"
        if name == "local":
            continue
        rounds = record[f"tasks_{name}"]
        if not isinstance(rounds, list) or not rounds or not all(isinstance(r, list) and r for r in rounds):
            return f"tasks_{name} must be a non-empty list of rounds, each a non-empty list of tasks"
        for r, tasks in enumerate(rounds):
            for t in tasks:
                if not (isinstance(t, dict) and all(k in t for k in ("tile", "task_s", "cpu_s", "pid"))
                        and all(num(t[k]) for k in ("task_s", "cpu_s")) and t["task_s"] > 0):
                    return (f"tasks_{name}[{r}] holds {t!r}: each task needs tile, pid and positive task_s, "
                            "finite cpu_s")
    for key in ("phases_s_local", "phases_s_tiles_local", "pair_slowdown_before", "pair_slowdown_after"):
        if not isinstance(record[key], dict):
            return f"{key} must be an object, got {type(record[key]).__name__}"
    for key in ("phases_s_local", "phases_s_tiles_local"):
        if not num(record[key].get("ompl_jobs")):
            return f"{key}.ompl_jobs must be a number, got {record[key].get('ompl_jobs')!r}"
    for key in ("pair_slowdown_before", "pair_slowdown_after"):
        for kind in PAIR_WORKLOADS:
            v = record[key].get(kind)
            if not (isinstance(v, dict) and num(v.get("slowdown"))):
                return f"{key}.{kind}.slowdown must be a number, got {v!r}"
    return None


def run(args) -> dict:
    """The benchmark: `measure`, then `figures`, printed."""
    fig = figures(measure(args))
    print(f"{'run':12s} {'wall s':>8s}")
    for k in RUNS:
        print(f"{k:12s} {fig['wall_s_' + k]:8.1f}")
    print(f"efficiency at 2 workers {fig['efficiency_2']:.2f}, tiled / untiled speed-up {fig['tiled_speedup_local']:.2f}, "
          f"model error {fig['model_error']:.1%}, identical grids {fig['grids_identical']}")
    return fig


def measure(args) -> dict:
    """The timed runs, as a record of what was measured and nothing derived: per run its walls (``walls_s_*``, one
    per round), first round's phases (``phases_s_*``), per round its tile tasks (``tasks_*``, finishing order), the
    grids' agreement (``grids_identical``), the run order and the machine's pair slowdowns before and after."""
    import dataclasses

    import ray

    import jaxplan
    from jaxplan.bench.common import pair_slowdown
    from jaxplan.description import default_workspace as default_spec
    from jaxplan.grid import GridParams
    from jaxplan.grid.executors import LocalExecutor
    from jaxplan.grid.ray_executor import RayExecutor
    from jaxplan.workdir import use_compilation_cache

    use_compilation_cache()  # and for the Ray workers, through the environment
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    workers = 2
    robot = jaxplan.load_robot("ur10")
    spec = default_spec("ur10")
    density = getattr(args, "density", "default")
    if density == "dense":
        from jaxplan.bench.density import DENSITIES

        step_xy, step_z, yaws = DENSITIES[-1]
        spec = dataclasses.replace(spec, name=f"{spec.name}_dense", step_xy=step_xy, step_z=step_z, yaw_samples=yaws)
    tiles = int(getattr(args, "tiles", 0) or TILES[density])
    params = GridParams(seed=1)
    fig: dict = {"workers_local": workers, "ray": ray.__version__, "density": density, "tiles": tiles}
    tmp = Path(tempfile.mkdtemp(prefix="jaxplan-scaling-"))
    # Untimed first: the grid once untiled and once tiled, which fills the compilation cache (every program the
    # timed runs use, multi- and single-threaded), so that no timed run is the cold one.
    for i, k in enumerate((1, tiles)):
        with LocalExecutor(workers) as ex:
            _grid_run(robot, spec, params, tmp / f"warm{i}", executor=ex, tiles=k)
    rounds = int(getattr(args, "runs", 0) or 2)
    order = mirrored_order(RUNS, rounds, int(getattr(args, "seed", 0)))
    fig["order"], fig["rounds"] = order, rounds
    fields = ("status", "q", "approach", "approach_len", "retract", "retract_len")
    digests: dict[str, list[str]] = {k: [] for k in RUNS}
    for name in RUNS:
        fig[f"walls_s_{name}"] = []
        if name != "local":
            fig[f"tasks_{name}"] = []  # per round, in finishing order
    fig["pair_slowdown_before"] = pair_slowdown()  # what two processes at once get from this machine, now
    try:
        for r, name in enumerate(order):
            work = tmp / f"{name}-{r}"
            if name in ("local", "tiles_local"):
                with LocalExecutor(workers) as ex:
                    wall, tm, g = _grid_run(robot, spec, params, work, executor=ex,
                                            tiles=1 if name == "local" else tiles)
            else:
                n = int(name[-1])
                t = time.perf_counter()
                ray.init(num_cpus=n, include_dashboard=False, logging_level="warning")
                fig.setdefault(f"ray_init_s_{n}", time.perf_counter() - t)
                try:
                    with RayExecutor(workers=n) as ex:
                        wall, tm, g = _grid_run(robot, spec, params, work, executor=ex, tiles=tiles)
                finally:
                    ray.shutdown()
            shutil.rmtree(work, ignore_errors=True)
            fig[f"walls_s_{name}"].append(wall)
            digests[name].append(grid_digest(g, fields))
            fig.setdefault(f"phases_s_{name}", tm)  # (the first round's)
            if name == "tiles_local" and "counts" not in fig:
                fig["cells_total"], fig["counts"] = len(g), g.counts()
            if name == "local" and "counts_untiled" not in fig:
                fig["counts_untiled"] = g.counts()
            if name != "local":
                fig[f"tasks_{name}"].append(g.params["tiles"]["tasks"])
            del g
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    fig["pair_slowdown_after"] = pair_slowdown()
    ref = digests["tiles_local"][0]  # every round of every tiled run gives the same grid
    fig["grids_identical"] = {k: all(d == ref for d in digests[k]) for k in ("tiles_local", "ray_1", "ray_2")}
    return fig


def figures(record: dict) -> dict:
    """Every figure of the benchmark from a `measure` record (or a stored JSON of the benchmark, whose derived
    figures are recomputed: ``jaxplan bench scaling --figures-from FILE``): a copy of ``record`` with them added."""
    from jaxplan.bench.common import PAIR_WORKLOADS

    fig = dict(record)
    for kind in PAIR_WORKLOADS:  # the machine's own slowdown of two processes at once, over the benchmark's span
        fig[f"{kind}_pair_slowdown"] = statistics.mean(fig[f"pair_slowdown_{w}"][kind]["slowdown"]
                                                       for w in ("before", "after"))
    per_round = {name: fig[f"tasks_{name}"] for name in RUNS if name != "local"}
    tasks: dict[str, list[dict]] = {}  # per tiled run, its median task per tile (`median_tasks`)
    for name in RUNS:
        fig[f"wall_s_{name}"] = statistics.median(fig[f"walls_s_{name}"])
        if name == "local":
            continue
        med = tasks[name] = median_tasks(per_round[name])
        fig[f"task_s_sum_{name}"] = float(sum(t["task_s"] for t in med))
        fig[f"task_s_max_{name}"] = float(max(t["task_s"] for t in med))
        # cores a task kept busy: its process's CPU seconds (every thread) over its wall seconds
        fig[f"task_cores_{name}"] = float(sum(t["cpu_s"] for t in med) / fig[f"task_s_sum_{name}"])

    fig["efficiency_2"] = fig["wall_s_ray_1"] / (2 * fig["wall_s_ray_2"])
    fig["core_efficiency_2"] = core_efficiency(fig)
    fig["tiled_speedup_local"] = fig["wall_s_local"] / fig["wall_s_tiles_local"]
    fig["ray_overhead"] = fig["wall_s_ray_2"] / fig["wall_s_tiles_local"] - 1.0  # same tiles, same 2 workers
    fig["ompl_jobs"] = fig["phases_s_tiles_local"]["ompl_jobs"]
    fig["ompl_jobs_untiled"] = fig["phases_s_local"]["ompl_jobs"]
    # The model from the 1-worker run: its tasks ran one after another, in submission (= finishing) order.
    t1 = [t["task_s"] for t in tasks["ray_1"]]
    serial = fig["wall_s_ray_1"] - sum(t1)
    fig["serial_s"] = serial
    # Two tasks at a time on this machine, from the pool run (not from the Ray run the model is checked on), over
    # the tiles that were no worker's first in either run (those carry a start-up).
    firsts = first_tiles(per_round["ray_1"]) | first_tiles(per_round["tiles_local"])
    c = contention(tasks["ray_1"], tasks["tiles_local"], firsts)
    fig["contention"] = c
    fig["contention_excluded_tiles"] = sorted(firsts)
    fig["contention_with_first_tiles"] = contention(tasks["ray_1"], tasks["tiles_local"])  # (the estimate before)
    fig["efficiency_bound_2"] = 1.0 / c  # the 2-worker efficiency perfectly balanced tiles would reach here
    # A worker's start-up, from the pool run's second worker (per round, median); the 1-worker run's first task
    # minus the median of the others (the estimate before) also counts the heaviest tile's own weight.
    fig["startup_s_first_minus_median"] = startup_s(t1)
    pooled = [pool_startup_s(tasks["ray_1"], r, c) for r in per_round["tiles_local"]]
    pooled = [w for w in pooled if w is not None]
    w = statistics.median(pooled) if pooled else startup_s(t1)
    fig["startup_s"] = w
    fig["extrapolation"] = {
        "method": "driver time (1-worker wall minus its task times) + list schedule of the 1-worker run's tile tasks "
                  f"on the cores, one start-up of {w:.1f} s per worker (from the pool-of-2 run's second worker), each "
                  f"task {c:.2f}× as long beside another (contention, from the pool-of-2 run); {CORES_PER_MACHINE} "
                  "cores per machine",
        "cores_per_machine": CORES_PER_MACHINE,
        "contention": c,
        "startup_s": w,
        "check_2_cores_s": extrapolate(serial, t1, 2, c, w),
        "check_2_cores_no_contention_s": extrapolate(serial, t1, 2, startup=w),
        "check_2_cores_first_minus_median_startup_s": extrapolate(serial, t1, 2, c),
        "measured_2_workers_s": fig["wall_s_ray_2"],
        "wall_s_by_machines": {str(m): extrapolate(serial, t1, m * CORES_PER_MACHINE, c, w) for m in MACHINES},
    }
    fig["model_error"] = abs(fig["extrapolation"]["check_2_cores_s"] - fig["wall_s_ray_2"]) / fig["wall_s_ray_2"]
    return fig


__all__ = ["CORES_PER_MACHINE", "MACHINES", "RECORD_KEYS", "RUNS", "contention", "core_efficiency", "extrapolate", "figures",
           "first_tiles", "grid_digest", "malformed", "measure", "median_tasks", "mirrored_order", "pool_startup_s", "run", "startup_s"]
