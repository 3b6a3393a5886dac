"""Online pick planning with a stored cell grid (thesis §4.4).

`PickPlanner.plan_approach` looks up the ok cells within a radius of the target (nearest first),
re-checks their stored approach motions against the *live* scene in one batched call, and appends a
short online motion from the first clear cell to the target (straight on the tool-vertical chart, OMPL on
the chart if that is blocked). When no stored motion can be used it plans the whole motion online with
the same constraints, and the result says which path was taken and why. `plan_retract` is the mirror
image with the picked object attached to the tool. Nothing is returned that has not been checked
densely (≤ 1° joint steps) for collisions and tool tilt against the current scene.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import tempfile
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from jaxplan.errors import InvalidInput
from jaxplan.grid.store import OK, CellGrid, require_robot
from jaxplan.ik import check_poses
from jaxplan.kinematics import tool_pose
from jaxplan.paths import pad_paths
from jaxplan.planning.chart import align_to_chart, chart_for, chart_ik_core, realize
from jaxplan.pick.params import PickParams, PickResult
from jaxplan.planning.checker import aabb_may_hit, paths_valid, resolve_margin, states_valid, union_aabbs
from jaxplan.planning.motion import plan_motion
from jaxplan.planning.params import CheckParams, PlannerConfig
from jaxplan.robot import Robot
from jaxplan.scene import Scene, voxel_spheres
from jaxplan.timing import parameterize
from jaxplan.trajectory import JointTrajectory, concatenate_paths

class PickPlanner:
    """Pick planning against a live scene with a stored `CellGrid`."""

    def __init__(self, robot: Robot, grid: CellGrid, scene: Scene | None = None, params: PickParams = PickParams()):
        require_robot(robot, grid.robot_name, grid.robot_hash, f"grid {grid.name!r}")
        self.robot, self.grid, self.params = robot, grid, params
        self.scene = scene if scene is not None else Scene.build()
        self.chart = chart_for(robot, robot.q_initial)
        self.gparams = grid.grid_params
        self._obj = self.gparams.geometry.object_spheres()
        self._ok = np.nonzero(grid.status == OK)[0]
        self._pos = grid.poses[self._ok, :3, 3].astype(np.float64)
        self._yaw = np.arctan2(grid.poses[self._ok, 1, 0], grid.poses[self._ok, 0, 0])
        self._named: dict[str, np.ndarray] = {}

    def warm_up(self, max_states: int = 4096) -> float:
        """Compile the query path for every padded size up to ``max_states`` dense states (with and
        without the attached object) so that no query pays a compilation; returns the seconds spent."""
        t = time.perf_counter()
        q = np.asarray(self.robot.q_initial, np.float32)[None]
        n = 1
        while n <= max_states:
            qs = np.repeat(q, n, 0)
            states_valid(self.robot, self.scene, qs, self.params.check)
            states_valid(self.robot, self.scene, qs, self.params.check, attached=self._obj)
            n = max(65, 2 * n)
        T = np.asarray(self.grid.poses[self._ok[0]], np.float64) if len(self._ok) else np.eye(4)
        self.target_config(T, np.asarray(self.robot.q_initial, np.float64))
        return time.perf_counter() - t

    # -- scene -------------------------------------------------------------------------------------

    def set_scene(self, scene: Scene) -> None:
        """Replace the live scene (keep the capacity buckets to avoid recompiling)."""
        self.scene = scene

    def set_point_cloud(self, points: np.ndarray, voxel: float = 0.05, base: Scene | None = None) -> Scene:
        """Live scene = ``base`` primitives + the voxelised point cloud as spheres."""
        spheres = voxel_spheres(points, voxel)
        base = base if base is not None else Scene.build()
        self.scene = base.merge(Scene.build(spheres=spheres))
        return self.scene

    # -- helpers -----------------------------------------------------------------------------------

    def target_config(self, T: np.ndarray, q_ref: np.ndarray) -> np.ndarray | None:
        """The IK branch on the chart, within the restrictions, nearest ``q_ref`` (one compiled call)."""
        q, found, _ = chart_ik_core(self.robot, self.chart, jnp.asarray(T[None], jnp.float32),
                                    jnp.asarray(q_ref[None], jnp.float32))
        return np.asarray(q)[0].astype(np.float64) if bool(found[0]) else None

    def _stored_valid(self, cells: np.ndarray, kind: int) -> np.ndarray:
        """Re-check the stored approach (kind 0) or retract (1, object attached) of ``cells`` against the
        live scene: the swept-AABB broad phase, then one batched dense check of those that may hit."""
        paths, lengths = (self.grid.approach, self.grid.approach_len) if kind == 0 else (self.grid.retract, self.grid.retract_len)
        stored = [paths[c, : lengths[c]] for c in cells]
        ok = np.ones(len(cells), bool)
        may = np.ones(len(cells), bool)
        if self.params.check.resolution_deg == self.gparams.check.resolution_deg:  # same samples: exact broad phase
            pad = resolve_margin(self.robot, self.params.check) + 1e-3
            may = aabb_may_hit(union_aabbs(self.grid.aabb[cells, kind]), self.scene, pad)  # guard: broad phase
        if may.any():
            ok[may] = self._valid([p for p, m in zip(stored, may) if m], attached=kind == 1)  # guard: stored-path re-check
        return ok

    def _valid(self, paths: list[np.ndarray], attached: bool = False) -> np.ndarray:
        P, L = pad_paths(paths, self.robot.dof)
        att = self._obj if attached else None
        return paths_valid(self.robot, self.scene, P, L, self.params.check, attached=att)

    def _short(self, q_from: np.ndarray, q_to: np.ndarray, attached: bool) -> tuple[np.ndarray | None, str]:
        """The short online motion on the chart: straight if clear, else OMPL with a small budget."""
        res = math.radians(self.params.check.resolution_deg)
        straight = realize(self.robot, self.chart, np.stack([q_from, q_to])[None], res)[0]
        if self._valid([straight], attached)[0]:  # guard: short straight motion check
            return straight, "straight"
        path = self._ompl(q_from, q_to, attached, self.params.short)
        return path, "ompl" if path is not None else "blocked"

    def _ompl(self, q_from, q_to, attached: bool, planner: PlannerConfig) -> np.ndarray | None:
        att = self._obj if attached else None
        path, _ = plan_motion(self.robot, self.scene, self.params.check, planner, self.chart,
                              np.asarray(q_from, np.float32), np.asarray(q_to, np.float32), None, att, None,
                              self.params.seed)
        if path is not None and not self._valid([path], attached)[0]:  # guard: OMPL path re-check
            return None  # never trust a path the dense checker rejects
        return path

    def _finish(self, pieces, mode, reason, cell, timings, t0) -> PickResult:
        path, segments = concatenate_paths(pieces)
        t = time.perf_counter()
        traj = parameterize(path, np.asarray(self.robot.velocity), np.asarray(self.robot.acceleration),
                            self.robot.joint_names, segments, max_step=0.05, min_pieces=32)
        timings["time_parameterization_s"] = time.perf_counter() - t
        timings["total_s"] = time.perf_counter() - t0
        return PickResult(True, path, segments, traj, mode, reason, cell, timings)

    def _candidates(self, p: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        """Ok cells within the radius, nearest first (distance + yaw penalty), at most `CANDIDATES`."""
        d = np.linalg.norm(self._pos - p, axis=1)
        dyaw = np.abs(np.angle(np.exp(1j * (self._yaw - yaw))))
        near = np.nonzero(d <= self.params.radius)[0]
        order = near[np.argsort(d[near] + 0.05 * dyaw[near], kind="stable")]
        return self._ok[order[: self.params.candidates]], d

    # -- public ------------------------------------------------------------------------------------

    def plan_approach(self, target_pose: np.ndarray, current_q: np.ndarray | None = None) -> PickResult:
        """Motion from ``current_q`` (default: the initial configuration) to the gripper-down
        ``target_pose (4, 4)``: stored cell approach + short online motion, or a full online plan."""
        t0 = time.perf_counter()
        T = np.asarray(check_poses(target_pose), np.float64)
        if T.shape != (4, 4):
            raise InvalidInput(f"target pose must be one (4, 4) matrix, got shape {T.shape}")
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, -T[2, 2]))))
        if tilt > self.params.check.tilt_tol_deg:
            raise InvalidInput(f"target pose is not gripper-down: tool z is {tilt:.2f}° from world −z")
        q_init = np.asarray(self.robot.q_initial, np.float64)
        q_cur = q_init if current_q is None else np.asarray(current_q, np.float64)
        if q_cur.shape != (self.robot.dof,) or not np.all(np.isfinite(q_cur)):
            raise InvalidInput(f"current_q must be {self.robot.dof} finite numbers, got {current_q!r}")
        timings: dict[str, float] = {}
        p, yaw = T[:3, 3], math.atan2(T[1, 0], T[0, 0])
        at_start = np.abs(q_cur - q_init).max() < 1e-3
        reason = "current configuration is not the grid's initial configuration"
        if at_start:
            cands, d = self._candidates(p, yaw)
            timings["lookup_s"] = time.perf_counter() - t0
            if len(cands) == 0:
                reason = f"no ok cell within {self.params.radius * 100:.0f} cm"
            else:
                t = time.perf_counter()
                stored = [self.grid.approach[c, : self.grid.approach_len[c]] for c in cands]
                clear = self._stored_valid(cands, 0)
                timings["recheck_s"] = time.perf_counter() - t
                reason = f"all {len(cands)} stored approaches within {self.params.radius * 100:.0f} cm collide"
                for c, path, ok in zip(cands, stored, clear):
                    if not ok:
                        continue
                    t = time.perf_counter()
                    q_t = self.target_config(T, self.grid.q[c].astype(np.float64))
                    if q_t is None:
                        reason = "target has no IK solution on the grid's chart within the restrictions"
                        break
                    short, how = self._short(path[-1], q_t, attached=False)
                    timings["short_s"] = time.perf_counter() - t
                    if short is None:
                        reason = f"short motion from cell {c} blocked"
                        continue
                    dist = float(np.linalg.norm(self.grid.poses[c, :3, 3] - p))
                    return self._finish([(path, "stored"), (short, "online")], "grid",
                                        f"cell {c} ({dist * 100:.1f} cm away, short motion {how})", int(c), timings, t0)
        # Fallback: the whole motion online, same constraints.
        t = time.perf_counter()
        q_t = self.target_config(T, q_cur)
        if q_t is None:
            timings["total_s"] = time.perf_counter() - t0
            return PickResult(False, None, [], None, "failed", reason + "; target unreachable on the chart", -1, timings)
        full = self._full(q_cur, q_t, attached=False)
        timings["full_plan_s"] = time.perf_counter() - t
        if full is None:
            timings["total_s"] = time.perf_counter() - t0
            return PickResult(False, None, [], None, "failed", reason + "; full plan failed", -1, timings)
        return self._finish([(full, "online")], "full_plan", reason, -1, timings, t0)

    def _full(self, q_from, q_to, attached: bool) -> np.ndarray | None:
        res = math.radians(self.params.check.resolution_deg)
        straight = realize(self.robot, self.chart, np.stack([q_from, q_to])[None], res)[0]
        if self._valid([straight], attached)[0]:  # guard: full straight motion check
            return straight
        return self._ompl(q_from, q_to, attached, self.params.full)

    def plan_retract(self, grasp_q: np.ndarray) -> PickResult:
        """Motion from the grasp configuration to the final configuration with the object attached:
        a short online motion to the nearest cell whose stored retract is clear, then that retract."""
        t0 = time.perf_counter()
        q_g = np.asarray(grasp_q, np.float64)
        if q_g.shape != (self.robot.dof,) or not np.all(np.isfinite(q_g)):
            raise InvalidInput(f"grasp_q must be {self.robot.dof} finite numbers, got {grasp_q!r}")
        T = np.asarray(tool_pose(self.robot, q_g[None]))[0]
        q_on, on = align_to_chart(self.robot, self.chart, q_g[None])
        timings: dict[str, float] = {}
        reason = "grasp configuration is not on the grid's tool-vertical chart"
        if bool(np.asarray(on)[0]):
            q_g = np.asarray(q_on)[0].astype(np.float64)
            cands, _ = self._candidates(T[:3, 3], math.atan2(T[1, 0], T[0, 0]))
            reason = f"no ok cell within {self.params.radius * 100:.0f} cm"
            if len(cands):
                stored = [self.grid.retract[c, : self.grid.retract_len[c]] for c in cands]
                clear = self._stored_valid(cands, 1)
                reason = "every nearby stored retract collides"
                for c, path, ok in zip(cands, stored, clear):
                    if not ok:
                        continue
                    short, how = self._short(q_g, path[0], attached=True)
                    if short is None:
                        reason = f"short motion to cell {c} blocked"
                        continue
                    return self._finish([(short, "online"), (path, "stored")], "grid", f"cell {c}, short motion {how}",
                                        int(c), timings, t0)
        full = self._full(q_g, np.asarray(self.robot.q_final, np.float64), attached=True) if bool(np.asarray(on)[0]) else None
        if full is None:
            timings["total_s"] = time.perf_counter() - t0
            return PickResult(False, None, [], None, "failed", reason + "; full plan failed", -1, timings)
        return self._finish([(full, "online")], "full_plan", reason, -1, timings, t0)

    # -- named stored motions (thesis §4.3.1) -----------------------------------------------------------

    def save_named(self, name: str, path: np.ndarray, directory: str | os.PathLike | None = None) -> Path | None:
        """Store a named joint path (e.g. ``final_to_initial``); written atomically to
        ``directory/<name>.json`` when a directory is given."""
        P = np.asarray(path, np.float64)
        if P.ndim != 2 or P.shape[1] != self.robot.dof or not np.all(np.isfinite(P)):
            raise InvalidInput(f"named motion {name!r} must be finite (T, {self.robot.dof}) waypoints, got {P.shape}")
        if not name or "/" in name:
            raise InvalidInput(f"bad motion name {name!r}")
        self._named[name] = P
        if directory is None:
            return None
        d = Path(directory)
        d.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=d, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            json.dump({"name": name, "robot_hash": self.robot.model_hash, "joint_names": list(self.robot.joint_names),
                       "waypoints": P.tolist()}, f)
        out = d / f"{name}.json"
        os.replace(tmp, out)
        return out

    def load_named(self, directory: str | os.PathLike) -> list[str]:
        """Load every named motion in ``directory``; refuses motions of another robot model."""
        names = []
        for f in sorted(Path(directory).glob("*.json")):
            try:
                data = json.loads(f.read_text())
                P = np.asarray(data["waypoints"], np.float64)
            except (json.JSONDecodeError, KeyError, ValueError) as e:
                raise InvalidInput(f"corrupt named motion file {str(f)!r}: {e}") from None
            if data.get("robot_hash") != self.robot.model_hash:
                raise InvalidInput(f"named motion {str(f)!r} belongs to another robot model")
            self.save_named(data["name"], P)
            names.append(data["name"])
        return names

    def named(self, name: str, attached: bool = False) -> PickResult:
        """A named motion, collision-checked densely against the current scene before it is returned."""
        if name not in self._named:
            raise InvalidInput(f"unknown named motion {name!r}; known: {sorted(self._named)}")
        t0 = time.perf_counter()
        P = self._named[name].astype(np.float32)
        check = dataclasses.replace(self.params.check, tilt_tol_deg=180.0)  # named motions need not be vertical
        L = np.asarray([len(P)])
        att = self._obj if attached else None
        ok = bool(paths_valid(self.robot, self.scene, P[None], L, check, attached=att)[0])
        if not ok:
            return PickResult(False, None, [], None, "failed", f"named motion {name!r} collides with the scene", -1,
                              {"total_s": time.perf_counter() - t0})
        return self._finish([(P.astype(np.float64), "stored")], "named", name, -1, {}, t0)


def dense_recheck(robot: Robot, scene: Scene, path: np.ndarray, params: PickParams = PickParams(),
                  attached: np.ndarray | None = None) -> bool:
    """Re-check of a returned path with the same sphere checker at half the planning resolution (the
    independent re-check on the real meshes is `jaxplan.exact`)."""
    check = dataclasses.replace(params.check, resolution_deg=params.check.resolution_deg / 2)
    P = np.asarray(path, np.float32)[None]
    return bool(paths_valid(robot, scene, P, np.asarray([len(path)]), check, attached=attached)[0])


__all__ = ["PickParams", "PickPlanner", "PickResult", "dense_recheck"]
