"""`jaxplan bench scaling`: a UR10 grid, the local process pool vs Ray with 1 and 2 workers (issues 6, 14).

    jaxplan bench scaling --json benchmarks/scaling.json   (pip install 'jaxplan[ray]')
    jaxplan bench scaling --density dense --json benchmarks/scaling_dense.json

The grid is the default workspace, or with ``--density dense`` the same box at the densest step of the density
benchmark (3.5 cm, 7 cm, 4 yaws: ~40,000 poses). ``efficiency_2`` compares whole runs (IK, batch and verify run
on the driver either way); ``fill_in_efficiency_2`` the fill-in stage alone, the part the workers share.

Each run computes and saves the whole grid (IK, batch, OMPL fill-in, verify, save) from an empty
checkpoint directory. Ray runs on a local instance with as many CPUs as workers, started before the
timer (as a cluster would be); its start-up time is reported apart (``ray_init_s``). Per-shard times of
the Ray runs give the N-machine extrapolation: the serial part (IK + batch + verify + save, on the
driver) plus, for each of the two fill-in rounds, the larger of (sum of shard times / cores) and the
longest shard, plus one worker warm-up (first shard on a worker: loading the inputs, compiling). The
model's error against the measured 2-worker run (``model_error``) says whether the extrapolation may be quoted.
An untimed run of the same grid first fills the compilation cache, and the three timed runs go in a random order.
"""

from __future__ import annotations

import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

CORES_PER_MACHINE = 2
MACHINES = (1, 2, 4, 8, 16, 32)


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


def extrapolate(serial_s: float, shards: list[dict], cores: int) -> float:
    """Wall time estimate on ``cores`` worker cores from one run's shard times (see the module docstring)."""
    warm = [s["shard_s"] / s["jobs"] for s in shards if not s["first_on_worker"]]
    per_job = statistics.mean(warm) if warm else 0.0
    # A worker's first shard also loads the inputs and compiles: counted once (workers start together).
    warmup = max([s["shard_s"] - per_job * s["jobs"] for s in shards if s["first_on_worker"]], default=0.0)
    total = serial_s + max(warmup, 0.0)
    for r in sorted({s["round"] for s in shards}):
        ts = [s["shard_s"] - (max(warmup, 0.0) if s["first_on_worker"] else 0.0) for s in shards if s["round"] == r]
        total += max(sum(ts) / cores, max(ts))
    return total


