"""Benchmarks with peers in the same process; medians; a table on stdout and a JSON of the figures.

    python scripts/benchmark.py kinematics --json benchmarks/kinematics.json
    python scripts/benchmark.py grid --json benchmarks/grid.json
    python scripts/benchmark.py timing --json benchmarks/timing.json
"""

from __future__ import annotations

import dataclasses
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable, Literal

import numpy as np
import tyro

ROOT = Path(__file__).resolve().parent.parent


def _median_time(fn: Callable[[], object], repeats: int = 20, warmup: int = 2) -> float:
    for _ in range(warmup):
        fn()
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def _machine() -> dict:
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


def _write(path: Path | None, figures: dict) -> None:
    print(json.dumps(figures, indent=1))
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(".tmp")
        tmp.write_text(json.dumps(figures, indent=1))
        tmp.replace(path)
        print(f"-> {path}")


# --------------------------------------------------------------------------------------------------


def bench_kinematics(n: int = 10_000) -> dict:
    import jax
    import jax.numpy as jnp
    import pytorch_kinematics as pk
    import torch

    import jaxplan
    from jaxplan import collision as C
    from jaxplan import kinematics as K
    from jaxplan.ik import solve_ik_core
    from jaxplan.ik.numeric import ik_numeric_core

    torch.set_num_threads(os.cpu_count() or 1)
    t_cold = time.perf_counter()
    ur = jaxplan.load_robot("ur10")
    q0 = jnp.zeros((n, 6), jnp.float32)
    K.tool_pose_core(ur, q0).block_until_ready()
    cold = time.perf_counter() - t_cold

    fig: dict = {"batch": n, "cold_start_s": cold}
    rows = []
    rng = np.random.default_rng(0)
    for robot in (ur, jaxplan.load_robot("fanuc_m20ia20m")):
        q = rng.uniform(np.asarray(robot.lower), np.asarray(robot.upper), (n, 6)).astype(np.float32)
        qj = jnp.asarray(q)
        t = _median_time(lambda: K.tool_pose_core(robot, qj).block_until_ready())
        urdf = Path(robot.urdf_path)
        chain = pk.build_serial_chain_from_urdf(urdf.read_bytes(), robot.tool_link)
        qt = torch.tensor(q)
        with torch.no_grad():
            t_pk = _median_time(lambda: chain.forward_kinematics(qt).get_matrix(), repeats=10)
        rows.append((robot.name, "fk", n / t, n / t_pk))
        if robot is ur:
            fig["fk_per_s"], fig["fk_per_s_pytorch_kinematics"] = n / t, n / t_pk
        else:
            fig["fk_per_s_fanuc"], fig["fk_per_s_pytorch_kinematics_fanuc"] = n / t, n / t_pk

        # Collision: FK + all spheres vs 20 rotated boxes + self-collision.
        boxes = []
        for _ in range(20):
            a = rng.normal(size=3)
            th = rng.uniform(0, np.pi)
            k = a / np.linalg.norm(a)
            Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
            R = np.eye(3) + np.sin(th) * Kx + (1 - np.cos(th)) * Kx @ Kx
            boxes.append((rng.uniform(-1.5, 1.5, 3), R, rng.uniform(0.05, 0.2, 3)))
        scene = jaxplan.Scene.build(boxes=boxes)
        att = jnp.zeros((0, 4), jnp.float32)
        t = _median_time(lambda: C.in_collision_core(robot, scene, qj, jnp.float32(0.0), att).block_until_ready())
        fig["collision_per_s" if robot is ur else "collision_per_s_fanuc"] = n / t
        rows.append((robot.name, "collision (20 boxes + self)", n / t, float("nan")))

        # Analytic IK, all branches.
        T = jnp.asarray(np.asarray(K.tool_pose(robot, q)))
        ref = jnp.asarray(robot.q_initial)[None].repeat(n, 0)
        t = _median_time(lambda: jax.block_until_ready(solve_ik_core(robot, T, ref)))
        fig["ik_analytic_per_s" if robot is ur else "ik_analytic_per_s_fanuc"] = n / t
        peer = float("nan")
        if robot is not ur:
            peer = _py_opw(robot, np.asarray(T))
            if peer == peer:
                fig["ik_analytic_per_s_py_opw"] = peer
        rows.append((robot.name, "ik analytic (8 branches)", n / t, peer))

        # Numeric DLS IK (1,000 poses, seeds 0.3 rad off the answer, 40 iterations, damping 0.02).
        m = 1000
        seeds = jnp.asarray(q[:m] + rng.uniform(-0.3, 0.3, (m, 6)).astype(np.float32))
        t = _median_time(lambda: jax.block_until_ready(ik_numeric_core(robot, T[:m], seeds)), repeats=5)
        _, ep, er = ik_numeric_core(robot, T[:m], seeds)
        conv = float(np.mean((np.asarray(ep) < 1e-4) & (np.asarray(er) < 1e-3)))
        fig["ik_numeric_per_s" if robot is ur else "ik_numeric_per_s_fanuc"] = m / t
        fig["ik_numeric_converged" if robot is ur else "ik_numeric_converged_fanuc"] = conv
        rows.append((robot.name, f"ik numeric (DLS, {conv:.0%} converged)", m / t, float("nan")))

    fig["fk_ratio_vs_pytorch_kinematics"] = fig["fk_per_s"] / fig["fk_per_s_pytorch_kinematics"]
    if "ik_analytic_per_s_py_opw" in fig:
        fig["ik_ratio_vs_py_opw"] = fig["ik_analytic_per_s_fanuc"] / fig["ik_analytic_per_s_py_opw"]
    print(f"{'robot':16s} {'what':36s} {'jaxplan /s':>12s} {'peer /s':>12s} {'ratio':>7s}")
    for name, what, ours, peer in rows:
        ratio = ours / peer if peer == peer else float("nan")
        print(f"{name:16s} {what:36s} {ours:12.3g} {peer:12.3g} {ratio:7.1f}")
    return fig


