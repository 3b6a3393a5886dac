"""`scripts/benchmark.py thesis`: thesis Table 5.1 and Fig 5.2 (§5.1) reproduced, and taken further.

    python scripts/benchmark.py thesis --json benchmarks/thesis.json [--trials 50] [--seed 0]
    python scripts/benchmark.py thesis --targets 200 --obstacles 10 --json benchmarks/thesis.json

Single case (default, ``--targets 0``), as in the thesis: UR10, start = the initial configuration, one
gripper-down target between the lattice points of the default workspace (so it matches no grid pose), no
obstacles, ``--trials`` trials per configuration, RRTConnect, 2.0 s allowed, one attempt per trial. Seven
configurations run side by side in one process (interleaved per trial, so machine load hits all alike):

* ``precomputed`` — `PickPlanner.plan_approach` with the default UR10 grid (thesis §4.4);
* ``joint_constraints`` — RRTConnect in 6-D joint space inside the thesis' joint restrictions (§4.2.3.2),
  collision checks only;
* ``unconstrained`` — the same inside the joint limits;
* ``orientation_rejection`` — as ``unconstrained``, but states with tilt > 1° are invalid (what MoveIt's
  path constraints amount to: sample, then reject);
* ``orientation_projected`` — OMPL's `ProjectedStateSpace` with the tool-vertical constraint (2 equations,
  analytic Jacobian), one validity call per projected state;
* ``constrained_by_construction`` — `plan_motion` on the tool-vertical chart, as the grid's fill-in uses
  it (straight chart segment first); ``constrained_by_construction_rrt`` — the same without the straight
  segment, so that RRTConnect itself is measured.

Every configuration gets the same target; the goal configuration comes from the same analytic IK
(`solve_ik`) with the branch nearest the start that is collision-free and inside that configuration's
bounds (on the tool-vertical chart for the chart planner, as `PickPlanner` selects it). Trial ``i`` uses
OMPL seed ``1 + seed + i`` (OMPL ignores seed 0). Wall time is measured around each planning call,
overruns of the time limit included. Every returned path is densified (≤ 1° joint steps) and its maximum
tool tilt and its collision status (sphere model, no margin) are measured.

Multi-target (``--targets N --obstacles K``): N random gripper-down targets in the default workspace
(random yaw), each with K random boxes clear of the target's column and of the start (and of the target's
chart configuration), one trial per target and configuration; ``orientation_projected`` runs on the first
min(N, 20) targets only (it spends its whole time limit and more on each). File names get the suffix
``_targets{N}_obstacles{K}`` (the JSON too: ``run`` re-points ``args.json``, which the dispatcher writes).

Outputs next to the JSON: ``thesis_fig5_2[suffix].png`` (planning-time box plot per configuration over
successful trials, log axis, like thesis Fig 5.2) and ``thesis_table5_1[suffix].md``.
"""

from __future__ import annotations

import dataclasses
import math
import textwrap
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

CONFIGS = (
    "precomputed",
    "joint_constraints",
    "unconstrained",
    "orientation_rejection",
    "orientation_projected",
    "constrained_by_construction",
    "constrained_by_construction_rrt",
)
THESIS = {
    "source": "thesis Table 5.1 (UR10, one target, no obstacles, 50 trials, MoveIt RRTConnect, 2.0 s, 1 attempt)",
    "trials": 50,
    "precomputed": 47,
    "joint_constraints": 48,
    "unconstrained": 46,
    "orientation_constraint": 6,
    "orientation_constraint_note": "all 6 successes used the full 2.0 s; mapped to orientation_rejection here",
}
THESIS_ROW = {"precomputed": 47, "joint_constraints": 48, "unconstrained": 46, "orientation_rejection": 6}
TILT_TOL_DEG = 1.0
PROJECTED_MAX_TARGETS = 20


@dataclasses.dataclass(frozen=True)
class Case:
    """One planning query: a gripper-down target and the scene around it."""

    T: np.ndarray
    """(4, 4) target tool pose in the world."""
    scene: object
    """`jaxplan.Scene`."""