def run(args) -> dict:
    import numpy as np
    import ray

    import jaxplan
    from jaxplan.description import default_workspace as default_spec
    from jaxplan.grid import GridParams
    from jaxplan.grid.executors import LocalExecutor
    from jaxplan.grid.ray_executor import RayExecutor
    from jaxplan.workdir import use_compilation_cache

    use_compilation_cache()  # and for the Ray workers, through the environment
    os.environ.setdefault("JAX_PLATFORMS", "cpu")
    workers = max(2, int(args.workers))
    robot = jaxplan.load_robot("ur10")
    spec = default_spec("ur10")
    density = getattr(args, "density", "default")
    if density == "dense":
        import dataclasses

        from jaxplan.bench.density import DENSITIES

        step_xy, step_z, yaws = DENSITIES[-1]
        spec = dataclasses.replace(spec, name=f"{spec.name}_dense", step_xy=step_xy, step_z=step_z, yaw_samples=yaws)
    params = GridParams(seed=1)
    fig: dict = {"workers_local": workers, "ray": ray.__version__, "density": density}
    grids = {}
    tmp = Path(tempfile.mkdtemp(prefix="jaxplan-scaling-"))
    # Untimed first: the same grid once, which fills the compilation cache (every shape the timed runs use), so
    # that no timed run is the cold one; then the three runs in a random order (reported).
    with LocalExecutor(workers) as ex:
        _grid_run(robot, spec, params, tmp / "warm", executor=ex)
    order = [str(k) for k in np.random.default_rng(int(getattr(args, "seed", 0))).permutation(["local", "ray_1", "ray_2"])]
    fig["order"] = order
    try:
        for run_name in order:
            if run_name == "local":
                with LocalExecutor(workers) as ex:
                    wall, tm, g = _grid_run(robot, spec, params, tmp / "local", executor=ex)
                fig["wall_s_local"], fig["phases_s_local"], grids["local"] = wall, tm, g
                continue
            n = int(run_name[-1])
            t = time.perf_counter()
            ray.init(num_cpus=n, include_dashboard=False, logging_level="warning")
            fig[f"ray_init_s_{n}"] = time.perf_counter() - t
            try:
                ex = RayExecutor(workers=n)
                wall, tm, g = _grid_run(robot, spec, params, tmp / f"ray{n}", executor=ex)
            finally:
                ray.shutdown()
            grids[f"ray_{n}"] = g
            fig[f"wall_s_ray_{n}"], fig[f"phases_s_ray_{n}"] = wall, tm
            fig[f"shards_ray_{n}"] = [{k: s[k] for k in ("round", "jobs", "shard_s", "first_on_worker", "pid")}
                                      for s in ex.shard_stats]
            fig[f"shard_s_sum_ray_{n}"] = float(sum(s["shard_s"] for s in ex.shard_stats))
            fig[f"shard_s_max_ray_{n}"] = float(max((s["shard_s"] for s in ex.shard_stats), default=0.0))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    fig["ray_overhead"] = fig["wall_s_ray_2"] / fig["wall_s_local"] - 1.0
    fig["efficiency_2"] = fig["wall_s_ray_1"] / (2 * fig["wall_s_ray_2"])
    fig["fill_in_efficiency_2"] = fig["phases_s_ray_1"]["ompl_s"] / (2 * fig["phases_s_ray_2"]["ompl_s"])
    fields = ("status", "q", "approach", "approach_len", "retract", "retract_len")
    fig["grids_identical"] = {k: all(np.array_equal(getattr(g, f), getattr(grids["local"], f)) for f in fields)
                              for k, g in grids.items() if k != "local"}
    # Where they differ: cells, with each run's status, sources and OMPL seconds (approach, retract).
    ref = grids["local"]
    for k, g in grids.items():
        if k == "local":
            continue
        diff = np.zeros(len(ref), bool)
        for f in fields:
            a, b = getattr(g, f), getattr(ref, f)
            if a.shape != b.shape:  # padded path arrays of another length: compare each cell's own path
                continue
            diff |= (a != b).reshape(len(ref), -1).any(-1)
        for c in range(len(ref)):
            for f, n in (("approach", "approach_len"), ("retract", "retract_len")):
                la, lb = getattr(g, n)[c], getattr(ref, n)[c]
                diff[c] |= la != lb or not np.array_equal(getattr(g, f)[c, :la], getattr(ref, f)[c, :lb])
        fig[f"diff_cells_{k}"] = [
            {"cell": int(c), "status": [int(g.status[c]), int(ref.status[c])], "source": [g.source[c].tolist(),
             ref.source[c].tolist()], "plan_s": [g.plan_time[c].round(2).tolist(), ref.plan_time[c].round(2).tolist()]}
            for c in np.nonzero(diff)[0]]
    fig["cells_total"], fig["counts"] = len(grids["local"]), grids["local"].counts()
    tm = fig["phases_s_ray_1"]
    serial = tm["ik_s"] + tm["batch_s"] + tm["verify_s"] + tm["save_s"]
    fig["serial_s"] = serial
    fig["ompl_jobs"] = tm["ompl_jobs"]
    fig["extrapolation"] = {
        "method": "serial (IK + batch + verify + save, from the 1-worker Ray run) + one worker warm-up + per fill-in "
                  f"round max(sum of warm shard times / cores, longest shard); {CORES_PER_MACHINE} cores per machine",
        "cores_per_machine": CORES_PER_MACHINE,
        "check_2_cores_s": extrapolate(serial, fig["shards_ray_1"], 2),
        "measured_2_workers_s": fig["wall_s_ray_2"],
        "wall_s_by_machines": {str(m): extrapolate(serial, fig["shards_ray_1"], m * CORES_PER_MACHINE)
                               for m in MACHINES},
    }
    # The model is quoted only when it predicts the measured 2-worker run from the 1-worker run's shards.
    fig["model_error"] = abs(fig["extrapolation"]["check_2_cores_s"] - fig["wall_s_ray_2"]) / fig["wall_s_ray_2"]
    print(f"{'executor':12s} {'wall s':>8s} {'ompl s':>8s}")
    for k in ("local", "ray_1", "ray_2"):
        print(f"{k:12s} {fig['wall_s_' + k]:8.1f} {fig['phases_s_' + k]['ompl_s']:8.1f}")
    print(f"ray overhead {fig['ray_overhead']:+.1%}, efficiency at 2 workers {fig['efficiency_2']:.2f} "
          f"(fill-in alone {fig['fill_in_efficiency_2']:.2f}), "
          f"identical grids {fig['grids_identical']}")
    return fig


__all__ = ["CORES_PER_MACHINE", "MACHINES", "extrapolate", "run"]
