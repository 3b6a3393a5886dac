"""Rerun recordings (.rrd): the robot from its URDF meshes, the pose grid coloured by status (thesis
Figs 4.7/4.8), selectable trajectories, work cells' fixed environments and pick results. Quaternions are
converted to Rerun's xyzw here only."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np

from jaxplan._files import atomic_path
from jaxplan.cell import rpy_matrix
from jaxplan.description import parse_urdf
from jaxplan.grid.store import STATUS, CellGrid
from jaxplan.kinematics import link_poses, tool_pose
from jaxplan.paths import densify, densify_batch
from jaxplan.robot import Robot

STATUS_COLORS = {
    "ok": (230, 80, 200),  # pink, as thesis Fig 4.7
    "unreachable": (150, 150, 150),
    "approach_failed": (60, 90, 230),  # blue
    "retract_failed": (60, 200, 230),
    "verify_failed": (230, 40, 40),
}


def _quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(*B, 3, 3)`` → quaternions ``(*B, 4)`` in Rerun's xyzw order."""
    R = np.asarray(R, np.float64)
    w = np.sqrt(np.maximum(0.0, 1.0 + R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2])) / 2
    x = np.sqrt(np.maximum(0.0, 1.0 + R[..., 0, 0] - R[..., 1, 1] - R[..., 2, 2])) / 2
    y = np.sqrt(np.maximum(0.0, 1.0 - R[..., 0, 0] + R[..., 1, 1] - R[..., 2, 2])) / 2
    z = np.sqrt(np.maximum(0.0, 1.0 - R[..., 0, 0] - R[..., 1, 1] + R[..., 2, 2])) / 2
    x = np.copysign(x, R[..., 2, 1] - R[..., 1, 2])
    y = np.copysign(y, R[..., 0, 2] - R[..., 2, 0])
    z = np.copysign(z, R[..., 1, 0] - R[..., 0, 1])
    return np.stack([x, y, z, w], -1)


def link_mesh_files(robot: Robot) -> dict[str, tuple[Path, np.ndarray]]:
    """Visual mesh file and its origin (4x4, in the link frame) per link, read with pytorch-kinematics."""
    urdf = Path(robot.urdf_path)
    chain = parse_urdf(urdf)
    out = {}
    for name in robot.link_names:
        frame = chain.find_frame(name + "_frame") or chain.find_frame(name)
        if frame is None:
            continue
        for v in frame.link.visuals:
            if v.geom_type == "mesh" and v.geom_param:
                fn = v.geom_param[0] if isinstance(v.geom_param, (tuple, list)) else v.geom_param
                T = np.eye(4) if v.offset is None else v.offset.get_matrix()[0].double().numpy()
                out[name] = (urdf.parent / fn, T)
    return out


def log_robot_model(robot: Robot, entity: str = "world/robot") -> list[str]:
    """Log each link's mesh once (static); returns the link names that have a mesh."""
    import rerun as rr

    meshes = link_mesh_files(robot)
    if robot.end_effector_mesh:  # the end effector's mesh is in the frame of its link
        meshes[robot.link_names[-2]] = (Path(robot.end_effector_mesh), np.eye(4))
    for name, (path, T) in meshes.items():
        rr.log(f"{entity}/{name}/mesh", rr.Transform3D(translation=T[:3, 3], quaternion=_quat_xyzw(T[:3, :3])), static=True)
        rr.log(f"{entity}/{name}/mesh", rr.Asset3D(path=path), static=True)
    return list(meshes)


def log_robot_state(robot: Robot, q: np.ndarray, entity: str = "world/robot", links: list[str] | None = None,
                    Ts: np.ndarray | None = None) -> None:
    """Log the link transforms of configuration ``q (dof,)`` (or precomputed ``Ts``) at the current time."""
    import rerun as rr

    Ts = np.asarray(link_poses(robot, np.asarray(q)[None]))[0] if Ts is None else Ts
    for i, name in enumerate(robot.link_names):
        if links is not None and name not in links:
            continue
        rr.log(f"{entity}/{name}", rr.Transform3D(translation=Ts[i, :3, 3], quaternion=_quat_xyzw(Ts[i, :3, :3])))


