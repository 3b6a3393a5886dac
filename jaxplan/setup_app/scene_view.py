"""Drawing the set-up in viser's 3-D view: the robot (URDF visual meshes posed by jaxplan's own FK, so the mount
is included) with its collision spheres, the cell's fixed environment, the pick regions, the pose-grid preview
coloured by reachability, and the planner trials (targets and tool paths).

Rotations reach viser as ``wxyz`` quaternions; that conversion happens here only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh
import viser
import viser.transforms as vtf

from jaxplan.cell import Cell, rpy_matrix
from jaxplan.collision import sphere_centers
from jaxplan.kinematics import link_poses, tool_pose
from jaxplan.paths import densify
from jaxplan.robot import Robot
from jaxplan.setup_app.preview import Preview
from jaxplan.setup_app.state import RegionDraft
from jaxplan.setup_app.trial import TrialReport

ROBOT_COLOR = (190, 196, 204)
SPHERE_COLOR = (90, 160, 255)
BAD_COLOR = (235, 40, 40)
ENV_COLOR = (150, 150, 160)
REGION_COLOR = (80, 200, 120)
SELECTED_COLOR = (255, 170, 30)
REACH_COLORS = {"all": (30, 170, 60), "some": (240, 170, 20), "ik_only": (150, 90, 220), "none": (225, 40, 40)}
"""Preview points: every yaw reachable on the chart / some / IK exists off the chart / out of reach."""
PATH_COLORS = {"approach": (40, 110, 255), "retract": (255, 150, 30)}


def wxyz(R: np.ndarray) -> np.ndarray:
    """Rotation matrix ``(3, 3)`` → viser's ``wxyz`` quaternion."""
    return np.asarray(vtf.SO3.from_matrix(np.asarray(R, np.float64)).wxyz)


def link_meshes(robot: Robot) -> dict[str, tuple[trimesh.Trimesh, np.ndarray]]:
    """Visual mesh and its origin (4x4, in the link frame) per link of ``robot.link_names`` (URDF visuals, and the
    end effector's mesh in the frame of its mount link)."""
    from jaxplan.viz import link_mesh_files  # the recordings' list of URDF visuals

    out = {name: (trimesh.load(path, force="mesh"), T) for name, (path, T) in link_mesh_files(robot).items()
           if path.is_file()}
    if robot.end_effector_mesh and Path(robot.end_effector_mesh).is_file():
        out[robot.link_names[-2]] = (trimesh.load(robot.end_effector_mesh, force="mesh"), np.eye(4))
    return out