@dataclasses.dataclass
class Trial:
    success: bool
    time_s: float
    path: np.ndarray | None = None
    note: str = ""
    """Short category: the planner's message, `PickResult.mode`, ..."""
    evals: int = 0
    """Constraint evaluations (``orientation_projected``)."""


# --------------------------------------------------------------------------------------------------
# Goal configurations (the same analytic IK for everyone)


def _goal(robot, scene, T, q_ref, lo, hi, check, chart=None) -> np.ndarray | None:
    """The IK branch nearest ``q_ref`` (max-norm) inside ``[lo, hi]`` that ``check`` accepts; on ``chart``
    (aligned to its 2π-branch, as `PickPlanner.target_config`) when one is given."""
    from jaxplan.ik import select_branch, solve_ik
    from jaxplan.planning.chart import align_to_chart
    from jaxplan.planning.checker import states_valid

    qs, valid = solve_ik(robot, T[None], q_ref)
    valid = np.asarray(valid)
    if chart is not None:
        qs, on = align_to_chart(robot, chart, qs)
        valid = valid & np.asarray(on)
    qs = np.asarray(qs, np.float32)
    free = states_valid(robot, scene, qs[0], check)[None]
    q, found = select_branch(qs, valid & free, np.asarray(q_ref, np.float32), lo, hi)
    return np.asarray(q, np.float64)[0] if bool(np.asarray(found)[0]) else None


# --------------------------------------------------------------------------------------------------
# The planners under test


def _plan_joint(robot, scene, q0, qg, lo, hi, check, time_limit, seed) -> Trial:
    """RRTConnect in 6-D joint space through the project's OMPL adapter (one batched check per edge)."""
    from jaxplan.planning.checker import states_valid
    from jaxplan.planning.ompl import plan
    from jaxplan.planning.params import PlannerConfig

    cfg = PlannerConfig(planner="RRTConnect", time_limit=time_limit, attempts=1, repeats=1, simplify=True,
                        resolution=math.radians(1.0), seed=seed, try_direct=False)
    t = time.perf_counter()
    res = plan(q0, qg, np.asarray(lo, np.float64), np.asarray(hi, np.float64),
               lambda Q: states_valid(robot, scene, Q, check), cfg)
    return Trial(res.success, time.perf_counter() - t, res.path, res.message)


def _tool_down_fj(robot, q):
    """Constraint value and Jacobian for one ``q (6,)``: the x, y components of the tool z axis ``(2,)`` and
    their derivatives ``(2, 6)``, d z_tool / d q_i = ω_i × z_tool with ω_i the joint axis in the world."""
    import jax.numpy as jnp

    from jaxplan.kinematics import jacobian_soa

    tool, J = jacobian_soa(robot, q[:, None])
    R = tool[0]
    z = jnp.stack([R[2], R[5], R[8]])[:, 0]  # (3,)
    w = J[3:, :, 0]  # (3, dof) joint axes
    dz = jnp.cross(w.T, z[None, :]).T  # (3, dof)
    return z[:2], dz[:2]


_FJ = None


def _fj():
    global _FJ
    if _FJ is None:
        import jax

        _FJ = jax.jit(_tool_down_fj)
    return _FJ


def _tool_down_constraint(robot):
    """``ob.Constraint`` (ambient 6, co-dimension 2): tool z = world −z. f and J come from one jitted call,
    cached for the last ``x`` (OMPL's Newton projection asks for both at the same point)."""
    import jax.numpy as jnp
    from ompl import base as ob

    fj = _fj()

    class ToolDown(ob.Constraint):
        def __init__(self):
            super().__init__(6, 2)
            self._x = None
            self.calls = 0

        def _eval(self, x):
            x = np.asarray(x, np.float64)
            if self._x is None or not np.array_equal(x, self._x):
                self.calls += 1
                f, J = fj(robot, jnp.asarray(x, jnp.float32))
                self._x, self._f, self._J = x.copy(), np.asarray(f, np.float64), np.asarray(J, np.float64)

        def function(self, x, out):  # noqa: D102 - OMPL API
            self._eval(x)
            out[:] = self._f

        def jacobian(self, x, out):  # noqa: D102 - OMPL API
            self._eval(x)
            out[:, :] = self._J

    return ToolDown()


