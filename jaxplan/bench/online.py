"""`jaxplan bench online` (`scripts/benchmark.py online`): online picks with the robot's default grid against a
plain OMPL + coal peer on the same problems.

Each problem is a random gripper-down target in the default workspace with its own clutter: 3–8 boxes of
5–25 cm in and around the pick box (none touching the initial or final configuration, centres ≥ 30 cm from
the target's column, so that ≥ 12 cm stay free around it),
plus scene content far from the arm whose size changes every query (0–48 boxes, and every third query a
point cloud of 10–3,000 points), so that compilations after start-up would show (`compiles_after_warmup`).

- ours: `PickPlanner.plan_approach` end to end (lookup, IK, batched re-check, short motion, timing) after
  `warm_up`; then `plan_retract` with the object attached. Every returned motion is re-checked with coal on the
  robot's real meshes (`colliding_returned_exact`), not with our spheres.
- the peer: OMPL RRTConnect in the same tool-vertical chart coordinates, every IK branch of the target
  (all symmetric yaws) as goals, states checked with coal on the real meshes, 10 s.
- batches: `plan_approaches` of 256 targets against one scene vs 256 `plan_approach` calls (alternating order);
  again on the targets the grid, a direct motion or a repair serves (a full plan runs one by one either way).
- cold start: a second process (persistent compilation cache filled by a first one) from start to its first
  answered query.
"""

from __future__ import annotations

import logging
import math
import os
import subprocess
import sys
import tempfile
import time
from collections import Counter

import numpy as np

from jaxplan.bench.common import pct
from jaxplan.workdir import workdir

CLEAR_RADIUS = 0.3
"""[m] No clutter box is centred closer (xy) to a target than this: a pick's column is clear (`problem`,
`clear_targets`)."""


def default_grid(robot_name: str, workers: int = 2):
    """The robot's default grid (``grids/<workspace name>`` under `jaxplan.workdir`), computed and saved if
    missing or stale."""
    import jaxplan
    from jaxplan.grid import GridParams, load_or_compute

    robot = jaxplan.load_robot(robot_name)
    spec = jaxplan.default_workspace(robot_name)
    return robot, spec, load_or_compute(robot, spec, workdir() / "grids" / spec.name, GridParams(seed=1), workers=workers)


class _CompileCounter(logging.Handler):
    """Counts XLA compilations (and persistent-cache loads) from the moment it is armed, and keeps the names
    of what compiled (JAX's compile log) so that a stall can be traced to its function."""

    def __init__(self):
        import jax.monitoring as mon

        super().__init__(logging.WARNING)
        self._armed, self.count, self.names = False, 0, []
        mon.register_event_duration_secs_listener(self._duration)
        mon.register_event_listener(self._event)
        logging.getLogger("jax").addHandler(self)

    @property
    def armed(self) -> bool:
        return self._armed

    @armed.setter
    def armed(self, on: bool) -> None:
        import jax

        self._armed = on
        jax.config.update("jax_log_compiles", on)  # JAX's compile log only while armed (it also goes to stderr)

    def emit(self, record):
        msg = record.getMessage()
        if self.armed and msg.startswith("Compiling "):
            self.names.append(msg[len("Compiling "):].split(" with global shapes")[0] + " " +
                              msg.split("global shapes and types ")[-1].split(". Argument")[0][:160])

    def _duration(self, event, duration, **kw):
        if self.armed and event == "/jax/core/compile/backend_compile_duration":
            self.count += 1

    def _event(self, event, **kw):
        if self.armed and event == "/jax/compilation_cache/cache_hits":
            self.count += 1


