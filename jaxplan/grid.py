"""The offline cell grid (thesis §4.2): reachability, approach/retract pairs, verification, storage.

Pipeline, batch first: every grid pose is solved by the analytic IK at once; the branch on the initial
configuration's tool-vertical chart nearest the initial configuration is kept; cheap candidate paths
(straight, and via a lift waypoint above the cell) are checked for all cells in one batched call; only
the cells left over go to OMPL, planning in the chart's 4 coordinates in a process pool. Every stored
trajectory is then verified densely (§4.2.5: the pick object below the cell for the approach, the object
attached to the tool for the retract) and re-checked after saving.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Callable

import numpy as np

from jaxplan.collision import Scene
from jaxplan.ik import select_branch, solve_ik
from jaxplan.planning.checker import CheckParams, aabb_may_hit, paths_valid, swept_aabbs
from jaxplan.planning.constrained import VerticalChart, align_to_chart, chart_for, from_joints, to_joints
from jaxplan.robot import Robot
from jaxplan.workspace import PoseGrid, WorkspaceSpec, gripper_down

STATUS = ("ok", "unreachable", "approach_failed", "retract_failed", "verify_failed")
OK, UNREACHABLE, APPROACH_FAILED, RETRACT_FAILED, VERIFY_FAILED = range(5)
SOURCE = ("none", "direct", "lift", "ompl", "via_initial")
FORMAT_VERSION = 2


@dataclasses.dataclass(frozen=True)
class GridParams:
    """How the motions of a grid are computed (thesis defaults where the thesis gives one)."""

    planner: str = "RRTConnect"
    """OMPL planner for the cells the batch candidates could not serve."""
    time_limit: float = 2.0
    """Seconds per OMPL attempt (thesis: 2.0 s)."""
    attempts: int = 5
    """OMPL attempts per motion until one succeeds (thesis: 5)."""
    repeats: int = 2
    """Each successful plan is repeated this often and the shortest kept (thesis: 2)."""
    simplify: bool = True
    """Simplify OMPL paths (re-validated after simplifying)."""
    margin: float = 0.01
    """Robot-sphere clearance to the scene [m]."""
    tilt_tol_deg: float = 1.0
    """Maximum tool tilt along every stored state [deg]."""
    resolution_deg: float = 1.0
    """Joint-space resolution of the dense checks [deg]."""
    object_diameter: float = 0.10
    """Pick object (thesis: ~10 cm diameter) [m]."""
    object_height: float = 0.10
    """Pick object height (thesis: ~10 cm) [m]."""
    approach_gap: float = 0.05
    """Gap between the tool and the object's top at a cell pose [m]."""
    lift: float = 0.25
    """Height of the lift waypoint above a cell for the second batch candidate [m]."""
    storage_half: float = 0.15
    """Half side of the virtual storage surface around each cell (xy) [m]; the arm stays above the
    object's top inside it (thesis §4.2.3.2: the end-effector stays above the target height)."""
    seed: int = 0
    """Seed of the OMPL fill-in (per cell: seed + cell index)."""

    def __post_init__(self) -> None:
        from jaxplan.planning import PLANNERS

        if self.planner not in PLANNERS:
            raise ValueError(f"unknown planner {self.planner!r}; choose one of {list(PLANNERS)}")
        for f in ("time_limit", "resolution_deg", "object_diameter", "object_height", "tilt_tol_deg"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"grid parameter {f} must be > 0, got {v!r}")
        for f in ("attempts", "repeats"):
            if getattr(self, f) < 1:
                raise ValueError(f"grid parameter {f} must be >= 1, got {getattr(self, f)!r}")
        for f in ("margin", "approach_gap", "lift", "storage_half"):
            v = getattr(self, f)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"grid parameter {f} must be >= 0, got {v!r}")

    def check(self) -> CheckParams:
        return CheckParams(margin=self.margin, tilt_tol_deg=self.tilt_tol_deg, resolution_deg=self.resolution_deg)


# --------------------------------------------------------------------------------------------------
# Task geometry: virtual boxes and the attached object