def _plan_projected(robot, scene, q0, qg, check, time_limit, seed) -> Trial:
    """RRTConnect on OMPL's `ProjectedStateSpace` (6-D joints, tool-vertical constraint), one validity call
    per state; the solution is interpolated on the manifold (`PathGeometric.interpolate`)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from jaxplan.planning.checker import states_valid

    previous = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # the reseed logs an error once seeds were handed out; it still applies
    try:
        ou.RNG.setSeed(int(seed))
    finally:
        ou.setLogLevel(ou.LOG_WARN)
    try:
        rvss = ob.RealVectorStateSpace(6)
        b = ob.RealVectorBounds(6)
        for i in range(6):
            b.setLow(i, float(robot.lower[i]))
            b.setHigh(i, float(robot.upper[i]))
        rvss.setBounds(b)
        con = _tool_down_constraint(robot)
        css = ob.ProjectedStateSpace(rvss, con)
        csi = ob.ConstrainedSpaceInformation(css)
        ss = og.SimpleSetup(csi)

        def valid(state) -> bool:
            q = np.array([[state[i] for i in range(6)]], np.float32)
            return bool(states_valid(robot, scene, q, check)[0])

        ss.setStateValidityChecker(valid)
        s, g = css.allocState(), css.allocState()
        s.copy([float(v) for v in q0])
        g.copy([float(v) for v in qg])
        if not (con.isSatisfied(np.asarray(q0, np.float64)) and con.isSatisfied(np.asarray(qg, np.float64))):
            return Trial(False, 0.0, None, "start or goal violates the constraint")
        ss.setStartAndGoalStates(s, g)
        ss.setPlanner(og.RRTConnect(csi))
        ss.setup()
        t = time.perf_counter()
        status = ss.solve(float(time_limit))
        ok = status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION and ss.haveExactSolutionPath()
        path = None
        if ok:
            pg = ss.getSolutionPath()
            pg.interpolate()
            path = np.array([[st[i] for i in range(6)] for st in pg.getStates()], np.float64)
        dt = time.perf_counter() - t
        return Trial(bool(ok), dt, path, "ok" if ok else f"no solution in {time_limit:g} s", con.calls)
    finally:
        ou.setLogLevel(previous)


def _plan_chart(robot, scene, chart, q0, qg, time_limit, seed, try_direct) -> Trial:
    from jaxplan.planning.motion import plan_motion
    from jaxplan.planning.params import CheckParams, PlannerConfig

    cfg = PlannerConfig(time_limit=time_limit, attempts=1, repeats=1)
    t = time.perf_counter()
    path, _ = plan_motion(robot, scene, CheckParams(margin=0.01), cfg, chart, np.asarray(q0, np.float32),
                          np.asarray(qg, np.float32),
                          None, None, None, seed, try_direct=try_direct)
    return Trial(path is not None, time.perf_counter() - t, path, "ok" if path is not None else "no solution")


def _plan_precomputed(robot, grid, scene, T, time_limit, seed) -> Trial:
    from jaxplan.pick import PickParams, PickPlanner
    from jaxplan.planning.params import PlannerConfig

    pp = PickPlanner(robot, grid, scene, PickParams(seed=seed, full=PlannerConfig(time_limit=time_limit, attempts=1,
                                                                                   repeats=1)))
    t = time.perf_counter()
    res = pp.plan_approach(T)
    return Trial(res.success, time.perf_counter() - t, res.path, res.mode)


# --------------------------------------------------------------------------------------------------
# Cases


def _single_case(robot, spec):
    """The thesis' single query: half a lattice step off a lattice point near the middle of the box (in x, y
    and z), yaw 0.6 rad (the grid has yaws 0 and π/2), no obstacles."""
    import jaxplan
    from jaxplan.workspace import gripper_down

    lo, hi = np.asarray(spec.min, float), np.asarray(spec.max, float)
    step = np.array([spec.step_xy, spec.step_xy, spec.step_z])
    n = np.floor((hi - lo) / step + 1e-9).astype(int) + 1
    p = lo + step * (n // 2) + step / 2
    yaw = 0.6
    T = gripper_down(p[None], np.array([yaw]))[0]
    return Case(T, jaxplan.Scene.build()), {"position": p.tolist(), "yaw": yaw, "T_world_tool": T.tolist(),
                                           "lattice_offset": (step / 2).tolist(), "grid_yaws": spec.yaws().tolist()}


def _random_cases(robot, spec, n, k, rng):
    """``n`` random gripper-down targets in the workspace box (random yaw), each with ``k`` random boxes
    (half extents 5–15 cm) around the robot, none within 0.35 m (xy) of the target, none touching the start
    configuration or the target's chart configuration (5 cm margin)."""
    from jaxplan.clutter import random_box_scene
    from jaxplan.planning.chart import chart_for
    from jaxplan.planning.params import CheckParams
    from jaxplan.scene import Scene, bucket
    from jaxplan.workspace import gripper_down

    chart = chart_for(robot, robot.q_initial)
    lo, hi = np.asarray(spec.min, float), np.asarray(spec.max, float)
    q0 = np.asarray(robot.q_initial, np.float64)
    free = CheckParams(tilt_tol_deg=180.0, restricted=True, margin=0.0)
    cap = {"box": bucket(k)}
    cases = []
    for _ in range(n):
        T = gripper_down(rng.uniform(lo, hi)[None], rng.uniform(-np.pi, np.pi, 1))[0]
        qg = _goal(robot, Scene.build(), T, q0, robot.restrict_lower, robot.restrict_upper, free, chart)
        keep = np.stack([q0] + ([qg] if qg is not None else []))
        scene = random_box_scene(robot, rng, k, T[:2, 3], half=(0.05, 0.15), keep_clear=keep, capacity=cap["box"])
        cases.append(Case(T, scene))
    return cases


