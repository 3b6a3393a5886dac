"""`jaxplan bench timing` (`scripts/benchmark.py timing`): our time parameterisation vs TOPP-RA (toppra) and Ruckig, same paths.

Paths, per shipped robot, from a small grid computed in the run (48 gripper-down poses):

* ``pick``: what `PickPlanner.plan_approach` returns for a target a few cm from a cell, in a random box
  scene: the stored approach + the short online motion, one sharp corner at the join;
* ``multi``: OMPL-like paths: a few straight segments on the tool-vertical chart between random via
  points (what RRTConnect + simplification returns there), realized as the planner does, kept if valid.

Per path: (a) ``ours`` = `jaxplan.timing.parameterize` as the planner calls it (stops at corners
sharper than 10°); (b) ``blend`` = `jaxplan.timing.blend` within ``--deviation`` rad, re-checked for
collision and tilt with the planner's checker (falls back to the unblended path if that fails), then
`parameterize`; (c) ``toppra`` = TOPP-RA with `JointVelocityConstraint` + `JointAccelerationConstraint`
on a cubic `SplineInterpolator` through the same waypoints (arc-length knots, clamped ends),
`ParametrizeConstAccel`; its spline's deviation from the polyline is reported; (c') toppra on the
blended path (same smooth geometry as ours). Same limits (`robot.velocity`, `robot.acceleration`).
Each method is warmed, then timed in alternating order; medians.

Jerk: neither robot.toml has ``[limits] jerk``; the run assumes ``--jerk-factor`` × acceleration [rad/s³].
Ruckig (time-optimal jerk-limited rest-to-rest, phase-synchronised = straight line) is the reference
on straight joint-space segments (the ends of each path piece); ours with ``jerk=`` on the same segments,
and on the pick/multi paths raw and blended (relative to the jerk-free timing).
"""

from __future__ import annotations

import dataclasses
import math
import statistics
import time

import numpy as np

from jaxplan.bench.common import alternating

REPEATS = 5
SWEEP = (0.005, 0.01, 0.02, 0.05)
"""Blend deviations [rad] of the sweep (duration gain and re-check acceptance)."""


def _timed(fn, repeats: int = REPEATS) -> tuple[object, float]:
    out = fn()  # warm
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return out, statistics.median(ts) * 1e3