def object_spheres(params: GridParams) -> np.ndarray:
    """The picked object as spheres ``(5, 4)`` in the tool frame (tool z points down into the object),
    inside the object's cylinder with their lowest points on its bottom face."""
    r, h, g = params.object_diameter / 2, params.object_height, params.approach_gap
    rs = 0.6 * r
    out = [[0.0, 0.0, g + h - min(r, h / 2), min(r, h / 2)]]
    for dx, dy in ((1, 0), (-1, 0), (0, 1), (0, -1)):
        rr = min(rs, h / 2)
        out.append([dx * (r - rr), dy * (r - rr), g + h - rr, rr])
    return np.asarray(out, np.float32)


def task_boxes(spec: WorkspaceSpec, params: GridParams, positions: np.ndarray) -> dict[str, np.ndarray]:
    """Per-cell virtual boxes ``(M, V, 6)``: storage surface (up to the object's top, so the arm stays
    above the target height, thesis §4.2.3.2) and the pick object itself (§4.2.5)."""
    P = np.asarray(positions, np.float64)
    lo_xy = P[:, :2] - params.storage_half
    hi_xy = P[:, :2] + params.storage_half
    top = P[:, 2] - params.approach_gap
    surface = top - params.object_height
    M = len(P)
    storage = np.zeros((M, 6))
    storage[:, :2], storage[:, 2], storage[:, 3:5], storage[:, 5] = lo_xy, -1.0e3, hi_xy, top
    r = params.object_diameter / 2
    obj = np.stack([P[:, 0] - r, P[:, 1] - r, surface, P[:, 0] + r, P[:, 1] + r, top], -1)
    # The attached object rests on the surface when the retract starts: its box ends 5 mm lower.
    storage_att = storage.copy()
    storage_att[:, 5] = surface - 0.005
    return {
        "storage": storage[:, None].astype(np.float32),
        "object": obj[:, None].astype(np.float32),
        "storage_attached": storage_att[:, None].astype(np.float32),
    }


# --------------------------------------------------------------------------------------------------
# The grid