def log_grid(grid: CellGrid, entity: str = "world/grid") -> dict[str, int]:
    """The grid poses as points coloured by status; returns the point count per status."""
    import rerun as rr

    counts = {}
    pos = grid.poses[:, :3, 3]
    for i, s in enumerate(STATUS):
        m = grid.status == i
        counts[s] = int(m.sum())
        if m.any():
            rr.log(f"{entity}/{s}", rr.Points3D(pos[m], colors=STATUS_COLORS[s], radii=0.008), static=True)
    return counts


def log_trajectories(robot: Robot, grid: CellGrid, cells: list[int], entity: str = "world/trajectories") -> None:
    """Tool paths of the approach (blue) and retract (orange) of the chosen cells, one entity each."""
    import rerun as rr

    for kind, paths, lengths, color in (
        ("approach", grid.approach, grid.approach_len, (40, 110, 255)),
        ("retract", grid.retract, grid.retract_len, (255, 150, 30)),
    ):
        cs = np.asarray([c for c in cells if lengths[c] > 0], int)
        if len(cs) == 0:
            continue
        dense, owner = densify_batch(paths[cs], lengths[cs], np.radians(2.0))
        order = np.argsort(owner, kind="stable")  # densify_batch lists first samples first
        p = np.asarray(tool_pose(robot, dense[order].astype(np.float32)))[:, :3, 3]
        for i, c in enumerate(cs):
            strip = p[owner[order] == i]
            rr.log(f"{entity}/cell_{c:05d}/{kind}", rr.LineStrips3D([strip], colors=color, radii=0.004), static=True)


@contextlib.contextmanager
def _recording(path: str | Path, name: str):
    """A recording written to a temporary file beside ``path`` and renamed to it when complete (atomic)."""
    import rerun as rr

    with atomic_path(path, suffix=".rrd.tmp") as tmp:
        rec = rr.RecordingStream(name)
        with rec:
            rr.save(str(tmp))
            rr.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
            yield
        rec.flush()
        del rec


def _sample_cells(grid: CellGrid, n: int) -> list[int]:
    ok = np.nonzero(grid.ok)[0]
    return [int(c) for c in ok[np.linspace(0, len(ok) - 1, min(n, len(ok))).astype(int)]] if len(ok) else []


def _animate(robot: Robot, grid: CellGrid, cells: list[int], links: list[str], step0: int = 0,
             entity: str = "world/robot") -> int:
    """Approach + retract of ``cells`` on the ``step`` timeline from ``step0``; returns the next step."""
    import rerun as rr

    qs = [densify(paths[c, : lengths[c]], np.radians(3.0)) for c in cells
          for paths, lengths in ((grid.approach, grid.approach_len), (grid.retract, grid.retract_len))]
    if not qs:
        return step0
    qs = np.concatenate(qs).astype(np.float32)
    Ts = np.asarray(link_poses(robot, qs))
    for k, (q, T) in enumerate(zip(qs, Ts)):
        rr.set_time("step", sequence=step0 + k)
        log_robot_state(robot, q, entity=entity, links=links, Ts=T)
    return step0 + len(qs)


def record_grid(robot: Robot, grid: CellGrid, path: str | Path, n_trajectories: int = 12, animate: int = 2,
                scene=None) -> Path:
    """Write a recording of a grid to ``path`` (.rrd), atomically: the robot, the poses coloured by status,
    ``n_trajectories`` stored motions, and ``animate`` ok cells' approach + retract on the ``step`` timeline."""
    import rerun as rr

    with _recording(path, f"jaxplan_{grid.name}"):
        links = log_robot_model(robot)
        if scene is not None:
            log_scene(scene)
        log_grid(grid)
        pick = _sample_cells(grid, n_trajectories)
        log_trajectories(robot, grid, pick)
        if _animate(robot, grid, pick[:animate], links) == 0:
            rr.set_time("step", sequence=0)
            log_robot_state(robot, np.asarray(robot.q_initial), links=links)
    return Path(path)