# --------------------------------------------------------------------------------------------------
# Driver


def _stats(robot, scene_of, trials: list[tuple[int, Trial]]) -> dict:
    from jaxplan.planning.checker import path_tilt_deg, paths_valid
    from jaxplan.planning.params import CheckParams

    ok = [(i, t) for i, t in trials if t.success]
    times = np.array([t.time_s for _, t in ok])
    lengths, tilts, clear = [], [], 0
    collide = CheckParams(tilt_tol_deg=180.0, restricted=False, margin=0.0)
    for i, t in ok:
        P = np.asarray(t.path, np.float64)
        lengths.append(float(np.sum(np.linalg.norm(np.diff(P, axis=0), axis=1))) if len(P) > 1 else 0.0)
        L = np.asarray([len(P)])
        tilts.append(float(path_tilt_deg(robot, P[None], L, 1.0)[0]))
        clear += bool(paths_valid(robot, scene_of(i), P[None].astype(np.float32), L, collide)[0])

    def q(a, p):
        return float(np.percentile(a, p)) if len(a) else None

    all_t = np.array([t.time_s for _, t in trials])
    max_tilt = float(max(tilts)) if tilts else None
    return {
        "successes": len(ok),
        "trials": len(trials),
        "time_p50_s": q(times, 50),
        "time_p25_s": q(times, 25),
        "time_p75_s": q(times, 75),
        "time_all_p50_s": q(all_t, 50),
        "time_all_max_s": float(all_t.max()) if len(all_t) else None,
        "path_length_p50": q(np.array(lengths), 50),
        "max_tilt_deg": max_tilt,
        "tilt_ok": None if max_tilt is None else bool(max_tilt <= TILT_TOL_DEG),
        "paths_tilt_ok": int(sum(x <= TILT_TOL_DEG for x in tilts)),
        "paths_collision_free": clear,
        "times_s": times.tolist(),
        "outcomes": {k: sum(t.note == k for _, t in trials) for k in sorted({t.note for _, t in trials})},
        **({"constraint_evaluations_p50": float(np.median([t.evals for _, t in trials]))}
           if any(t.evals for _, t in trials) else {}),
    }