@dataclasses.dataclass(frozen=True)
class CellGrid:
    """A stored grid of pick cells with their approach and retract motions (thesis §4.2.4)."""

    name: str
    spec: WorkspaceSpec
    robot_name: str
    robot_hash: str
    """`Robot.model_hash` of the robot it was computed for."""
    params: dict
    """Creation parameters (`GridParams`, versions, timings)."""
    poses: np.ndarray
    """(M, 4, 4) cell tool poses."""
    q: np.ndarray
    """(M, dof) IK configuration of each cell (zeros when unreachable)."""
    status: np.ndarray
    """(M,) int8 index into `STATUS`."""
    approach: np.ndarray
    """(M, Ta, dof) approach waypoints, initial → cell, padded with the last waypoint."""
    approach_len: np.ndarray
    """(M,) number of real approach waypoints (0 when none)."""
    retract: np.ndarray
    """(M, Tr, dof) retract waypoints, cell → final."""
    retract_len: np.ndarray
    plan_time: np.ndarray
    """(M, 2) seconds spent on approach / retract."""
    path_length: np.ndarray
    """(M, 2) joint-space length [rad] of approach / retract."""
    source: np.ndarray
    """(M, 2) int8 index into `SOURCE`: how each motion was found."""
    aabb: np.ndarray
    """(M, 2, 6) swept AABB of approach / retract (retract with the object) over the dense samples:
    the broad phase of every later re-check against a new scene."""

    def __len__(self) -> int:
        return len(self.status)

    @property
    def ok(self) -> np.ndarray:
        return self.status == OK

    def counts(self) -> dict[str, int]:
        return {s: int((self.status == i).sum()) for i, s in enumerate(STATUS)}

    # ----------------------------------------------------------------------------------------------
    # Storage: orbax-checkpoint, atomically (temporary directory + rename), JSON manifest beside it.

    def _arrays(self) -> dict[str, np.ndarray]:
        return {f: getattr(self, f) for f in ARRAY_FIELDS}

    def manifest(self) -> dict:
        return {
            "format_version": FORMAT_VERSION,
            "name": self.name,
            "robot": self.robot_name,
            "robot_hash": self.robot_hash,
            "spec": self.spec.to_dict(),
            "params": self.params,
            "cells": len(self),
            "counts": self.counts(),
            "shapes": {k: list(v.shape) for k, v in self._arrays().items()},
        }

    def save(self, path: str | os.PathLike) -> Path:
        """Write to ``path`` (a directory) atomically; returns the path."""
        import orbax.checkpoint as ocp

        path = Path(path).resolve()
        path.parent.mkdir(parents=True, exist_ok=True)
        if not os.access(path.parent, os.W_OK):
            raise ValueError(f"grid output directory {str(path.parent)!r} is not writable")
        tmp = Path(tempfile.mkdtemp(prefix=f".{path.name}.tmp-", dir=path.parent))
        try:
            ckpt = ocp.StandardCheckpointer()
            ckpt.save(tmp / "arrays", self._arrays())
            ckpt.wait_until_finished()
            man = self.manifest()
            man["checksum"] = _checksum(self._arrays())
            (tmp / "manifest.json").write_text(json.dumps(man, indent=1))
            old = None
            if path.exists():
                old = path.with_name(f".{path.name}.old-{os.getpid()}")
                path.rename(old)
            tmp.rename(path)
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        except BaseException:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return path

    @staticmethod
    def load(path: str | os.PathLike, robot: Robot | None = None) -> "CellGrid":
        """Restore a grid; refuses one computed for another robot model (hash) when ``robot`` is given."""
        import orbax.checkpoint as ocp

        path = Path(path).resolve()
        mf = path / "manifest.json"
        if not mf.is_file():
            raise ValueError(f"not a jaxplan grid (no manifest.json): {str(path)!r}")
        try:
            man = json.loads(mf.read_text())
            version = man["format_version"]
        except (json.JSONDecodeError, KeyError, TypeError) as e:
            raise ValueError(f"corrupt grid manifest {str(mf)!r}: {e}") from None
        if version != FORMAT_VERSION:
            raise ValueError(f"grid {str(path)!r} has format {version}, this jaxplan reads {FORMAT_VERSION}")
        if robot is not None and man["robot_hash"] != robot.model_hash:
            raise ValueError(
                f"grid {str(path)!r} was computed for robot {man['robot']!r} with model hash "
                f"{man['robot_hash'][:12]}…, not for {robot.name!r} ({robot.model_hash[:12]}…): recompute it"
            )
        try:
            target = {k: np.zeros(s, _DTYPES[k]) for k, s in man["shapes"].items()}
            arrays = ocp.StandardCheckpointer().restore(path / "arrays", target)
        except Exception as e:  # orbax/tensorstore raise many kinds for truncated or missing files
            raise ValueError(f"corrupt or truncated grid arrays in {str(path)!r}: {type(e).__name__}: {e}") from None
        arrays = {k: np.asarray(v) for k, v in arrays.items()}
        if _checksum(arrays) != man.get("checksum"):
            raise ValueError(f"grid {str(path)!r} fails its checksum: the arrays are corrupt")
        return CellGrid(
            name=man["name"],
            spec=WorkspaceSpec(**{k: tuple(v) if isinstance(v, list) else v for k, v in man["spec"].items()}),
            robot_name=man["robot"],
            robot_hash=man["robot_hash"],
            params=man["params"],
            **arrays,
        )


ARRAY_FIELDS = (
    "poses", "q", "status", "approach", "approach_len", "retract", "retract_len", "plan_time", "path_length", "source",
    "aabb",
)
_DTYPES = {
    "poses": np.float32, "q": np.float32, "status": np.int8, "approach": np.float32, "approach_len": np.int32,
    "retract": np.float32, "retract_len": np.int32, "plan_time": np.float32, "path_length": np.float32,
    "source": np.int8, "aabb": np.float32,
}


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        a = np.ascontiguousarray(np.asarray(arrays[k], _DTYPES[k]))
        h.update(k.encode())
        h.update(a.tobytes())
    return h.hexdigest()


# --------------------------------------------------------------------------------------------------
# Paths on the chart