def _poly_distance(X: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Euclidean distance of each point ``X (M, dof)`` to the polyline ``W (T, dof)``, in chunks."""
    A, D = W[:-1], np.diff(W, axis=0)
    L2 = np.maximum(np.einsum("kj,kj->k", D, D), 1e-300)
    out = np.empty(len(X))
    for i in range(0, len(X), 512):
        R = X[i : i + 512, None, :] - A[None]
        t = np.clip(np.einsum("mkj,kj->mk", R, D) / L2, 0.0, 1.0)
        out[i : i + 512] = np.linalg.norm(R - t[..., None] * D[None], axis=-1).min(axis=1)
    return out


def _toppra(W: np.ndarray, vmax: np.ndarray, amax: np.ndarray):
    """TOPP-RA on a clamped cubic spline through ``W``; returns (duration, trajectory, spline)."""
    import toppra
    import toppra.algorithm as ta
    import toppra.constraint as tc

    keep = np.r_[True, np.linalg.norm(np.diff(W, axis=0), axis=1) > 1e-9]
    W = W[keep]
    ss = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(W, axis=0), axis=1))])
    path = toppra.SplineInterpolator(ss, W, bc_type="clamped")
    cons = [tc.JointVelocityConstraint(np.c_[-vmax, vmax]), tc.JointAccelerationConstraint(np.c_[-amax, amax])]
    traj = ta.TOPPRA(cons, path, parametrizer="ParametrizeConstAccel").compute_trajectory()
    return (traj.duration if traj is not None else math.nan), traj, path


def _toppra_limit_ratio(traj, vmax, amax) -> float:
    if traj is None:
        return math.nan
    ts = np.linspace(0.0, traj.duration, 2001)
    return float(max((np.abs(traj(ts, 1)) / vmax).max(), (np.abs(traj(ts, 2)) / amax).max()))


def _ruckig(q0: np.ndarray, q1: np.ndarray, vmax, amax, jmax, sync: str) -> float:
    from ruckig import InputParameter, Result, Ruckig, Synchronization, Trajectory

    dof = len(q0)
    inp = InputParameter(dof)
    inp.current_position, inp.target_position = q0.tolist(), q1.tolist()
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0] * dof
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = vmax.tolist(), amax.tolist(), jmax.tolist()
    inp.synchronization = getattr(Synchronization, sync)
    traj = Trajectory(dof)
    res = Ruckig(dof).calculate(inp, traj)
    return traj.duration if res in (Result.Working, Result.Finished) else math.nan


# --------------------------------------------------------------------------------------------------
# paths


def _small_spec(robot):
    from jaxplan.workspace import WorkspaceSpec

    if robot.name == "ur10":  # the 48-pose test grid (tests/conftest.py)
        lo, hi = (0.35, -0.8, 0.0), (0.56, -0.66, 0.14)
    else:  # FANUC: the same box scaled by 1.4 (as its default workspace is the UR10's scaled)
        lo, hi = (0.49, -1.12, 0.0), (0.70, -0.98, 0.14)
    return WorkspaceSpec(name="bench_timing", min=lo, max=hi, step_xy=0.07, step_z=0.14)


def _valid(robot, scene, path: np.ndarray, check) -> bool:
    """The planner's dense collision + tool-tilt check of one path."""
    from jaxplan.planning.checker import paths_valid

    P = np.asarray(path, np.float32)[None]
    return bool(paths_valid(robot, scene, P, np.array([len(path)], np.int32), check)[0])


def _windows_valid(robot, scene, b, check) -> bool:
    """Re-check only the blend windows (outside them the blended path is the already checked input)."""
    from jaxplan.planning.checker import paths_valid

    if not b.windows:
        return True
    parts = [b.path[i0 : i1 + 1] for i0, i1 in b.windows]
    P = np.zeros((len(parts), max(len(q) for q in parts), b.path.shape[1]), np.float32)
    for k, q in enumerate(parts):
        P[k, : len(q)], P[k, len(q) :] = q, q[-1]
    return bool(paths_valid(robot, scene, P, np.array([len(q) for q in parts], np.int32), check).all())


def _paths(robot, n_pick: int, n_multi: int, seed: int):
    """``[(kind, waypoints, segments, scene), ...]`` and the planner (for its checker)."""
    from jaxplan.clutter import random_box_scene
    from jaxplan.grid import GridParams, compute_grid
    from jaxplan.pick import PickParams, PickPlanner
    from jaxplan.planning.chart import from_joints, realize, to_joints
    from jaxplan.planning.params import PlannerConfig
    from jaxplan.workspace import gripper_down

    grid = compute_grid(robot, _small_spec(robot), GridParams(planner=PlannerConfig(time_limit=0.5, attempts=2), seed=3))
    # The stored approach + short online motion as the planner finds it, not yet blended (the benchmark blends it):
    # without the straight shortcut and the warp, which serve most picks directly (none of 20 tries was a grid pick).
    pp = PickPlanner(robot, grid, params=PickParams(shortcut=False, warp=False, blend=0.0))
    rng = np.random.default_rng(seed)
    ok = np.nonzero(grid.ok)[0]
    out = []
    tries = 0
    while sum(k == "pick" for k, *_ in out) < n_pick and tries < 4 * n_pick:
        tries += 1
        c = int(rng.choice(ok))
        p = grid.poses[c, :3, 3].astype(np.float64) + np.r_[rng.uniform(-0.06, 0.06, 2), 0.0]
        yaw = math.atan2(grid.poses[c, 1, 0], grid.poses[c, 0, 0]) + rng.uniform(-0.3, 0.3)
        T = gripper_down(p[None], np.array([yaw]))[0]
        pp.set_scene(random_box_scene(robot, rng, 6, T[:2, 3], capacity=8))
        res = pp.plan_approach(T)
        if res.success and res.mode == "grid":
            out.append(("pick", res.path.astype(np.float64), res.segments, pp.scene))
    res_rad = math.radians(pp.params.check.resolution_deg)
    tries = 0
    while sum(k == "multi" for k, *_ in out) < n_multi and tries < 6 * n_multi:
        tries += 1
        c = int(rng.choice(ok))
        q0, q1 = np.asarray(robot.q_initial, np.float64), grid.q[c].astype(np.float64)
        u0, u1 = (np.asarray(from_joints(robot, pp.chart, q.astype(np.float32)), np.float64) for q in (q0, q1))
        m = int(rng.integers(1, 4))  # via points
        f = np.sort(rng.uniform(0.15, 0.85, m))
        via = u0 + f[:, None] * (u1 - u0) + rng.normal(0.0, 0.25, (m, 4)) * np.abs(u1 - u0).max()
        corners = np.asarray(to_joints(robot, pp.chart, np.concatenate([u0[None], via, u1[None]]).astype(np.float32)))
        corners = corners.astype(np.float64)
        corners[0], corners[-1] = q0, q1
        W = realize(robot, pp.chart, corners[None], res_rad)[0].astype(np.float64)
        scene = random_box_scene(robot, rng, 6, grid.poses[c, :2, 3], capacity=8)
        pp.set_scene(scene)
        if np.all(np.isfinite(W)) and _valid(robot, scene, W, pp.params.check):
            out.append(("multi", W, [(0, "path")], scene))
    return out, pp


# --------------------------------------------------------------------------------------------------


def _blend_and_time(W, seg, delta, vmax, amax, names, online):
    from jaxplan.timing import blend, parameterize

    b = blend(W, delta, seg)
    return parameterize(b.path, vmax, amax, names, b.segments, **online)


def _bench_robot(robot, args) -> tuple[dict, list]:
    from jaxplan.planning.checker import path_tilt_deg
    from jaxplan.timing import blend, parameterize

    vmax = np.asarray(robot.velocity, np.float64)
    amax = np.asarray(robot.acceleration, np.float64)
    jmax = args.jerk_factor * amax
    names = robot.joint_names
    delta = args.deviation
    online = dict(max_step=0.05, min_pieces=32)  # as PickPlanner._finish calls it
    paths, pp = _paths(robot, args.paths, args.paths, args.seed)
    rows = []
    for kind, W, seg, scene in paths:
        b = blend(W, delta, seg)
        check = pp.params.check
        accepted, recheck_ms = _timed(lambda: _windows_valid(robot, scene, b, check), args.repeats)  # collision + tilt
        full_ok = _valid(robot, scene, b.path, check)  # the whole blended path, for the record
        if full_ok != accepted:
            raise RuntimeError("re-checking the blend windows and the whole blended path disagree")
        Pb, Sb = (b.path, b.segments) if accepted else (W, seg)
        fns = {
            "ours": lambda: parameterize(W, vmax, amax, names, seg, **online),
            "blend": lambda: _blend_and_time(W, seg, delta, vmax, amax, names, online),
            "toppra": lambda: _toppra(W, vmax, amax),
            "toppra_blend": lambda: _toppra(b.path, vmax, amax),
        }
        res, ms = alternating(fns, args.repeats)
        tr_ours, tr_blend = res["ours"], parameterize(Pb, vmax, amax, names, Sb, **online)
        d_top, traj_top, spline = res["toppra"]
        d_top_b, traj_top_b, _ = res["toppra_blend"]
        ss = np.linspace(spline.path_interval[0], spline.path_interval[1], 4001)
        spline_dev = float(_poly_distance(spline(ss), W).max())
        measured = float(_poly_distance(b.path, W).max())
        tilt = float(path_tilt_deg(robot, b.path[None].astype(np.float32), np.array([len(b.path)]))[0])
        # jerk: raw and blended path (one timing each, after a warm call)
        tr_j, ms_j = _timed(lambda: parameterize(W, vmax, amax, names, seg, jerk=jmax, **online), 1)
        tr_jb, ms_jb = _timed(lambda: parameterize(Pb, vmax, amax, names, Sb, jerk=jmax, **online), 1)
        jr = max(float((np.abs(tr.jerks()) / jmax).max()) for tr in (tr_j, tr_jb))
        lim = max(float((np.abs(tr.velocities) / vmax).max()) for tr in (tr_ours, tr_blend, tr_j, tr_jb))
        lim = max(lim, max(float((np.abs(tr.accelerations) / amax).max()) for tr in (tr_ours, tr_blend, tr_j, tr_jb)))
        lim = max(lim, max(float((np.abs(tr.controller_accelerations()) / amax).max(initial=0.0))  # between points
                           for tr in (tr_ours, tr_blend, tr_j, tr_jb)))
        sweep = {}
        for dev in SWEEP:
            bs = blend(W, dev, seg)
            ok = _windows_valid(robot, scene, bs, check)
            sweep[dev] = (ok, parameterize(bs.path, vmax, amax, names, bs.segments, **online).duration if ok else
                          tr_ours.duration)
        rows.append(dict(sweep=sweep,
            kind=kind, waypoints=len(W), dense=len(b.path), corners=b.corners, accepted=accepted, recheck_ms=recheck_ms,
            d_ours=tr_ours.duration, d_blend=tr_blend.duration, d_toppra=d_top, d_toppra_blend=d_top_b,
            ms_ours=ms["ours"], ms_blend=ms["blend"], ms_toppra=ms["toppra"], ms_toppra_blend=ms["toppra_blend"],
            bound=b.deviation, measured=measured, spline_dev=spline_dev, tilt=tilt,
            toppra_limit=_toppra_limit_ratio(traj_top, vmax, amax), our_limit=lim,
            d_jerk=tr_j.duration, d_jerk_blend=tr_jb.duration, ms_jerk=ms_j, ms_jerk_blend=ms_jb, jerk_limit=jr,
        ))
    # Ruckig on straight joint-space rest-to-rest segments: the ends of every path piece
    segs = []
    for kind, W, seg, _ in paths:
        starts = [s for s, _ in seg] + [len(W) - 1]
        segs += [(W[a], W[b]) for a, b in zip(starts[:-1], starts[1:]) if b > a]
    straight = []
    for q0, q1 in segs:
        (tr, ms_o) = _timed(lambda: parameterize(np.stack([q0, q1]), vmax, amax, names, jerk=jmax), args.repeats)
        d_phase, ms_r = _timed(lambda: _ruckig(q0, q1, vmax, amax, jmax, "Phase"), args.repeats)
        d_time = _ruckig(q0, q1, vmax, amax, jmax, "Time")
        straight.append(dict(d_ours=tr.duration, d_phase=d_phase, d_time=d_time, ms_ours=ms_o, ms_ruckig=ms_r,
                             jerk_limit=float((np.abs(tr.jerks()) / jmax).max())))
    return _summary(rows, straight, args), rows


def _med(rows, f) -> float:
    v = [f(r) for r in rows]
    v = [x for x in v if x == x]
    return float(np.median(v)) if v else math.nan


def _summary(rows: list[dict], straight: list[dict], args) -> dict:
    fig = {
        "paths": len(rows),
        "paths_by_kind": {k: sum(r["kind"] == k for r in rows) for k in ("pick", "multi")},
        "traj_duration_ratio": _med(rows, lambda r: r["d_ours"] / r["d_toppra"]),
        "traj_duration_ratio_blend": _med(rows, lambda r: r["d_blend"] / r["d_toppra"]),
        "traj_duration_ratio_blend_vs_toppra_same_path": _med(rows, lambda r: r["d_blend"] / r["d_toppra_blend"]),
        "blend_over_unblended": _med(rows, lambda r: r["d_blend"] / r["d_ours"]),
        "compute_ms_ours": _med(rows, lambda r: r["ms_ours"]),
        "compute_ms_blend": _med(rows, lambda r: r["ms_blend"]),
        "compute_ms_toppra": _med(rows, lambda r: r["ms_toppra"]),
        "compute_ms_toppra_blend": _med(rows, lambda r: r["ms_toppra_blend"]),
        "recheck_ms_windows": _med(rows, lambda r: r["recheck_ms"]),
        "compute_ms_blend_with_recheck": _med(rows, lambda r: r["ms_blend"] + r["recheck_ms"]),
        "max_deviation_rad": max(r["bound"] for r in rows),
        "requested_deviation_rad": args.deviation,
        "max_deviation_measured_rad": max(r["measured"] for r in rows),
        "blend_accepted": float(np.mean([r["accepted"] for r in rows])),
        "blend_max_tilt_deg": max(r["tilt"] for r in rows),
        "toppra_spline_deviation_rad_median": _med(rows, lambda r: r["spline_dev"]),
        "toppra_spline_deviation_rad_max": max(r["spline_dev"] for r in rows),
        "toppra_max_limit_ratio": max(r["toppra_limit"] for r in rows),
        "ours_max_limit_ratio": max(r["our_limit"] for r in rows),
        "jerk_limit_assumed": f"{args.jerk_factor:g} x acceleration [rad/s^3]",
        "jerk_over_nojerk": _med(rows, lambda r: r["d_jerk"] / r["d_ours"]),
        "jerk_blend_over_nojerk": _med(rows, lambda r: r["d_jerk_blend"] / r["d_ours"]),
        "compute_ms_jerk": _med(rows, lambda r: r["ms_jerk"]),
        "compute_ms_jerk_blend": _med(rows, lambda r: r["ms_jerk_blend"]),
        "jerk_max_limit_ratio": max([r["jerk_limit"] for r in rows] + [s["jerk_limit"] for s in straight]),
        "straight_segments": len(straight),
        "jerk_duration_ratio_vs_ruckig": _med(straight, lambda s: s["d_ours"] / s["d_phase"]),
        "jerk_duration_ratio_vs_ruckig_max": max(s["d_ours"] / s["d_phase"] for s in straight),
        "ruckig_phase_over_time_sync": _med(straight, lambda s: s["d_phase"] / s["d_time"]),
        "compute_ms_jerk_straight": _med(straight, lambda s: s["ms_ours"]),
        "compute_ms_ruckig": _med(straight, lambda s: s["ms_ruckig"]),
    }
    fig["blend_sweep"] = {
        f"{dev:g}": {"blend_over_unblended": _med(rows, lambda r: r["sweep"][dev][1] / r["d_ours"]),
                     "accepted": float(np.mean([r["sweep"][dev][0] for r in rows]))}
        for dev in SWEEP
    }
    for kind in ("pick", "multi"):
        sub = [r for r in rows if r["kind"] == kind]
        if sub:
            fig[f"by_kind_{kind}"] = {
                "traj_duration_ratio": _med(sub, lambda r: r["d_ours"] / r["d_toppra"]),
                "traj_duration_ratio_blend": _med(sub, lambda r: r["d_blend"] / r["d_toppra"]),
                "blend_over_unblended": _med(sub, lambda r: r["d_blend"] / r["d_ours"]),
                "blend_accepted": float(np.mean([r["accepted"] for r in sub])),
                "compute_ms_ours": _med(sub, lambda r: r["ms_ours"]),
                "compute_ms_blend": _med(sub, lambda r: r["ms_blend"]),
                "compute_ms_toppra": _med(sub, lambda r: r["ms_toppra"]),
                "toppra_spline_deviation_rad_median": _med(sub, lambda r: r["spline_dev"]),
                "jerk_over_nojerk": _med(sub, lambda r: r["d_jerk"] / r["d_ours"]),
                "jerk_blend_over_nojerk": _med(sub, lambda r: r["d_jerk_blend"] / r["d_ours"]),
            }
    return fig


def _decide(per_robot: dict, budget_ms: float = 1.0) -> dict:
    """Who wins where, from the figures."""
    f = per_robot
    dur = {n: v["traj_duration_ratio_blend"] for n, v in f.items()}
    same = {n: v["traj_duration_ratio_blend_vs_toppra_same_path"] for n, v in f.items()}
    ours_ms = {n: v["compute_ms_ours"] for n, v in f.items()}
    blend_ms = {n: v["compute_ms_blend_with_recheck"] for n, v in f.items()}
    top_ms = {n: v["compute_ms_toppra"] for n, v in f.items()}
    dev = max(v["toppra_spline_deviation_rad_max"] for v in f.values())
    over = max(v["toppra_max_limit_ratio"] for v in f.values())
    same_win = all(v < 1.0 for v in same.values())
    lines = [
        "same smooth (blended) path: ours / toppra duration = " + ", ".join(f"{n} {v:.3f}" for n, v in same.items()),
        "returned paths, ours with blends / toppra on a spline through the waypoints = "
        + ", ".join(f"{n} {v:.3f}" for n, v in dur.items())
        + f"; but that spline leaves the checked polyline by up to {dev:.3f} rad and toppra's output exceeds "
        f"the limits between its grid points by up to {over:.2f}x, so its duration is not for the same motion",
        "compute [ms]: ours " + ", ".join(f"{n} {v:.2f}" for n, v in ours_ms.items())
        + "; ours + blend + window re-check " + ", ".join(f"{n} {v:.2f}" for n, v in blend_ms.items())
        + "; toppra " + ", ".join(f"{n} {v:.2f}" for n, v in top_ms.items()) + f" (online budget ~{budget_ms:g} ms)",
    ]
    return {
        "winner_offline": "ours" if same_win else "toppra",
        "winner_online": "ours" if same_win or min(top_ms.values()) > budget_ms else "toppra",
        "why": "; ".join(lines),
    }


def run(args) -> dict:
    import importlib.metadata as md

    import jaxplan

    args = _Defaults.fill(args)
    fig: dict = {"versions": {}}
    for pkg in ("toppra", "ruckig", "numpy", "jax"):
        try:
            fig["versions"][pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            fig["versions"][pkg] = None
    fig["settings"] = {"deviation_rad": args.deviation, "paths_per_kind": args.paths, "repeats": args.repeats,
                       "jerk_factor": args.jerk_factor, "seed": args.seed}
    per_robot = {}
    for name in ("ur10", "fanuc_m20ia20m"):
        robot = jaxplan.load_robot(name)
        per_robot[name], _ = _bench_robot(robot, args)
    fig.update(per_robot)
    fig["decision"] = _decide(per_robot)
    keys = ("traj_duration_ratio", "traj_duration_ratio_blend", "traj_duration_ratio_blend_vs_toppra_same_path",
            "blend_over_unblended", "compute_ms_ours", "compute_ms_blend", "compute_ms_blend_with_recheck",
            "compute_ms_toppra", "max_deviation_rad",
            "blend_accepted", "toppra_spline_deviation_rad_median", "jerk_over_nojerk", "jerk_blend_over_nojerk",
            "jerk_duration_ratio_vs_ruckig", "compute_ms_jerk", "compute_ms_ruckig")
    print(f"{'figure':46s} " + " ".join(f"{n:>16s}" for n in per_robot))
    for k in keys:
        print(f"{k:46s} " + " ".join(f"{per_robot[n][k]:16.4g}" for n in per_robot))
    print(fig["decision"]["why"])
    return fig


@dataclasses.dataclass
class _Defaults:
    """Options of this benchmark, taken from the dispatcher's ``args`` when it has them."""

    deviation: float = 0.02
    paths: int = 10
    repeats: int = REPEATS
    jerk_factor: float = 5.0
    seed: int = 0

    @classmethod
    def fill(cls, args) -> "_Defaults":
        d = cls()
        for f in dataclasses.fields(cls):
            v = getattr(args, f.name, None)
            if v is not None:
                setattr(d, f.name, v)
        return d


__all__ = ["REPEATS", "SWEEP", "run"]