def _warm_up(robot, scene):
    """Compile the checker for every padded batch size it will see (64 … 16384), not timed."""
    from jaxplan.planning.checker import CHUNK, states_valid
    from jaxplan.planning.params import CheckParams

    q = np.asarray(robot.q_initial, np.float32)[None]
    n = 64
    while n <= CHUNK:
        states_valid(robot, scene, np.repeat(q, n, 0), CheckParams())
        n *= 2


def compare(robot, grid, cases: list[Case], *, seed: int = 0, time_limit: float = 2.0, projected_cases: int | None = None,
            warm_up: bool = True, progress=print) -> dict:
    """Run every configuration on every case (``trials`` = len(cases); a case may repeat) and return
    ``{"configs": {NAME: stats}}``."""
    from jaxplan.planning.chart import chart_for
    from jaxplan.planning.params import CheckParams

    q0 = np.asarray(robot.q_initial, np.float64)
    chart = chart_for(robot, robot.q_initial)
    checks = {
        "joint_constraints": (CheckParams(tilt_tol_deg=180.0, restricted=True, margin=0.01), robot.restrict_lower,
                              robot.restrict_upper),
        "unconstrained": (CheckParams(tilt_tol_deg=180.0, restricted=False, margin=0.01), robot.lower, robot.upper),
        "orientation_rejection": (CheckParams(tilt_tol_deg=TILT_TOL_DEG, restricted=False, margin=0.01), robot.lower,
                                  robot.upper),
    }
    chart_check = CheckParams(tilt_tol_deg=TILT_TOL_DEG, restricted=True, margin=0.01)
    n_proj = len(cases) if projected_cases is None else min(projected_cases, len(cases))
    if warm_up:
        t = time.perf_counter()
        _warm_up(robot, cases[0].scene)
        # one untimed round of everything on the first case (jit caches, OMPL imports)
        _round(robot, grid, chart, checks, chart_check, q0, cases[0], 0, seed + 10_000, min(time_limit, 0.5), n_proj > 0)
        progress(f"warm-up {time.perf_counter() - t:.1f} s")
    results: dict[str, list[tuple[int, Trial]]] = {c: [] for c in CONFIGS}
    goals_missing = {c: 0 for c in CONFIGS}
    for i, case in enumerate(cases):
        out = _round(robot, grid, chart, checks, chart_check, q0, case, i, seed, time_limit, i < n_proj)
        for name, tr in out.items():
            results[name].append((i, tr))
            goals_missing[name] += tr.note == "no goal configuration"
        progress(f"trial {i + 1}/{len(cases)}: " + " ".join(
            f"{n[:14]}={'ok' if tr.success else '--'}{tr.time_s * 1e3:.0f}ms" for n, tr in out.items()))
    configs = {}
    for name in CONFIGS:
        configs[name] = _stats(robot, lambda i: cases[i].scene, results[name])
        configs[name]["no_goal_configuration"] = goals_missing[name]
    configs["orientation_projected"]["note"] = (
        f"run on {n_proj} of {len(cases)} cases (time budget)" if n_proj < len(cases) else "run on every case")
    return {"configs": configs}