def realize(robot: Robot, chart: VerticalChart, corners: np.ndarray, resolution: float) -> np.ndarray:
    """Chart-state corners as joint waypoints ``(C, K, dof)`` → joint paths ``(C, T, dof)``.

    On a linear chart (UR) the corners already are exact waypoints. Otherwise the corners are
    densified in chart coordinates at ``resolution`` and mapped, so joint interpolation between the
    stored samples stays within the tilt tolerance (checked by the verification).
    """
    if chart.linear:
        return np.asarray(corners, np.float32)
    u = np.asarray(from_joints(robot, chart, corners), np.float64)
    d = np.abs(np.diff(u, axis=1)).max(axis=(0, 2)) if u.shape[1] > 1 else np.zeros(0)
    n = np.maximum(1, np.ceil(d / resolution)).astype(int)
    parts = [u[:, :1]]
    for k, nk in enumerate(n):
        t = (np.arange(1, nk + 1) / nk)[None, :, None]
        parts.append(u[:, k : k + 1] + (u[:, k + 1 : k + 2] - u[:, k : k + 1]) * t)
    dense = np.concatenate(parts, axis=1)
    q = np.array(to_joints(robot, chart, dense), np.float32)  # a writable copy
    q[:, 0], q[:, -1] = corners[:, 0], corners[:, -1]
    return q


