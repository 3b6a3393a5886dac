"""The figures of one configuration over its trials: successes, time quantiles, path length, tool tilt and
collision status of every returned path (densified, sphere model with the robot's clearance margin: the
dense check needs a margin above the spheres' coverage bound to bound the motion between samples)."""

from __future__ import annotations

import numpy as np

from jaxplan.bench.thesis.configs import TILT_TOL_DEG
from jaxplan.bench.thesis.planners import Trial


def stats(robot, scene_of, trials: list[tuple[int, Trial]]) -> dict:
    """Figures over ``trials`` ``[(case index, Trial), ...]``; ``scene_of(i)`` is case ``i``'s scene."""
    from jaxplan.planning.checker import path_tilt_deg, paths_valid
    from jaxplan.planning.params import CheckParams

    ok = [(i, t) for i, t in trials if t.success]
    times = np.array([t.time_s for _, t in ok])
    lengths, tilts, clear = [], [], 0
    collide = CheckParams(tilt_tol_deg=180.0, restricted=False)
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


__all__ = ["stats"]