def _py_opw(robot, T_tool: np.ndarray) -> float:
    """py-opw-kinematics (Rust) on the same FANUC tool0 poses, all branches, one thread."""
    try:
        import py_opw_kinematics as po
        from scipy.spatial.transform import RigidTransform
    except ImportError:
        return float("nan")
    p = robot.ik_params
    km = po.KinematicModel(
        a1=float(p.a1), a2=float(p.a2), b=float(p.b), c1=float(p.c1), c2=float(p.c2), c3=float(p.c3), c4=float(p.c4),
        offsets=tuple(float(x) for x in np.asarray(p.offsets)),
        flip_axes=tuple(bool(s < 0) for s in np.asarray(p.signs)),
    )
    r = po.Robot(km, degrees=False)
    # py-opw wants the OPW tool frame, which is the URDF tool0 here (base_link = OPW base).
    tf = RigidTransform.from_matrix(T_tool.astype(np.float64))
    t = _median_time(lambda: r.reach(tf, threads=1), repeats=5, warmup=1)
    return len(T_tool) / t


# --------------------------------------------------------------------------------------------------


def bench_grid(robot_name: str = "ur10", workers: int = 2, ompl_sample: int = 20) -> dict:
    import shutil
    import tempfile

    import jaxplan
    from jaxplan.grid import CellGrid, GridParams, compute_grid, revalidate, verify
    from jaxplan.planning.chart import chart_for
    from jaxplan.planning.checker import path_tilt_deg
    from jaxplan.planning.motion import plan_motion

    robot = jaxplan.load_robot(robot_name)
    spec = jaxplan.default_workspace(robot_name)
    params = GridParams(seed=1)
    work = Path(tempfile.mkdtemp(prefix="jaxplan-bench-"))
    try:
        t0 = time.perf_counter()
        g = compute_grid(robot, spec, params, workers=workers, checkpoint_dir=work / "ck")
        g.save(work / "grid")
        wall = time.perf_counter() - t0
        t1 = time.perf_counter()
        stored = CellGrid.load(work / "grid", robot)
        load_s = time.perf_counter() - t1
    finally:
        shutil.rmtree(work, ignore_errors=True)
    ok = np.nonzero(stored.ok)[0]
    tilt = max(path_tilt_deg(robot, stored.approach[ok], stored.approach_len[ok]).max(),
               path_tilt_deg(robot, stored.retract[ok], stored.retract_len[ok]).max())

    # Re-validate every stored trajectory against a new scene of 20 boxes: 15 out in the cell (behind the
    # robot and beyond the pick area) and 5 on the pick area's far side, so that some cells lose their motions.
    rng = np.random.default_rng(5)
    boxes = [((rng.uniform(-1.6, -0.9), rng.uniform(-1.5, 1.5), rng.uniform(0.0, 1.2)), None, rng.uniform(0.05, 0.2, 3))
             for _ in range(15)]
    boxes += [((rng.uniform(-0.5, 0.8), rng.uniform(-1.3, -1.15), rng.uniform(0.3, 0.9)), None, rng.uniform(0.05, 0.1, 3))
              for _ in range(5)]
    scene20 = jaxplan.Scene.build(boxes=boxes)
    revalidate(robot, stored, scene20)  # compile
    t2 = time.perf_counter()
    still = revalidate(robot, stored, scene20)
    revalidate_s = time.perf_counter() - t2
    full = verify(robot, stored, scene20)
    t3 = time.perf_counter()
    full = verify(robot, stored, scene20)
    verify_s = time.perf_counter() - t3
    if not np.array_equal(full[ok], still[ok]):
        raise RuntimeError("scene-only re-validation disagrees with the full verification")

    # OMPL alone, each cell as the thesis did (approach + retract planned from scratch), on a fixed
    # random subset of the reachable cells, extrapolated to all of them.
    chart = chart_for(robot, robot.q_initial)
    reach = np.nonzero(g.status != 0 + 1)[0]
    sub = rng.choice(reach, size=min(ompl_sample, len(reach)), replace=False)
    tb = params.geometry.virtual_boxes(stored.poses[:, :3, 3])
    obj = params.geometry.object_spheres()
    empty = jaxplan.Scene.build()
    t_cells = []
    ok_only = 0
    for c in sub:
        t = time.perf_counter()
        a, _ = plan_motion(robot, empty, params.check, params.planner, chart, np.asarray(robot.q_initial), stored.q[c],
                           tb["storage"][c], None, None, 1 + int(c), try_direct=False)
        if a is not None:
            r, _ = plan_motion(robot, empty, params.check, params.planner, chart, stored.q[c], np.asarray(robot.q_final),
                               tb["storage"][c], obj, tb["storage_attached"][c], 2 + int(c), try_direct=False)
            ok_only += r is not None
        t_cells.append(time.perf_counter() - t)
    ompl_only = float(np.mean(t_cells)) * len(reach)
    fig = {
        "robot": robot.name,
        "cells_total": len(stored),
        "cells_ok": int(stored.ok.sum()),
        "cells_ik_reachable": stored.params["ik_reachable"],
        "counts": stored.counts(),
        "wall_s": wall,
        "phases_s": stored.params["timings"],
        "load_s": load_s,
        "workers": workers,
        "wall_s_ompl_only": ompl_only,
        "ompl_only_sample": len(sub),
        "ompl_only_sample_ok": ok_only,
        "ompl_only_median_cell_s": float(np.median(t_cells)),
        "speedup_vs_ompl_only": ompl_only / wall,
        "max_tilt_deg": float(tilt),
        "revalidate_s": revalidate_s,
        "revalidate_cells_still_ok": int(still[ok].sum()),
        "verify_full_s": verify_s,
    }
    print(f"{'cells total':28s} {fig['cells_total']}\n{'cells ok':28s} {fig['cells_ok']}")
    for k in ("wall_s", "wall_s_ompl_only", "speedup_vs_ompl_only", "max_tilt_deg", "revalidate_s", "load_s"):
        print(f"{k:28s} {fig[k]:.3f}")
    return fig