def _round(robot, grid, chart, checks, chart_check, q0, case: Case, i: int, seed: int, time_limit: float,
           projected: bool) -> dict[str, Trial]:
    """Every configuration once on ``case`` with OMPL seed ``1 + seed + i``."""
    s = 1 + seed + i
    out: dict[str, Trial] = {}
    out["precomputed"] = _plan_precomputed(robot, grid, case.scene, case.T, time_limit, s)
    goals = {}
    for name, (check, lo, hi) in checks.items():
        goals[name] = qg = _goal(robot, case.scene, case.T, q0, lo, hi, check)
        out[name] = (_plan_joint(robot, case.scene, q0, qg, lo, hi, check, time_limit, s) if qg is not None
                     else Trial(False, 0.0, None, "no goal configuration"))
    if projected:
        check, qg = checks["orientation_rejection"][0], goals["orientation_rejection"]
        out["orientation_projected"] = (_plan_projected(robot, case.scene, q0, qg, check, time_limit, s)
                                        if qg is not None else Trial(False, 0.0, None, "no goal configuration"))
    qc = _goal(robot, case.scene, case.T, q0, robot.restrict_lower, robot.restrict_upper, chart_check, chart)
    for name, direct in (("constrained_by_construction", True), ("constrained_by_construction_rrt", False)):
        out[name] = (_plan_chart(robot, case.scene, chart, q0, qc, time_limit, s, direct) if qc is not None
                     else Trial(False, 0.0, None, "no goal configuration"))
    return out


# --------------------------------------------------------------------------------------------------
# Outputs