def log_environment(cell, entity: str = "world/cell") -> None:
    """A work cell's fixed environment, each object under its own name (meshes as their mesh files)."""
    import rerun as rr

    color = (150, 150, 160)
    for o in cell.environment:
        p, e = o.params, f"{entity}/{o.name}"
        if o.kind == "box":
            R = rpy_matrix(p.get("rpy", (0, 0, 0)))
            rr.log(e, rr.Boxes3D(centers=[p["center"]], half_sizes=[np.asarray(p["size"]) / 2],
                                 quaternions=[_quat_xyzw(R)], colors=color, fill_mode="solid"), static=True)
        elif o.kind == "sphere":
            rr.log(e, rr.Ellipsoids3D(centers=[p["center"]], half_sizes=[[p["radius"]] * 3], colors=color), static=True)
        elif o.kind in ("capsule", "cylinder"):
            a, b = np.asarray(p["p0"]), np.asarray(p["p1"])
            L = float(np.linalg.norm(b - a))
            z = (b - a) / L
            x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
            x /= np.linalg.norm(x)
            q = _quat_xyzw(np.stack([x, np.cross(z, x), z], 1))
            if o.kind == "capsule":
                rr.log(e, rr.Capsules3D(lengths=[L], radii=[p["radius"]], translations=[a], quaternions=[q],
                                        colors=color), static=True)
            else:
                rr.log(e, rr.Cylinders3D(lengths=[L], radii=[p["radius"]], centers=[(a + b) / 2], quaternions=[q],
                                         colors=color, fill_mode="solid"), static=True)
        elif o.kind == "mesh":
            R = rpy_matrix(p.get("rpy", (0, 0, 0)))
            rr.log(e, rr.Transform3D(translation=p.get("xyz", [0, 0, 0]), quaternion=_quat_xyzw(R),
                                     scale=p.get("scale", 1.0)), static=True)
            rr.log(e, rr.Asset3D(path=p["file"]), static=True)
        elif o.kind == "plane" and np.allclose(np.abs(p["normal"]), [0, 0, 1]):
            rr.log(e, rr.Boxes3D(centers=[[0, 0, p["offset"] - 0.005]], half_sizes=[[2.5, 2.5, 0.005]],
                                 colors=(200, 200, 200)), static=True)


def record_cell(cell, grids: dict, path: str | Path, n_trajectories: int = 6, animate: int = 1) -> Path:
    """A recording of a work cell: its fixed environment, and per task the pose grid coloured by status,
    ``n_trajectories`` stored motions and ``animate`` animated pick cycles (``step`` timeline)."""
    with _recording(path, f"jaxplan_{cell.name}"):
        log_environment(cell)
        links = log_robot_model(cell.robot)  # one arm: the tasks differ in configurations, not in geometry
        step = 0
        for name, grid in grids.items():
            robot = cell.task_robot(name)
            log_grid(grid, f"world/tasks/{name}/grid")
            pick = _sample_cells(grid, n_trajectories)
            log_trajectories(robot, grid, pick, f"world/tasks/{name}/trajectories")
            step = _animate(robot, grid, pick[:animate], links, step)
    return Path(path)


SEGMENT_COLORS = {"stored": (40, 110, 255), "online": (235, 50, 50),  # thesis Fig 4.9: pre-computed blue, online red
                  "warped": (150, 60, 220)}  # a stored motion moved onto the target online (`jaxplan.pick.warp`)