def problem(robot, spec, rng):
    """A target ``(4, 4)`` and its scene (clutter near the pick box + far content of varying size)."""
    from jaxplan.clutter import random_box_scene
    from jaxplan.scene import Scene, voxel_spheres
    from jaxplan.workspace import gripper_down

    lo, hi = np.asarray(spec.min), np.asarray(spec.max)
    T = gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0]
    keep = np.stack([np.asarray(robot.q_initial), np.asarray(robot.q_final)]).astype(np.float32)
    near = random_box_scene(robot, rng, int(rng.integers(3, 9)), T[:2, 3], avoid_radius=CLEAR_RADIUS,
                            low=lo - [0.3, 0.3, 0.0], high=hi + [0.3, 0.3, 0.3], half=(0.025, 0.125), keep_clear=keep)
    far_boxes = [([4.0 + rng.uniform(0, 2), rng.uniform(-3, 3), rng.uniform(0, 2)], None, rng.uniform(0.05, 0.3, 3))
                 for _ in range(int(rng.integers(0, 49)))]
    spheres = []
    if rng.random() < 1 / 3:
        pts = rng.uniform([-6.0, 4.0, 0.0], [6.0, 4.5, 2.0], (int(rng.integers(10, 3001)), 3))
        spheres = voxel_spheres(pts, 0.1)
    return T, near.merge(Scene.build(boxes=far_boxes, spheres=spheres))


def clear_targets(spec, scene, rng, n: int, avoid_radius: float = CLEAR_RADIUS) -> np.ndarray:
    """``n`` gripper-down targets ``(n, 4, 4)`` in the pick box whose column is as clear as a single query's
    (`problem`): no box of ``scene`` centred within ``avoid_radius`` (xy) of the target, as objects to pick
    lie on a surface beside the clutter, not inside it."""
    from jaxplan.scene import primitive_lists
    from jaxplan.workspace import gripper_down

    lo, hi = np.asarray(spec.min), np.asarray(spec.max)
    centres = np.array([np.asarray(b[0], np.float64)[:2] for b in primitive_lists(scene)[1]]).reshape(-1, 2)
    out = np.zeros((0, 3))
    while len(out) < n:
        P = rng.uniform(lo, hi, (4 * n, 3))
        if len(centres):
            P = P[np.min(np.linalg.norm(P[:, None, :2] - centres[None], axis=-1), 1) >= avoid_radius]
        out = np.concatenate([out, P])
    return gripper_down(out[:n], rng.uniform(-np.pi, np.pi, n))


def peer_plan(pp, exact, scene, T, time_limit: float):
    """OMPL RRTConnect on the chart, every IK branch of ``T`` as goals, coal on the real meshes, the path
    simplified (OMPL's simplifier): (solved and clear on the meshes, seconds, why, joint path or None)."""
    from jaxplan.planning.chart import chart_bounds, chart_from_joints, chart_to_joints, realize
    from jaxplan.planning.ompl import plan
    from jaxplan.planning.params import PlannerConfig

    robot, chart = pp.robot, pp.chart
    lo_q = np.asarray(robot.restrict_lower, np.float64)
    hi_q = np.asarray(robot.restrict_upper, np.float64)
    A, clo, chi = (np.asarray(x, np.float64) for x in (robot.coupled_A, robot.coupled_lower, robot.coupled_upper))

    def ok_q(q):
        ok = np.all((q >= lo_q - 1e-9) & (q <= hi_q + 1e-9), axis=1)
        if len(A):
            s = q @ A.T
            ok &= np.all((s >= clo) & (s <= chi), axis=1)
        ok[ok] &= ~exact.collides(q[ok], scene)
        return ok

    goals = pp.goal_configs(T, clear=False)
    t = time.perf_counter()
    if len(goals) == 0:
        return False, time.perf_counter() - t, "no IK branch", None
    goals = goals[ok_q(goals)]
    if len(goals) == 0:
        return False, time.perf_counter() - t, "every goal branch collides", None
    q0 = np.asarray(robot.q_initial, np.float64)
    u = chart_from_joints(robot, chart, np.concatenate([q0[None], goals])).astype(np.float64)
    blo, bhi = chart_bounds(robot, chart, u[0], u[1:])
    cfg = PlannerConfig(planner="RRTConnect", time_limit=time_limit, attempts=1, repeats=1, simplifier="ompl",
                        resolution=math.radians(pp.params.check.resolution_deg) / 2, seed=1)
    res = plan(u[0], u[1:] if len(u) > 2 else u[1], blo, bhi,
               lambda U: ok_q(chart_to_joints(robot, chart, U).astype(np.float64)), cfg)
    dt = time.perf_counter() - t
    if not res.success:
        return False, dt, "unsolved", None
    path = realize(robot, chart, chart_to_joints(robot, chart, res.path)[None], math.radians(1.0))[0]
    return not exact.path_collides(path, scene), dt, "solved", path


