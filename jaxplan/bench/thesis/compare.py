"""Every configuration on every case, interleaved per trial (so machine load hits all alike), with the same
goal configuration selection and OMPL seed ``1 + seed + trial`` for all."""

from __future__ import annotations

import time

import numpy as np

from jaxplan.bench.thesis.cases import Case
from jaxplan.bench.thesis.configs import CONFIGS, TILT_TOL_DEG
from jaxplan.bench.thesis.goals import goal
from jaxplan.bench.thesis.planners import NO_GOAL, Trial, no_goal, plan_chart, plan_joint, plan_precomputed
from jaxplan.bench.thesis.projected import plan_projected
from jaxplan.bench.thesis.stats import stats


def warm_up_checker(robot, scene) -> None:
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
        warm_up_checker(robot, cases[0].scene)
        # one untimed round of everything on the first case (jit caches, OMPL imports)
        one_round(robot, grid, chart, checks, chart_check, q0, cases[0], 0, seed + 10_000, min(time_limit, 0.5),
                  n_proj > 0)
        progress(f"warm-up {time.perf_counter() - t:.1f} s")
    results: dict[str, list[tuple[int, Trial]]] = {c: [] for c in CONFIGS}
    goals_missing = {c: 0 for c in CONFIGS}
    for i, case in enumerate(cases):
        out = one_round(robot, grid, chart, checks, chart_check, q0, case, i, seed, time_limit, i < n_proj)
        for name, tr in out.items():
            results[name].append((i, tr))
            goals_missing[name] += tr.note == NO_GOAL
        progress(f"trial {i + 1}/{len(cases)}: " + " ".join(
            f"{n[:14]}={'ok' if tr.success else '--'}{tr.time_s * 1e3:.0f}ms" for n, tr in out.items()))
    configs = {}
    for name in CONFIGS:
        configs[name] = stats(robot, lambda i: cases[i].scene, results[name])
        configs[name]["no_goal_configuration"] = goals_missing[name]
    configs["orientation_projected"]["note"] = (
        f"run on {n_proj} of {len(cases)} cases (time budget)" if n_proj < len(cases) else "run on every case")
    return {"configs": configs}


def one_round(robot, grid, chart, checks, chart_check, q0, case: Case, i: int, seed: int, time_limit: float,
              projected: bool) -> dict[str, Trial]:
    """Every configuration once on ``case`` with OMPL seed ``1 + seed + i``."""
    s = 1 + seed + i
    out: dict[str, Trial] = {}
    out["precomputed"] = plan_precomputed(robot, grid, case.scene, case.T, time_limit, s)
    goals = {}
    for name, (check, lo, hi) in checks.items():
        goals[name] = qg = goal(robot, case.scene, case.T, q0, lo, hi, check)
        out[name] = (plan_joint(robot, case.scene, q0, qg, lo, hi, check, time_limit, s) if qg is not None
                     else no_goal())
    if projected:
        check, qg = checks["orientation_rejection"][0], goals["orientation_rejection"]
        out["orientation_projected"] = (plan_projected(robot, case.scene, q0, qg, check, time_limit, s)
                                        if qg is not None else no_goal())
    qc = goal(robot, case.scene, case.T, q0, robot.restrict_lower, robot.restrict_upper, chart_check, chart)
    for name, direct in (("constrained_by_construction", True), ("constrained_by_construction_rrt", False)):
        out[name] = (plan_chart(robot, case.scene, chart, q0, qc, time_limit, s, direct) if qc is not None
                     else no_goal())
    return out


__all__ = ["compare", "one_round", "warm_up_checker"]