def _figure(fig: dict, path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(fig["configs"])
    data = [np.asarray(fig["configs"][n]["times_s"], float) * 1e3 for n in names]
    labels = [textwrap.fill(n.replace("_", " "), 16) + f"\n{fig['configs'][n]['successes']}/{fig['configs'][n]['trials']}"
              for n in names]
    f, ax = plt.subplots(figsize=(11, 5))
    pos = [i + 1 for i, d in enumerate(data) if len(d)]
    if pos:
        ax.boxplot([d for d in data if len(d)], positions=pos, widths=0.5, showfliers=True)
    for i, d in enumerate(data):
        if not len(d):
            ax.text(i + 1, 0.5, "no success", ha="center", va="center", rotation=90, transform=ax.get_xaxis_transform(),
                    color="0.4")
    ax.set_xticks(range(1, len(names) + 1), labels, fontsize=8)
    ax.set_xlim(0.4, len(names) + 0.6)
    ax.set_yscale("log")
    ax.set_ylabel("planning time of successful plans [ms]")
    ax.set_title(title, fontsize=10)
    ax.grid(True, axis="y", which="both", alpha=0.3)
    f.tight_layout()
    f.savefig(path, dpi=120)
    plt.close(f)


def _fmt(x, scale=1.0, nd=1):
    return "–" if x is None else f"{x * scale:.{nd}f}"


def _table(fig: dict, command: str, multi: bool) -> str:
    head = ("| configuration | ours successes/trials | thesis successes/50 | time p50 [ms] | time IQR [ms] "
            "| path length [rad] | max tilt [deg] | tilt ≤ 1° |")
    rows = [head, "|" + "---|" * 8]
    for name, c in fig["configs"].items():
        thesis = "–" if multi else str(THESIS_ROW.get(name, "–"))
        iqr = "–" if c["time_p25_s"] is None else f"{c['time_p25_s'] * 1e3:.1f}–{c['time_p75_s'] * 1e3:.1f}"
        ok = "–" if c["tilt_ok"] is None else ("yes" if c["tilt_ok"] else f"no ({c['paths_tilt_ok']}/{c['successes']} paths)")
        rows.append(f"| `{name}` | {c['successes']}/{c['trials']} | {thesis} | {_fmt(c['time_p50_s'], 1e3)} | {iqr} "
                    f"| {_fmt(c['path_length_p50'], nd=2)} | {_fmt(c['max_tilt_deg'], nd=2)} | {ok} |")
    rows.append("")
    rows.append(f"Reproduce: `{command}`")
    return "\n".join(rows) + "\n"


def _command(args, multi: bool) -> str:
    json_arg = getattr(args, "_thesis_json_arg", args.json)
    cmd = "python scripts/benchmark.py thesis"
    cmd += f" --targets {args.targets} --obstacles {args.obstacles}" if multi else f" --trials {args.trials}"
    cmd += f" --seed {args.seed}"
    if json_arg is not None:
        cmd += f" --json {json_arg}"
    return cmd


def run(args, *, grid=None, time_limit: float = 2.0, target: np.ndarray | None = None, warm_up: bool = True) -> dict:
    """The dispatcher's entry point. Keyword overrides (for tests): ``grid`` (a `CellGrid`, default the
    stored default UR10 grid), ``time_limit`` [s], ``target`` (4, 4) for the single case, ``warm_up``."""
    from bench_online import default_grid

    import jaxplan

    robot_name = getattr(args, "robot", "ur10")
    robot, spec = jaxplan.load_robot(robot_name), jaxplan.default_workspace(robot_name)
    if grid is None:
        _, _, grid = default_grid(robot_name)
    multi = bool(args.targets)
    suffix = f"_targets{args.targets}_obstacles{args.obstacles}" if multi else ""
    if not hasattr(args, "_thesis_json_arg"):
        args._thesis_json_arg = args.json
    t0 = time.perf_counter()
    if multi:
        rng = np.random.default_rng(args.seed)
        cases = _random_cases(robot, spec, args.targets, args.obstacles, rng)
        info = {"targets": args.targets, "obstacles": args.obstacles, "seed": args.seed,
                "sampling": "uniform in the default workspace box, yaw uniform in (-pi, pi); boxes half extents "
                            "0.05-0.15 m in x [-1.2, 1.2], y [-1.4, 0.8], z [0, 1.4], >= 0.35 m (xy) from the target"}
        res = compare(robot, grid, cases, seed=args.seed, time_limit=time_limit,
                      projected_cases=PROJECTED_MAX_TARGETS, warm_up=warm_up)
    else:
        case, info = _single_case(robot, spec)
        if target is not None:
            T = np.asarray(target, np.float64)
            case, info = Case(T, case.scene), {"T_world_tool": T.tolist()}
        d = np.linalg.norm(grid.poses[:, :3, 3] - case.T[:3, 3], axis=1)
        info["nearest_grid_pose_m"] = float(d.min())
        res = compare(robot, grid, [case] * args.trials, seed=args.seed, time_limit=time_limit, warm_up=warm_up)
    command = _command(args, multi)
    fig = {
        **res,
        "thesis": THESIS,
        "target": info,
        "multi": multi,
        "time_limit_s": time_limit,
        "attempts": 1,
        "planner": "RRTConnect",
        "grid": {"name": grid.name, "cells": len(grid), "ok": int(grid.ok.sum())},
        "seeds": f"OMPL seed 1 + {args.seed} + trial",
        "wall_s": time.perf_counter() - t0,
        "command": command,
    }
    out_dir = Path(args.json).parent if args.json is not None else ROOT / "benchmarks"
    out_dir.mkdir(parents=True, exist_ok=True)
    if multi and args.json is not None and not Path(args.json).stem.endswith(suffix):
        args.json = Path(args.json).with_name(Path(args.json).stem + suffix + Path(args.json).suffix)
    png = out_dir / f"thesis_fig5_2{suffix}.png"
    title = (f"{robot.name}, {args.targets} random targets, {args.obstacles} boxes each" if multi else
             f"{robot.name}, thesis §5.1 single target, {args.trials} trials") + f", RRTConnect {time_limit:g} s, 1 attempt"
    _figure(fig, png, title)
    md = out_dir / f"thesis_table5_1{suffix}.md"
    md.write_text(_table(fig, command, multi))
    fig["figure"], fig["table"] = str(png), str(md)
    print(md.read_text())
    return fig


if __name__ == "__main__":  # pragma: no cover - use scripts/benchmark.py thesis
    raise SystemExit("run: python scripts/benchmark.py thesis --json benchmarks/thesis.json")