COLD = """
import time, sys
import numpy as np
import jaxplan
from jaxplan.cache import enable_compilation_cache
from jaxplan.bench.online import default_grid
from jaxplan.pick import PickPlanner
enable_compilation_cache()
robot, spec, grid = default_grid(sys.argv[1])
pp = PickPlanner(robot, grid)
c = int(np.nonzero(grid.ok)[0][len(np.nonzero(grid.ok)[0]) // 2])
T = grid.poses[c].astype(float)
T[:3, 3] += 0.02
res = pp.plan_approach(T)
print("COLD", time.time(), res.success, flush=True)
"""


def cold_start(robot_name: str, runs: int = 3) -> tuple[float, list[float]]:
    """Seconds from a new process's launch to its first answered query (the process's exit after it is not
    counted), the persistent cache filled by a first process: the median of ``runs`` processes after it, and each
    of them."""
    with tempfile.TemporaryDirectory() as d:
        env = dict(os.environ, JAX_COMPILATION_CACHE_DIR=d, JAX_ENABLE_COMPILATION_CACHE="true")
        out = []
        for _ in range(1 + runs):
            t = time.time()  # the child reports the wall clock at its answer
            r = subprocess.run([sys.executable, "-c", COLD, robot_name], env=env, capture_output=True, text=True,
                               cwd=os.getcwd())
            line = [x for x in r.stdout.splitlines() if x.startswith("COLD")]
            if r.returncode != 0 or not line:
                raise RuntimeError(f"cold-start process failed: {r.stderr[-2000:]}")
            out.append(float(line[0].split()[1]) - t)
        return float(np.median(out[1:])), out[1:]


PHASES = ("ik_s", "check_s", "blend_s", "time_parameterization_s")
"""The phases a grid-served query times (`PickResult.timings`); the rest of its ``total_s`` is Python between them."""


def _phase_p50(timings: list[dict]) -> dict:
    """Median milliseconds per phase of the served queries, and of the rest (lookup, options, lines, merging)."""
    if not timings:
        return {}
    out = {k[:-2]: float(np.median([t.get(k, 0.0) for t in timings])) * 1e3 for k in PHASES}
    out["rest"] = float(np.median([t["total_s"] - sum(t.get(k, 0.0) for k in PHASES) for t in timings])) * 1e3
    return out