def _z_to(d: np.ndarray) -> np.ndarray:
    """Rotations ``(N, 3, 3)`` whose z axis is the unit direction ``d (N, 3)`` (x, y any orthonormal completion)."""
    d = np.asarray(d, np.float64) / np.linalg.norm(d, axis=-1, keepdims=True)
    a = np.where(np.abs(d[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    x = np.cross(a, d)
    x /= np.linalg.norm(x, axis=-1, keepdims=True)
    return np.stack([x, np.cross(d, x), d], -1)


def log_scene(scene, entity: str = "world/scene") -> None:
    """Every obstacle of a `Scene` (static): boxes, spheres, capsules, cylinders, and half-spaces as a 5 × 5 m slab
    on their obstacle side."""
    import rerun as rr

    color = (120, 120, 120)
    for kind, draw in (("capsule", "Capsules3D"), ("cylinder", "Cylinders3D")):
        m = np.asarray(getattr(scene, f"{kind}_mask"))
        if m.any():
            p0, p1 = (np.asarray(getattr(scene, f"{kind}_{e}"), np.float64)[m] for e in ("p0", "p1"))
            axis = p1 - p0
            length = np.linalg.norm(axis, axis=-1)
            q = _quat_xyzw(_z_to(np.where(length[:, None] > 0, axis, [[0.0, 0.0, 1.0]])))
            r = np.asarray(getattr(scene, f"{kind}_radius"))[m]
            where = {"translations": p0} if kind == "capsule" else {"centers": (p0 + p1) / 2}  # (a capsule from p0)
            rr.log(f"{entity}/{kind}s", getattr(rr, draw)(lengths=length, radii=r, quaternions=q, colors=color, **where),
                   static=True)
    pm = np.asarray(scene.plane_mask)
    if pm.any():  # obstacle side n·x < d: a thin slab just below the boundary
        n, d = np.asarray(scene.plane_n, np.float64)[pm], np.asarray(scene.plane_d, np.float64)[pm]
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        rr.log(f"{entity}/planes", rr.Boxes3D(centers=n * (d[:, None] - 0.005), half_sizes=[[2.5, 2.5, 0.005]] * len(d),
                                              quaternions=_quat_xyzw(_z_to(n)), colors=(200, 200, 200)), static=True)

    bm = np.asarray(scene.box_mask)
    if bm.any():
        R = np.asarray(scene.box_R)[bm]
        rr.log(f"{entity}/boxes", rr.Boxes3D(centers=np.asarray(scene.box_center)[bm], half_sizes=np.asarray(scene.box_half)[bm],
                                            quaternions=_quat_xyzw(R), colors=(120, 120, 120)), static=True)
    sm = np.asarray(scene.sphere_mask)
    if sm.any():
        rr.log(f"{entity}/spheres", rr.Points3D(np.asarray(scene.sphere_center)[sm], radii=np.asarray(scene.sphere_radius)[sm],
                                               colors=(150, 150, 150)), static=True)


def record_pick(robot: Robot, scene, results: list, path: str | Path, target_poses: list[np.ndarray] = (),
                cell=None) -> Path:
    """A recording of pick results: scene (and a work cell's environment), targets, each segment's tool path
    coloured by provenance (stored blue, online red), and the time-parameterized motion on the ``time``
    timeline (seconds)."""
    import rerun as rr

    with _recording(path, "jaxplan_pick"):
        links = log_robot_model(robot)
        log_scene(scene)
        if cell is not None:
            log_environment(cell)
        for i, T in enumerate(target_poses):
            rr.log(f"world/targets/{i}", rr.Transform3D(translation=T[:3, 3], quaternion=_quat_xyzw(T[:3, :3])), static=True)
            rr.log(f"world/targets/{i}", rr.TransformAxes3D(0.1) if hasattr(rr, "TransformAxes3D") else rr.Points3D([[0, 0, 0]]), static=True)
        t0 = 0.0
        for k, res in enumerate(results):
            if not res.success:
                continue
            bounds = [s for s, _ in res.segments] + [len(res.path) - 1]
            for j, (start, label) in enumerate(res.segments):
                seg = densify(res.path[start : bounds[j + 1] + 1], np.radians(2.0)).astype(np.float32)
                p = np.asarray(tool_pose(robot, seg))[:, :3, 3]
                rr.log(f"world/motions/{k}/{j}_{label}", rr.LineStrips3D([p], colors=SEGMENT_COLORS.get(label, (0, 200, 0)),
                                                                       radii=0.005), static=True)
            tr = res.trajectory
            ts = np.arange(0.0, tr.duration, 0.05)
            qs = tr.sample(ts).astype(np.float32)
            Ts = np.asarray(link_poses(robot, qs))
            for t, q, T in zip(ts, qs, Ts):
                rr.set_time("time", duration=t0 + float(t))
                log_robot_state(robot, q, links=links, Ts=T)
            t0 += tr.duration + 0.5
    return Path(path)