def path_lengths(paths: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """Joint-space length of padded paths [rad]."""
    seg = np.linalg.norm(np.diff(paths, axis=1), axis=-1)
    mask = np.arange(paths.shape[1] - 1)[None] < (lengths[:, None] - 1)
    return (seg * mask).sum(-1)


# --------------------------------------------------------------------------------------------------
# Computation


Progress = Callable[[str, int, int, dict], None]


def _log(progress: Progress | None, phase: str, done: int, total: int, **info) -> None:
    if progress is not None:
        progress(phase, done, total, info)


def reachability(robot: Robot, grid: PoseGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IK for every pose at once. Returns ``q (M, dof)`` on the initial configuration's chart nearest
    it, ``found (M,)`` and ``ik_reachable (M,)`` (any IK branch inside the joint limits at all)."""
    chart = chart_for(robot, robot.q_initial)
    qs, valid = solve_ik(robot, grid.poses, robot.q_initial)
    qa, on = align_to_chart(robot, chart, qs)
    q, found = select_branch(qa, valid & on, robot.q_initial, robot.restrict_lower, robot.restrict_upper)
    return np.asarray(q), np.asarray(found), np.asarray(valid).any(-1)


def lift_configs(robot: Robot, grid: PoseGrid, q_cell: np.ndarray, lift: float) -> tuple[np.ndarray, np.ndarray]:
    """The chart configuration ``lift`` metres above each cell, nearest the cell's own."""
    chart = chart_for(robot, robot.q_initial)
    T = gripper_down(grid.positions + np.array([0.0, 0.0, lift]), grid.yaws)
    qs, valid = solve_ik(robot, T, q_cell)
    qa, on = align_to_chart(robot, chart, qs)
    q, found = select_branch(qa, valid & on, q_cell, robot.restrict_lower, robot.restrict_upper)
    return np.asarray(q), np.asarray(found)


@dataclasses.dataclass
class _Motions:
    """Work arrays of one motion kind (approach or retract) for all cells."""

    paths: list
    source: np.ndarray
    time: np.ndarray

    @staticmethod
    def empty(M: int) -> "_Motions":
        return _Motions([None] * M, np.zeros(M, np.int8), np.zeros(M, np.float32))


def batch_candidates(
    robot: Robot,
    scene: Scene,
    params: GridParams,
    chart: VerticalChart,
    q_from: np.ndarray,
    q_to: np.ndarray,
    q_lift: np.ndarray,
    lift_ok: np.ndarray,
    cells: np.ndarray,
    boxes: np.ndarray,
    attached: np.ndarray | None = None,
    boxes_attached: np.ndarray | None = None,
) -> tuple[np.ndarray, list[np.ndarray | None]]:
    """Try the straight and the lift-waypoint candidate for ``cells`` in one batched check each.

    ``q_from``/``q_to`` are ``(dof,)`` (shared) or ``(M, dof)`` (per cell); ``q_lift (M, dof)``.
    Returns ``source (len(cells),)`` (0 none, 1 direct, 2 lift) and the chosen joint paths.
    """
    n = len(cells)
    src = np.zeros(n, np.int8)
    chosen: list[np.ndarray | None] = [None] * n
    res = math.radians(params.resolution_deg)
    per_cell = lambda q: np.asarray(q)[cells] if np.ndim(q) == 2 else np.broadcast_to(q, (n, robot.dof))  # noqa: E731
    qf, qt = per_cell(q_from), per_cell(q_to)
    todo = np.arange(n)
    for kind in (1, 2):
        if kind == 2:
            todo = todo[lift_ok[cells[todo]]]
        if len(todo) == 0:
            break
        if kind == 1:
            corners = np.stack([qf[todo], qt[todo]], 1)
        else:
            corners = np.stack([qf[todo], q_lift[cells[todo]], qt[todo]], 1)
        paths = realize(robot, chart, corners, res)
        lengths = np.full(len(todo), paths.shape[1])
        ok = paths_valid(
            robot, scene, paths, lengths, params.check(), boxes[cells[todo]], attached,
            None if boxes_attached is None else boxes_attached[cells[todo]],
        )
        for i in np.nonzero(ok)[0]:
            src[todo[i]] = kind
            chosen[todo[i]] = paths[i]
        todo = todo[~ok]
    return src, chosen


def compute_grid(
    robot: Robot,
    spec: WorkspaceSpec,
    params: GridParams = GridParams(),
    scene: Scene | None = None,
    *,
    workers: int = 1,
    checkpoint_dir: str | os.PathLike | None = None,
    progress: Progress | None = None,
    executor=None,
) -> CellGrid:
    """Compute the cell grid of ``spec`` for ``robot`` (see the module docstring for the pipeline).

    ``checkpoint_dir`` keeps the OMPL results of finished cells so that an interrupted run, started
    again with the same arguments, continues where it stopped. ``executor`` runs the OMPL fill-in
    shards (`jaxplan.planning.fill.Executor`; default: a local process pool of ``workers``).
    """
    from jaxplan.planning.fill import ResumeStore, fill_in

    scene = scene if scene is not None else Scene.build()
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    grid = PoseGrid.from_spec(spec)
    M = len(grid)
    chart = chart_for(robot, robot.q_initial)
    _, final_on = align_to_chart(robot, chart, np.asarray(robot.q_final)[None])
    if not bool(np.asarray(final_on)[0]):
        raise ValueError(f"{robot.name}: the final configuration is not on the initial configuration's chart")

    # 1. Reachability.
    q_cell, found, ik_any = reachability(robot, grid)
    q_lift, lift_ok = lift_configs(robot, grid, q_cell, params.lift)
    timings["ik_s"] = time.perf_counter() - t0
    _log(progress, "ik", M, M, reachable=int(found.sum()), ik_reachable=int(ik_any.sum()))
    if not found.any():
        raise ValueError(
            f"no pose of workspace {spec.name!r} is reachable by {robot.name} within its joint restrictions "
            f"({int(ik_any.sum())} of {M} have any IK solution)"
        )

    # 2. Batch candidates for every reachable cell.
    t1 = time.perf_counter()
    boxes = task_boxes(spec, params, grid.positions)
    obj = object_spheres(params)
    cells = np.nonzero(found)[0]
    app, ret = _Motions.empty(M), _Motions.empty(M)
    src, paths = batch_candidates(
        robot, scene, params, chart, np.asarray(robot.q_initial), q_cell, q_lift, lift_ok, cells, boxes["storage"]
    )
    for c, s, p in zip(cells, src, paths):
        app.source[c], app.paths[c] = s, p
    src, paths = batch_candidates(
        robot, scene, params, chart, q_cell, np.asarray(robot.q_final), q_lift, lift_ok, cells, boxes["storage"],
        obj, boxes["storage_attached"],
    )
    for c, s, p in zip(cells, src, paths):
        ret.source[c], ret.paths[c] = s, p
    _retract_via_initial(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok)
    timings["batch_s"] = time.perf_counter() - t1
    n_batch = int(sum(1 for c in cells if app.paths[c] is not None and ret.paths[c] is not None))
    _log(progress, "batch", len(cells), len(cells), both=n_batch)

    # 3. OMPL fill-in for the motions the batch could not serve.
    t2 = time.perf_counter()
    jobs = []
    for c in cells:
        if app.paths[c] is None:
            jobs.append((int(c), "approach"))
        elif ret.paths[c] is None:
            jobs.append((int(c), "retract"))
    store = ResumeStore(checkpoint_dir, _fingerprint(robot, spec, params, scene)) if checkpoint_dir else None
    results = fill_in(robot, spec, params, scene, chart, q_cell, jobs, workers=workers, store=store, progress=progress,
                   executor=executor)
    for (c, kind), (path, dt) in results.items():
        m = app if kind == "approach" else ret
        m.time[c] += dt
        if path is not None:
            m.paths[c], m.source[c] = path, 3
    # A cell whose approach needed OMPL may still lack its retract: try its reverse, then OMPL again.
    _retract_via_initial(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok)
    jobs2 = [(int(c), "retract") for c in cells if app.paths[c] is not None and ret.paths[c] is None
             and (int(c), "retract") not in results]
    if jobs2:
        res2 = fill_in(robot, spec, params, scene, chart, q_cell, jobs2, workers=workers, store=store, progress=progress,
                   executor=executor)
        for (c, kind), (path, dt) in res2.items():
            ret.time[c] += dt
            if path is not None:
                ret.paths[c], ret.source[c] = path, 3
    timings["ompl_s"] = time.perf_counter() - t2
    timings["ompl_jobs"] = len(jobs) + len(jobs2)

    # 4. Assemble and verify (§4.2.5).
    t3 = time.perf_counter()
    status = np.full(M, UNREACHABLE, np.int8)
    for c in cells:
        status[c] = OK if (app.paths[c] is not None and ret.paths[c] is not None) else (
            APPROACH_FAILED if app.paths[c] is None else RETRACT_FAILED)
    A, A_len = _pad([app.paths[c] if status[c] == OK else None for c in range(M)], robot.dof)
    R, R_len = _pad([ret.paths[c] if status[c] == OK else None for c in range(M)], robot.dof)
    g = CellGrid(
        name=spec.name, spec=spec, robot_name=robot.name, robot_hash=robot.model_hash,
        params={"grid": dataclasses.asdict(params)},
        poses=grid.poses.astype(np.float32), q=np.where(found[:, None], q_cell, 0.0).astype(np.float32),
        status=status, approach=A, approach_len=A_len, retract=R, retract_len=R_len,
        plan_time=np.stack([app.time, ret.time], -1),
        path_length=np.stack([path_lengths(A, A_len), path_lengths(R, R_len)], -1).astype(np.float32),
        source=np.stack([app.source, ret.source], -1) * (status == OK)[:, None],
        aabb=np.stack([swept_aabbs(robot, A, A_len, params.resolution_deg),
                       swept_aabbs(robot, R, R_len, params.resolution_deg, object_spheres(params))], 1),
    )
    bad = ~verify(robot, g, scene)
    g = dataclasses.replace(g, status=np.where(bad, VERIFY_FAILED, g.status).astype(np.int8))
    timings["verify_s"] = time.perf_counter() - t3
    timings["total_s"] = time.perf_counter() - t0
    g.params["timings"] = timings
    g.params["ik_reachable"] = int(ik_any.sum())
    g.params["reachable_on_chart"] = int(found.sum())
    _log(progress, "verify", M, M, **g.counts())
    return g


def _retract_via_initial(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok) -> None:
    """More batch candidates for retracts, each one batched call for all cells still lacking one,
    checked with the object attached: (a) the cell's own approach reversed, then initial → final;
    (b) straight up to the lift waypoint, then to the initial and the final configuration."""
    res = math.radians(params.resolution_deg)
    ends = np.stack([np.asarray(robot.q_initial), np.asarray(robot.q_final)])[None]
    tail = realize(robot, chart, ends, res)[0]
    for variant in ("reverse", "lift"):
        need = [c for c in cells if ret.paths[c] is None and app.paths[c] is not None]
        if variant == "lift":
            need = [c for c in need if lift_ok[c]]
        need = np.asarray(need, int)
        if len(need) == 0:
            continue
        if variant == "reverse":
            heads = [app.paths[c][::-1] for c in need]
        else:
            corners = np.stack([q_cell[need], q_lift[need], np.broadcast_to(ends[0, 0], (len(need), robot.dof))], 1)
            heads = list(realize(robot, chart, corners, res))
        P, L = _pad([np.concatenate([h, tail[1:]]) for h in heads], robot.dof)
        ok = paths_valid(robot, scene, P, L, params.check(), boxes["storage"][need], obj, boxes["storage_attached"][need])
        for i in np.nonzero(ok)[0]:
            c = need[i]
            ret.paths[c], ret.source[c] = P[i, : L[i]], 4


def _pad(paths: list[np.ndarray | None], dof: int) -> tuple[np.ndarray, np.ndarray]:
    T = max([len(p) for p in paths if p is not None], default=1)
    out = np.zeros((len(paths), T, dof), np.float32)
    lengths = np.zeros(len(paths), np.int32)
    for i, p in enumerate(paths):
        if p is not None:
            out[i, : len(p)] = p
            out[i, len(p) :] = p[-1]
            lengths[i] = len(p)
    return out, lengths


def verify(robot: Robot, grid: CellGrid, scene: Scene, params: GridParams | None = None) -> np.ndarray:
    """§4.2.5 for every ok cell at once: the approach clears the scene, the storage surface and the
    pick object; the retract, with the object attached to the tool, clears the scene and the storage
    surface; every state within the tilt tolerance. Returns ``(M,)`` True where the cell passes (cells
    that are not ok pass trivially)."""
    p = params or GridParams(**grid.params["grid"])
    boxes = task_boxes(grid.spec, p, grid.poses[:, :3, 3])
    ok_cells = np.nonzero(grid.status == OK)[0]
    out = np.ones(len(grid), bool)
    if len(ok_cells) == 0:
        return out
    both = np.concatenate([boxes["storage"], boxes["object"]], 1)[ok_cells]
    a_ok = paths_valid(robot, scene, grid.approach[ok_cells], grid.approach_len[ok_cells], p.check(), both)
    r_ok = paths_valid(
        robot, scene, grid.retract[ok_cells], grid.retract_len[ok_cells], p.check(), boxes["storage"][ok_cells],
        object_spheres(p), boxes["storage_attached"][ok_cells],
    )
    # Endpoints: the approach ends and the retract starts at the cell configuration.
    ends = np.abs(grid.approach[ok_cells, 0] - np.asarray(robot.q_initial)).max(-1) < 1e-4
    ends &= np.abs(grid.approach[ok_cells, np.maximum(grid.approach_len[ok_cells] - 1, 0)] - grid.q[ok_cells]).max(-1) < 1e-4
    ends &= np.abs(grid.retract[ok_cells, 0] - grid.q[ok_cells]).max(-1) < 1e-4
    ends &= np.abs(grid.retract[ok_cells, np.maximum(grid.retract_len[ok_cells] - 1, 0)] - np.asarray(robot.q_final)).max(-1) < 1e-4
    out[ok_cells] = a_ok & r_ok & ends
    return out


def revalidate(robot: Robot, grid: CellGrid, scene: Scene, params: GridParams | None = None) -> np.ndarray:
    """Re-check every stored trajectory of the ok cells against a new ``scene`` (densely, approach
    without and retract with the attached object). Only scene collisions are checked: limits, tilt,
    self-collision and the task boxes do not depend on the scene and were verified when stored.
    Returns ``(M,)`` True where the cell is still usable."""
    p = params or GridParams(**grid.params["grid"])
    check = dataclasses.replace(p.check(), scene_only=True)
    ok_cells = np.nonzero(grid.status == OK)[0]
    out = np.zeros(len(grid), bool)
    out[ok_cells] = True
    pad = check.margin + 1e-3
    for k, (paths, lengths, att) in enumerate(
        ((grid.approach, grid.approach_len, None), (grid.retract, grid.retract_len, object_spheres(p)))
    ):
        near = ok_cells[aabb_may_hit(grid.aabb[ok_cells, k], scene, pad)]  # broad phase
        if len(near):
            out[near] &= paths_valid(robot, scene, paths[near], lengths[near], check, None, att)
    return out


def _fingerprint(robot: Robot, spec: WorkspaceSpec, params: GridParams, scene: Scene) -> str:
    h = hashlib.sha256()
    h.update(robot.model_hash.encode())
    h.update(json.dumps(spec.to_dict(), sort_keys=True).encode())
    h.update(json.dumps(dataclasses.asdict(params), sort_keys=True).encode())
    for leaf in (scene.box_center, scene.box_half, scene.box_R, scene.plane_n, scene.plane_d, scene.sphere_center,
                 scene.sphere_radius, scene.capsule_p0, scene.capsule_p1, scene.capsule_radius, scene.box_mask):
        h.update(np.asarray(leaf).tobytes())
    return h.hexdigest()[:16]