@dataclasses.dataclass
class Args:
    which: tyro.conf.Positional[Literal["kinematics", "grid", "online", "thesis", "scaling", "timing"]]
    """Which benchmark (online, thesis, scaling and timing live in scripts/bench_<name>.py)."""
    robot: str = "ur10"
    """Robot (grid, online, thesis): a name in robots/ or a path to a robot.toml."""
    json: Path | None = None
    """Where to write the figures."""
    workers: int = 2
    """Processes (grid)."""
    trials: int = 50
    """Trials per configuration (thesis)."""
    seed: int = 0
    """Seed (online, thesis)."""
    targets: int = 0
    """Random targets instead of the thesis' single case (thesis; 0 = the single case)."""
    obstacles: int = 10
    """Random boxes per scene (thesis with --targets)."""
    deviation: float = 0.02
    """Largest blend deviation from the path [rad] (timing)."""


def main(args: Args) -> None:
    if args.which == "kinematics":
        fig = bench_kinematics()
    elif args.which == "grid":
        fig = bench_grid(args.robot, args.workers)
    else:
        import importlib

        fig = importlib.import_module(f"bench_{args.which}").run(args)
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    except OSError:
        commit = ""
    fig = {"benchmark": args.which, "commit": commit, "machine": _machine(), **fig}
    _write(args.json, fig)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.path.insert(0, str(ROOT / "scripts"))
    main(tyro.cli(Args))
