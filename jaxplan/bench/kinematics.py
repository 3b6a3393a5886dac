"""`jaxplan bench kinematics`: batched FK, collision checks and IK per second, against pytorch-kinematics
(FK) and py-opw-kinematics (FANUC IK) on the same inputs, UR10 and FANUC, batch 10,000, float32.

    jaxplan bench kinematics --json benchmarks/kinematics.json
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from jaxplan.bench.common import median_time


def run(args=None) -> dict:
    """The dispatcher's entry point (no options)."""
    return bench_kinematics()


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
        t = median_time(lambda: K.tool_pose_core(robot, qj).block_until_ready())
        urdf = Path(robot.urdf_path)
        chain = pk.build_serial_chain_from_urdf(urdf.read_bytes(), robot.tool_link)
        qt = torch.tensor(q)
        with torch.no_grad():
            t_pk = median_time(lambda: chain.forward_kinematics(qt).get_matrix(), repeats=10)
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
        t = median_time(lambda: C.in_collision_core(robot, scene, qj, jnp.float32(0.0), att).block_until_ready())
        fig["collision_per_s" if robot is ur else "collision_per_s_fanuc"] = n / t
        rows.append((robot.name, "collision (20 boxes + self)", n / t, float("nan")))

        # Analytic IK, all branches.
        T = jnp.asarray(np.asarray(K.tool_pose(robot, q)))
        ref = jnp.asarray(robot.q_initial)[None].repeat(n, 0)
        t = median_time(lambda: jax.block_until_ready(solve_ik_core(robot, T, ref)))
        fig["ik_analytic_per_s" if robot is ur else "ik_analytic_per_s_fanuc"] = n / t
        peer = float("nan")
        if robot is not ur:
            peer = py_opw(robot, np.asarray(T))
            if peer == peer:
                fig["ik_analytic_per_s_py_opw"] = peer
        rows.append((robot.name, "ik analytic (8 branches)", n / t, peer))

        # Numeric DLS IK (1,000 poses, seeds 0.3 rad off the answer, 40 iterations, damping 0.02).
        m = 1000
        seeds = jnp.asarray(q[:m] + rng.uniform(-0.3, 0.3, (m, 6)).astype(np.float32))
        t = median_time(lambda: jax.block_until_ready(ik_numeric_core(robot, T[:m], seeds)), repeats=5)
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


def py_opw(robot, T_tool: np.ndarray) -> float:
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
    t = median_time(lambda: r.reach(tf, threads=1), repeats=5, warmup=1)
    return len(T_tool) / t


__all__ = ["bench_kinematics", "py_opw", "run"]