def _axis_pose(p0, p1) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre, ``wxyz`` and length of a cylinder from ``p0`` to ``p1`` (viser cylinders run along z)."""
    a, b = np.asarray(p0, float), np.asarray(p1, float)
    L = float(np.linalg.norm(b - a))
    z = (b - a) / max(L, 1e-12)
    x = np.cross(z, [1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0])
    x /= np.linalg.norm(x)
    return (a + b) / 2, wxyz(np.stack([x, np.cross(z, x), z], 1)), L


class SceneView:
    """The 3-D view of one viser server (see the module docstring)."""

    def __init__(self, server: viser.ViserServer):
        self.server = server
        self.scene = server.scene
        self._links: dict[str, object] = {}
        self._spheres = None
        self._robot: Robot | None = None
        self._groups: dict[str, object] = {}
        ico = trimesh.creation.icosphere(subdivisions=2)
        self._ico = (np.asarray(ico.vertices, np.float32), np.asarray(ico.faces, np.uint32))
        # Software WebGL (no GPU) renders every frame on the CPU: no shadows keeps the page responsive.
        self.scene.configure_default_lights(cast_shadow=False)
        self.scene.add_grid("/ground", width=6.0, height=6.0, cell_size=0.25, section_size=1.0, shadow_opacity=0.0)

    def _fresh(self, name: str, visible: bool = True):
        """An empty group node ``name`` (the previous one and all its children removed)."""
        old = self._groups.pop(name, None)
        if old is not None:
            old.remove()
        self._groups[name] = self.scene.add_frame(name, show_axes=False, visible=visible)
        return self._groups[name]

    def show_group(self, name: str, visible: bool) -> None:
        if name in self._groups:
            self._groups[name].visible = visible

    # -- robot -------------------------------------------------------------------------------------

    def set_robot(self, robot: Robot) -> None:
        """Replace the drawn robot (meshes once; `show_configuration` moves them)."""
        for h in list(self._links.values()):
            h.remove()
        self._links = {}
        if self._spheres is not None:
            self._spheres.remove()
            self._spheres = None
        self._robot = robot
        for name, (mesh, T) in link_meshes(robot).items():
            self._links[name] = self.scene.add_frame(f"/robot/{name}", show_axes=False)
            mesh = mesh.copy()
            mesh.apply_transform(T)
            color = (70, 70, 80) if robot.end_effector and name == robot.link_names[-2] and name not in ("tool0",) \
                else ROBOT_COLOR
            self.scene.add_mesh_simple(f"/robot/{name}/visual", np.asarray(mesh.vertices, np.float32),
                                       np.asarray(mesh.faces, np.uint32), color=color)
        S = robot.num_spheres
        if S:
            self._spheres = self.scene.add_batched_meshes_simple(
                "/robot_spheres", self._ico[0], self._ico[1], batched_wxyzs=np.tile([1.0, 0, 0, 0], (S, 1)),
                batched_positions=np.zeros((S, 3)), batched_scales=np.asarray(robot.sphere_radius, np.float32),
                batched_colors=np.tile(np.asarray(SPHERE_COLOR, np.uint8), (S, 1)), opacity=0.35, lod="off",
                cast_shadow=False, receive_shadow=False)

    def show_configuration(self, robot: Robot, q: np.ndarray, bad_spheres: np.ndarray | None = None) -> np.ndarray:
        """Pose the robot at ``q (dof,)`` (spheres in red where ``bad_spheres``); returns the tool pose (4, 4)."""
        q32 = np.asarray(q, np.float32)[None]
        Ts = np.asarray(link_poses(robot, q32))[0]
        for i, name in enumerate(robot.link_names):
            h = self._links.get(name)
            if h is not None:
                h.position, h.wxyz = Ts[i, :3, 3], wxyz(Ts[i, :3, :3])
        if self._spheres is not None:
            c = np.asarray(sphere_centers(robot, q32))[0]
            colors = np.tile(np.asarray(SPHERE_COLOR, np.uint8), (len(c), 1))
            if bad_spheres is not None:
                colors[np.asarray(bad_spheres, bool)] = BAD_COLOR
            self._spheres.batched_positions = c.astype(np.float32)
            self._spheres.batched_colors = colors
        return np.asarray(tool_pose(robot, q32))[0]

    def show_spheres(self, visible: bool) -> None:
        if self._spheres is not None:
            self._spheres.visible = visible

    # -- environment -------------------------------------------------------------------------------

    def set_environment(self, cell: Cell | None, visible: bool = True) -> None:
        """Draw the cell's fixed environment under ``/environment`` (each object by its name)."""
        self._fresh("/environment", visible)
        if cell is None:
            return
        for o in cell.environment:
            p, e = o.params, f"/environment/{o.name.replace('/', '_')}"
            if o.kind == "box":
                self.scene.add_box(e, dimensions=tuple(p["size"]), color=ENV_COLOR, position=p["center"],
                                   wxyz=wxyz(rpy_matrix(p.get("rpy", (0, 0, 0)))), opacity=0.8)
            elif o.kind == "sphere":
                self.scene.add_icosphere(e, radius=p["radius"], color=ENV_COLOR, position=p["center"], opacity=0.8)
            elif o.kind in ("capsule", "cylinder"):
                c, q, L = _axis_pose(p["p0"], p["p1"])
                self.scene.add_cylinder(e, radius=p["radius"], height=L, color=ENV_COLOR, position=c, wxyz=q)
                if o.kind == "capsule":
                    for k, end in enumerate((p["p0"], p["p1"])):
                        self.scene.add_icosphere(f"{e}_cap{k}", radius=p["radius"], color=ENV_COLOR, position=end)
            elif o.kind == "mesh":
                m = trimesh.load(p["file"], force="mesh")
                self.scene.add_mesh_simple(e, np.asarray(m.vertices, np.float32) * float(p.get("scale", 1.0)),
                                           np.asarray(m.faces, np.uint32), color=ENV_COLOR,
                                           position=p.get("xyz", (0, 0, 0)), wxyz=wxyz(rpy_matrix(p.get("rpy", (0, 0, 0)))),
                                           side="double", opacity=0.8)
            elif o.kind == "plane":
                n = np.asarray(p["normal"], float)
                n /= np.linalg.norm(n)
                x = np.cross(n, [1.0, 0, 0] if abs(n[0]) < 0.9 else [0, 1.0, 0])
                x /= np.linalg.norm(x)
                R = np.stack([x, np.cross(n, x), n], 1)
                self.scene.add_box(e, dimensions=(5.0, 5.0, 0.004), color=(215, 215, 220),
                                   position=n * p["offset"] - n * 0.003, wxyz=wxyz(R), opacity=0.5)

    # -- regions and preview -----------------------------------------------------------------------

    def set_regions(self, regions: list[RegionDraft], selected: int) -> None:
        """Translucent pick regions (the selected one in orange)."""
        self._fresh("/regions")
        for k, r in enumerate(regions):
            color = SELECTED_COLOR if k == selected else REGION_COLOR
            e = f"/regions/r{k}"
            lo, hi = (np.asarray(v, float) for v in r.bounds())
            if r.shape == "box":
                size = np.maximum(hi - lo, 1e-3)
                self.scene.add_box(e, dimensions=tuple(size), color=color, position=(lo + hi) / 2, opacity=0.25,
                                   cast_shadow=False)
            elif r.shape == "cylinder":
                h = max(hi[2] - lo[2], 1e-3)
                self.scene.add_cylinder(e, radius=max(r.radius, 1e-3), height=h, color=color, opacity=0.25,
                                        position=(r.center[0], r.center[1], (lo[2] + hi[2]) / 2), cast_shadow=False)
            else:
                self.scene.add_icosphere(e, radius=max(r.radius, 1e-3), color=color, position=r.center, opacity=0.25,
                                         cast_shadow=False)
            self.scene.add_label(f"{e}/label", r.name, position=(0, 0, 0))

    def set_preview(self, preview: Preview | None) -> None:
        """The pose grid's positions coloured by how many of their yaws are reachable."""
        self._fresh("/preview")
        if preview is None or len(preview.positions) == 0:
            return
        pos, frac, anyik = preview.per_position()
        colors = np.empty((len(pos), 3), np.uint8)
        colors[:] = REACH_COLORS["none"]
        colors[anyik] = REACH_COLORS["ik_only"]
        colors[frac > 0] = REACH_COLORS["some"]
        colors[frac >= 1] = REACH_COLORS["all"]
        self.scene.add_point_cloud("/preview/points", pos.astype(np.float32), colors, point_size=0.03, point_shape="circle",
                                   precision="float32")

    # -- planner trials ----------------------------------------------------------------------------

    def set_trials(self, robot: Robot | None, report: TrialReport | None) -> None:
        """Targets (green / red, with the reason of a failure as a label) and the tool paths of the trials."""
        self._fresh("/trials")
        if report is None or robot is None:
            return
        segs = {"approach": [], "retract": []}
        for k, t in enumerate(report.trials):
            color = (30, 170, 60) if t.success else BAD_COLOR
            self.scene.add_icosphere(f"/trials/target{k}", radius=0.025, color=color, position=t.position)
            label = f"#{k + 1}" + ("" if t.success else f" {t.reason}")
            self.scene.add_label(f"/trials/target{k}/label", label, position=(0.03, 0, 0.03))
            for kind, path in (("approach", t.approach_path), ("retract", t.retract_path)):
                if path is None:
                    continue
                dense = densify(np.asarray(path, np.float64), np.radians(3.0)).astype(np.float32)
                p = np.asarray(tool_pose(robot, dense))[:, :3, 3]
                if len(p) > 1:
                    segs[kind].append(np.stack([p[:-1], p[1:]], 1))
        for kind, s in segs.items():
            if s:
                self.scene.add_line_segments(f"/trials/{kind}", np.concatenate(s).astype(np.float32),
                                             PATH_COLORS[kind], thickness=0.006)


__all__ = ["BAD_COLOR", "PATH_COLORS", "REACH_COLORS", "SceneView", "link_meshes", "wxyz"]