def run(args) -> dict:
    from jaxplan.exact import ExactChecker, object_geometry
    from jaxplan.pick import PickParams, PickPlanner
    from jaxplan.planning.checker import path_tilt_deg, resolve_margin

    n = args.targets or 60
    robot, spec, grid = default_grid(args.robot)
    rng = np.random.default_rng(args.seed)
    pp = PickPlanner(robot, grid, params=PickParams())
    exact = ExactChecker(robot)
    obj = object_geometry(pp.gparams.geometry)
    counter = _CompileCounter()
    warm = pp.warm_up()
    problems = [problem(robot, spec, rng) for _ in range(n)]
    for T, scene in problems[:3]:  # the query path once more, untimed
        pp.set_scene(scene)
        pp.plan_approach(T)
    ms, modes, ours_ok, colliding, tilt = {}, Counter(), np.zeros(n, bool), 0, 0.0
    retract_ok, retract_ms, sizes, why_ours, phases, retract_modes = 0, [], [], [], [], Counter()
    returned = []  # (scene, approach, retract or None) of every successful query
    for i, (T, scene) in enumerate(problems):
        sizes.append(sum(scene.counts().values()))
        counter.armed = True  # only the planner's own calls count, not this benchmark's checks
        pp.set_scene(scene)
        t = time.perf_counter()
        res = pp.plan_approach(T)
        dt = (time.perf_counter() - t) * 1e3
        counter.armed = False
        modes[res.mode] += 1
        why_ours.append(res.reason)
        ms.setdefault(res.mode, []).append(dt)
        if res.mode in ("grid", "direct"):
            phases.append(res.timings)
        if not res.success:
            continue
        ours_ok[i] = True
        counter.armed = True
        t = time.perf_counter()
        ret = pp.plan_retract(res.path[-1])
        retract_ms.append((time.perf_counter() - t) * 1e3)
        retract_modes[ret.mode] += 1
        counter.armed = False
        retract_ok += ret.success
        returned.append((scene, res.path, ret.path if ret.success else None))
        print(f"ours {i + 1}/{n}: {res.mode} {dt:.1f} ms, retract {ret.mode}", flush=True)
    compiles = counter.count
    # The independent re-check (coal, real meshes) of every returned approach and retract, after the timed loop: it
    # is this benchmark's instrument, not the planner's work, and run between queries its mesh work left the next
    # query's caches cold (UR10 p50 2.11 against 1.82 ms, measured alternating in one process at 45d682e).
    for scene, approach, retract in returned:
        colliding += exact.path_collides(approach, scene, resolution_deg=1.0)
        tilt = max(tilt, float(path_tilt_deg(robot, approach[None], np.array([len(approach)]))[0]))
        if retract is not None:
            colliding += exact.path_collides(retract, scene, resolution_deg=1.0, attached=obj)
    peer_ok, peer_ms, peer_why, lost_detail = np.zeros(n, bool), [], {}, []
    margin = resolve_margin(robot, pp.params.check)
    for i, (T, scene) in enumerate(problems):
        pp.set_scene(scene)
        ok, dt, why, peer_path = peer_plan(pp, exact, scene, T, 10.0)
        if ok and not ours_ok[i]:  # lost: does the peer's path keep the clearance margin ours are held to?
            keeps = not exact.path_collides(peer_path, scene, resolution_deg=1.0, margin=margin)
            # ... and does any goal branch of the target keep it (else no path with the margin exists)?
            goals = pp.goal_configs(T, clear=False)
            clear = int((~exact.collides(goals, scene, margin)).sum()) if len(goals) else 0
            lost_detail.append({"query": i, "ours": why_ours[i], "peer_path_keeps_margin": keeps,
                                "goal_branches": len(goals), "goal_branches_keeping_margin": clear})
        print(f"peer {i + 1}/{n}: {why} {dt:.2f} s", flush=True)
        peer_ok[i] = ok
        peer_why[why] = peer_why.get(why, 0) + 1
        if ok:
            peer_ms.append(dt * 1e3)
    lost = int(np.sum(peer_ok & ~ours_ok))
    # Batches: 256 targets against one scene, batched vs one by one, alternating order, medians. The targets as
    # picks are (their columns clear of the clutter, as the single queries'), and anywhere in the pick box (some
    # inside the clutter: those fall back to full or mesh-exact plans, which plan one by one either way).
    N = 256
    _, scene0 = problem(robot, spec, rng)
    lo, hi = np.asarray(spec.min), np.asarray(spec.max)
    from jaxplan.workspace import gripper_down

    Ts = clear_targets(spec, scene0, rng, N)
    T_any = gripper_down(rng.uniform(lo, hi, (N, 3)), rng.uniform(-np.pi, np.pi, N))
    pp.set_scene(scene0)

    first = pp.plan_approaches(Ts)  # untimed: warms the batch path; its modes are reported
    batch_modes = dict(Counter(r.mode for r in first))
    batch_modes_any = dict(Counter(r.mode for r in pp.plan_approaches(T_any)))

    def batch_vs_sequential(targets) -> tuple[float, float]:
        """Median seconds of the batch and of the same picks one by one: one untimed batch first (a set of targets
        the batch path has not served yet ran ~3x slower in its first call, measured), then four runs each,
        alternating."""
        pp.plan_approaches(targets)
        tb, ts = [], []
        for k in range(4):
            for which in ((0, 1) if k % 2 == 0 else (1, 0)):
                t = time.perf_counter()
                if which == 0:
                    pp.plan_approaches(targets)
                    tb.append(time.perf_counter() - t)
                else:
                    for T in targets:
                        pp.plan_approach(T)
                    ts.append(time.perf_counter() - t)
        return float(np.median(tb)), float(np.median(ts))

    tb, ts = batch_vs_sequential(Ts)
    tb_any, ts_any = batch_vs_sequential(T_any)
    # The same without the picks a full plan serves (or none does): those plan one by one either way.
    served_T = np.asarray([T for T, r in zip(Ts, first) if r.mode in ("grid", "direct", "repair")])
    tb_served, ts_served = batch_vs_sequential(served_T) if len(served_T) else (math.nan, math.nan)
    served = ms.get("grid", []) + ms.get("direct", [])
    fig = {
        "robot": robot.name,
        "queries": n,
        "scene_primitives_min": int(min(sizes)),
        "scene_primitives_max": int(max(sizes)),
        "capacity": pp.capacity,
        "warm_up_s": warm,
        "compiles_after_warmup": compiles,
        "compiled_after_warmup": counter.names,
        "modes": dict(modes),
        "success_rate": float(ours_ok.mean()),
        "success_rate_peer": float(peer_ok.mean()),
        "lost_solvable": lost,
        "lost_solvable_rate": lost / n,
        "lost_detail": lost_detail,
        "lost_solvable_with_margin": sum(d["peer_path_keeps_margin"] for d in lost_detail),
        "lost_goal_within_margin": sum(d["goal_branches_keeping_margin"] == 0 for d in lost_detail),
        "peer_outcomes": peer_why,
        "query_p50_ms": float(np.median(served)) if served else math.nan,
        "query_p95_ms": pct(served, 95),
        "served_phase_p50_ms": _phase_p50(phases),
        "direct_p50_ms": pct(ms.get("direct", []), 50),
        "grid_p50_ms": pct(ms.get("grid", []), 50),
        "repair_p50_ms": pct(ms.get("repair", []), 50),
        "full_plan_p50_ms": pct(ms.get("full_plan", []), 50),
        "failed_p50_ms": pct(ms.get("failed", []), 50),
        "peer_p50_ms": pct(peer_ms, 50),
        "peer_p95_ms": pct(peer_ms, 95),
        "retract_success_rate": retract_ok / max(1, int(ours_ok.sum())),
        "retract_p50_ms": pct(retract_ms, 50),
        "retract_modes": dict(retract_modes),
        "colliding_returned_exact": int(colliding),
        "tilt_max_deg": tilt,
        "batch_n": N,
        "batch_queries_per_s": N / tb,
        "sequential_queries_per_s": N / ts,
        "batch_speedup": ts / tb,
        "batch_modes": batch_modes,
        "batch_targets": "columns clear of the clutter (no box centred within 30 cm, as the single queries)",
        "batch_speedup_any_targets": ts_any / tb_any,
        "batch_any_queries_per_s": N / tb_any,
        "sequential_any_queries_per_s": N / ts_any,
        "batch_modes_any_targets": batch_modes_any,
        "batch_served_n": len(served_T),
        "batch_speedup_served": ts_served / tb_served,
        "batch_served_queries_per_s": len(served_T) / tb_served,
    }
    for k in ("success_rate", "success_rate_peer", "lost_solvable", "compiles_after_warmup", "query_p50_ms",
              "query_p95_ms", "full_plan_p50_ms", "repair_p50_ms", "peer_p50_ms", "colliding_returned_exact",
              "batch_speedup", "batch_speedup_served", "batch_speedup_any_targets"):
        print(f"{k:26s} {fig[k]}")
    return fig


__all__ = ["clear_targets", "cold_start", "default_grid", "peer_plan", "problem", "run"]
