"""The independent re-check: coal on the robot's real collision meshes, link poses from pytorch-kinematics.

Nothing here uses jaxplan's sphere model or its kinematics: the link frames come from pytorch-kinematics'
forward kinematics of the URDF, the geometry from the URDF's ``<collision>`` elements (meshes and
primitives) and the scene's primitives as coal shapes. Benchmarks and tests judge every returned path
with it (`ExactChecker.path_collides`); at ≈ 0.1–1 ms per state it is too slow to be the planner's state check,
and the online planner uses it only in its last fallback (`jaxplan.pick.exact`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from jaxplan.description import urdf_mesh_path
from jaxplan.errors import RobotDescriptionError
from jaxplan.paths import densify
from jaxplan.robot import Robot
from jaxplan.scene import Scene, primitive_lists


def _rpy(rpy: np.ndarray) -> np.ndarray:
    r, p, y = rpy
    Rx = np.array([[1, 0, 0], [0, math.cos(r), -math.sin(r)], [0, math.sin(r), math.cos(r)]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def _origin(el: ET.Element | None) -> np.ndarray:
    T = np.eye(4)
    if el is not None:
        T[:3, :3] = _rpy(np.array([float(v) for v in el.get("rpy", "0 0 0").split()]))
        T[:3, 3] = [float(v) for v in el.get("xyz", "0 0 0").split()]
    return T


def mesh_geometry(path: Path, scale: np.ndarray | None = None):
    """A coal BVH of a mesh file (STL/OBJ/…, read with trimesh)."""
    import coal
    import trimesh

    try:
        m = trimesh.load(path, force="mesh")
    except Exception as e:  # trimesh raises many kinds for missing or malformed files
        raise RobotDescriptionError(f"cannot read mesh {str(path)!r}: {type(e).__name__}: {e}") from None
    v = np.asarray(m.vertices, np.float64) * (1.0 if scale is None else scale)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(m.faces), len(v))
    bvh.addVertices(v)
    bvh.addTriangles(np.asarray(m.faces, np.int64))
    bvh.endModel()
    return bvh


def urdf_collision_geometry(urdf: Path, links: list[str]) -> dict[str, list[tuple[object, np.ndarray]]]:
    """Per link, its URDF ``<collision>`` shapes as (coal geometry, pose in the link frame)."""
    import coal

    root = ET.parse(urdf).getroot()
    out: dict[str, list[tuple[object, np.ndarray]]] = {}
    for link in root.findall("link"):
        name = link.get("name")
        if name not in links:
            continue
        for col in link.findall("collision"):
            T = _origin(col.find("origin"))
            g = col.find("geometry")
            if g is None or len(g) == 0:
                continue
            shape = g[0]
            if shape.tag == "mesh":
                scale = np.array([float(v) for v in shape.get("scale", "1 1 1").split()])
                geom = mesh_geometry(urdf_mesh_path(urdf, shape.get("filename", "")), scale)
            elif shape.tag == "box":
                geom = coal.Box(*[float(v) for v in shape.get("size").split()])
            elif shape.tag == "cylinder":
                geom = coal.Cylinder(float(shape.get("radius")), float(shape.get("length")))
            elif shape.tag == "sphere":
                geom = coal.Sphere(float(shape.get("radius")))
            else:
                raise RobotDescriptionError(f"{str(urdf)!r}: link {name!r} has an unsupported collision shape {shape.tag!r}")
            out.setdefault(name, []).append((geom, T))
    return out


def scene_geometry(scene: Scene) -> list[tuple[object, np.ndarray]]:
    """The scene's primitives as (coal geometry, world pose)."""
    import coal

    planes, boxes, spheres, capsules, cylinders = primitive_lists(scene)
    out = []
    for n, d in planes:
        out.append((coal.Halfspace(np.asarray(n, np.float64), float(d)), np.eye(4)))
    for c, R, h in boxes:
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = R, c
        out.append((coal.Box(*(2.0 * np.asarray(h, np.float64))), T))
    for c, r in spheres:
        T = np.eye(4)
        T[:3, 3] = c
        out.append((coal.Sphere(float(r)), T))
    for shape, items in ((coal.Capsule, capsules), (coal.Cylinder, cylinders)):
        for a, b, r in items:
            a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
            L = float(np.linalg.norm(b - a))
            z = (b - a) / L if L > 1e-12 else np.array([0.0, 0.0, 1.0])
            x = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
            x /= np.linalg.norm(x)
            T = np.eye(4)
            T[:3, :3] = np.stack([x, np.cross(z, x), z], 1)
            T[:3, 3] = (a + b) / 2
            out.append((shape(float(r), L), T))
    return out


def object_geometry(geometry) -> tuple[object, np.ndarray]:
    """The grasped object of a `TaskGeometry` as a coal cylinder in the tool frame (tool z points down into
    it; its top ``grasp_depth`` above the TCP)."""
    import coal

    T = np.eye(4)
    T[2, 3] = geometry.object_height / 2 - (geometry.grasp_depth or 0.0)
    return coal.Cylinder(geometry.object_diameter / 2, geometry.object_height), T


def _local_aabb(g) -> tuple[np.ndarray, np.ndarray]:
    """coal's local AABB of a geometry ``(lo (3,), hi (3,))``; unbounded shapes (a halfspace) get ±inf."""
    g.computeLocalAABB()
    lo, hi = np.array(g.aabb_local.min_, np.float64), np.array(g.aabb_local.max_, np.float64)
    if max(np.abs(lo).max(), np.abs(hi).max()) > 1e12:
        return np.full(3, -np.inf), np.full(3, np.inf)
    return lo, hi


def _box_table(boxes: list[tuple[np.ndarray, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Local boxes ``boxes`` (G,) (`_local_aabb`) as centres ``(G, 3)``, half-extents ``(G, 3)`` and whether each is
    unbounded ``(G,)``."""
    lo, hi = (np.stack(a) for a in zip(*boxes))
    free = ~np.isfinite(lo).all(1)
    lo, hi = np.where(free[:, None], 0.0, lo), np.where(free[:, None], 0.0, hi)
    return (lo + hi) / 2, (hi - lo) / 2, free


def _world_boxes(table: tuple[np.ndarray, np.ndarray, np.ndarray], T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World AABBs ``(lo, hi) (..., G, 3)`` of the local boxes of ``table`` (`_box_table`) at poses
    ``T (..., G, 4, 4)``: each box's centre moved, its half-extents through ``|R|`` (a box that contains the
    rotated local box)."""
    c, h, free = table
    R = T[..., :3, :3]
    wc = np.einsum("...ij,...j->...i", R, np.broadcast_to(c, T.shape[:-2] + (3,))) + T[..., :3, 3]
    wh = np.einsum("...ij,...j->...i", np.abs(R), np.broadcast_to(h, T.shape[:-2] + (3,)))
    wh = np.where(free[:, None], np.inf, wh)
    return wc - wh, wc + wh


def _world_aabbs(boxes: list[tuple[np.ndarray, np.ndarray]], T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_world_boxes` of local boxes ``boxes`` (G,) at poses ``T (..., G, 4, 4)``."""
    return _world_boxes(_box_table(boxes), T)


_PAIRS_PER_CHUNK = 1 << 20
"""Broad-phase box pairs tested per NumPy call (bounds the memory of a chunk of states)."""


def _overlap(lo1, hi1, lo2, hi2, pad: float) -> np.ndarray:
    """Boxes (broadcast) whose gap is at most ``pad`` on every axis."""
    with np.errstate(invalid="ignore"):
        return np.all((lo1 <= hi2 + pad) & (lo2 <= hi1 + pad), axis=-1) | ~np.isfinite(pad)


def _place(tf, T: np.ndarray):
    """Set coal transform ``tf`` to pose ``T (4, 4)`` in place; returns it."""
    tf.setRotation(T[:3, :3])
    tf.setTranslation(T[:3, 3])
    return tf


class ExactChecker:
    """Collision of configurations on the real meshes, with coal (see the module docstring)."""

    def __init__(self, robot: Robot):
        import pytorch_kinematics as pk
        import torch

        self.robot = robot
        urdf = Path(robot.urdf_path)
        self.chain = pk.build_serial_chain_from_urdf(urdf.read_bytes(), robot.tool_link).to(dtype=torch.float64)
        self.links = [n for n in robot.link_names]
        self.T_world_root = np.asarray(robot.T_frame_link, np.float64)[0]  # the mount (identity unless in a cell)
        self.geometry = urdf_collision_geometry(urdf, self.links)
        # The end effector's mesh rides on the URDF tool link (its pose there from the robot's constants).
        self.end_effector = None
        if robot.end_effector_mesh:
            Tl = np.asarray(robot.T_frame_link, np.float64)
            i_tool, i_ee = robot.link_names.index(robot.tool_link), len(robot.link_names) - 2
            self.end_effector = (robot.link_names[i_ee], mesh_geometry(Path(robot.end_effector_mesh)),
                                 np.linalg.inv(Tl[i_tool]) @ Tl[i_ee])
        # Self-collision: the link pairs whose spheres the planner checks (not adjacent, not disabled).
        ia, ib = robot.self_pairs
        pairs = {tuple(sorted((robot.link_names[robot.sphere_link[a]], robot.link_names[robot.sphere_link[b]])))
                 for a, b in zip(ia, ib)}
        known = set(self.geometry) | ({self.end_effector[0]} if self.end_effector is not None else set())
        self.self_pairs = sorted(p for p in pairs if p[0] in known and p[1] in known)
        # The robot's shapes as one table (a row per shape): its link (index into ``_shape_links``), coal geometry,
        # pose on the link and local box; which are checked against obstacles (the links after the first joint:
        # the base never moves, and a cell's mount surface touches it); the self-collision pairs as shape pairs.
        geometry = dict(self.geometry)
        if self.end_effector is not None:
            geometry[self.end_effector[0]] = [(self.end_effector[1], np.eye(4))]
        self._shape_links = [n for n, gs in geometry.items() if gs]
        rows = [(i, g, T) for i, n in enumerate(self._shape_links) for g, T in geometry[n]]
        self._shape_link = np.array([i for i, _, _ in rows], np.int64)
        self._shape_geo = [g for _, g, _ in rows]
        self._shape_T = np.stack([T for _, _, T in rows]) if rows else np.zeros((0, 4, 4))
        self._shape_box = _box_table([_local_aabb(g) for g in self._shape_geo]) if rows else None
        moves = np.array([robot.link_frame[robot.link_names.index(n)] >= 1 for n in self._shape_links], bool)
        self._body = np.flatnonzero(moves[self._shape_link]) if rows else np.zeros(0, np.int64)
        of = lambda n: np.flatnonzero(self._shape_link == self._shape_links.index(n))  # noqa: E731
        pairs = [(u, v) for a, b in self.self_pairs if a in self._shape_links and b in self._shape_links
                 for u in of(a) for v in of(b)]
        self._pair_a, self._pair_b = (np.array(x, np.int64).reshape(-1) for x in (zip(*pairs) if pairs else ([], [])))
        self._obstacle_boxes: tuple | None = None  # (key, obstacles, lo, hi, transforms) of the last obstacle list
        self._last_fk: tuple | None = None

    def _fk(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """pytorch-kinematics' link poses ``(N, 4, 4)`` (URDF root frame) by link name; the last batch's kept, so
        that the TCP and the link poses of the same states (`ExactFallback.valid`) cost one FK call."""
        import torch

        q = np.ascontiguousarray(q, np.float64)
        key = (q.shape, q.tobytes())
        if self._last_fk is None or self._last_fk[0] != key:
            # One torch thread: these batches are small (an edge's states, a query's goals), and a second OpenMP
            # thread spins on the other core after every parallel region, slowing the JAX query that follows
            # (UR10 online p50 / p95 measured 5.2 / 10.3 ms with a coal re-check after each query, 4.7 / 7.4 ms with this).
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                with torch.no_grad():  # every frame as one tensor (no Transform3d per frame: ~25 % less per call)
                    _, th = self.chain.convert_serial_inputs_to_chain_inputs(torch.as_tensor(q), False)
                    T = self.chain.forward_kinematics_tensor(th).double().numpy()
            finally:
                torch.set_num_threads(threads)
            self._last_fk = (key, {self.chain.idx_to_frame[i]: T[i] for i in range(len(T))})
        return self._last_fk[1]

    def link_poses(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """World pose ``(N, 4, 4)`` of every link with collision geometry, from pytorch-kinematics."""
        fk = self._fk(q)
        root = self.T_world_root  # pytorch-kinematics' poses are in the URDF root; the robot may stand in a cell
        out = {n: root @ fk[n] for n in self.geometry if n in fk}
        if self.end_effector is not None:
            name, _, T = self.end_effector
            out[name] = root @ fk[self.robot.tool_link] @ T
        return out

    def tcp_poses(self, q: np.ndarray) -> np.ndarray:
        """The TCP's world pose ``(N, 4, 4)``: the URDF tool link's, times the robot's constant tool offset."""
        Tl = np.asarray(self.robot.T_frame_link, np.float64)
        offset = np.linalg.inv(Tl[self.robot.link_names.index(self.robot.tool_link)]) @ Tl[-1]
        return self.T_world_root @ self._fk(q)[self.robot.tool_link] @ offset

    def collides(self, q: np.ndarray, scene: Scene, margin: float = 0.0, attached: tuple | None = None,
                 self_collision: bool = True) -> np.ndarray:
        """``(N,)``: configurations ``q (N, dof)`` whose meshes (or the attached object, a tuple from
        `object_geometry`) come within ``margin`` of the scene, or whose non-adjacent links touch."""
        return self.collides_with(q, scene_geometry(scene), margin, attached, self_collision)

    def collides_with(self, q: np.ndarray, obstacles: list[tuple[object, np.ndarray]], margin: float = 0.0,
                      attached: tuple | None = None, self_collision: bool | np.ndarray = True,
                      broadphase: bool = True) -> np.ndarray:
        """`collides` against obstacles given as (coal geometry, world pose ``(4, 4)``), e.g. one mesh;
        ``self_collision`` also as ``(N,)``: the states whose self pairs are checked.

        As in the planner's check, the links before the first joint (the base) are not checked against obstacles:
        they never move, and a cell's mount surface touches them (self-collision pairs still include them).
        ``broadphase``: coal is asked only about pairs whose world AABBs (coal's local boxes, transformed) come
        within the margin (+ 1 mm) of each other; no other pair can be within the margin, so the answer is the
        same as with every pair (False: every pair, the reference the broad phase is tested against)."""
        import coal

        q = np.atleast_2d(np.asarray(q, np.float64))
        N = len(q)
        if N == 0:
            return np.zeros(0, bool)
        req = coal.CollisionRequest()
        req.security_margin = float(margin)
        pad = float(margin) + 1e-3 if broadphase else math.inf
        # One result and one transform, reused (set in place) for every coal call: building them per call cost
        # more than most calls themselves (~11 µs per transform, ~4 µs per result, ~25 µs per call here).
        res, tf1, tf2 = coal.CollisionResult(), coal.Transform3s(), coal.Transform3s()

        def hit(g1, T1: np.ndarray, g2, tf) -> bool:
            res.clear()
            return coal.collide(g1, _place(tf1, T1), g2, tf, req, res) > 0

        out = np.zeros(N, bool)
        if not len(self._shape_geo) and attached is None:
            return out
        # Every shape's world pose (N, S, 4, 4) and world box (N, S, 3): one product, one box transform.
        poses = self.link_poses(q)
        P = np.stack([poses[n] for n in self._shape_links], 1) if self._shape_links else np.zeros((N, 0, 4, 4))
        W = P[:, self._shape_link] @ self._shape_T
        lo, hi = _world_boxes(self._shape_box, W) if len(self._shape_geo) else (np.zeros((N, 0, 3)),) * 2
        geo, body = self._shape_geo, self._body
        if attached is not None:  # the held object: one more moving shape, on the TCP
            Ta = (self.tcp_poses(q) @ attached[1])[:, None]
            a_lo, a_hi = _world_aabbs([_local_aabb(attached[0])], Ta)
            W, lo, hi = np.concatenate([W, Ta], 1), np.concatenate([lo, a_lo], 1), np.concatenate([hi, a_hi], 1)
            geo, body = geo + [attached[0]], np.append(body, len(geo))
        if len(body) and obstacles:
            o_lo, o_hi, o_tf = self._obstacles(obstacles)
            b_lo, b_hi = lo[:, body], hi[:, body]  # (N, B, 3)
            o_idx = np.flatnonzero(_overlap(b_lo.min((0, 1)), b_hi.max((0, 1)), o_lo, o_hi, pad))  # any body may reach
            if len(o_idx):
                n_lo, n_hi = o_lo[o_idx], o_hi[o_idx]
                step = max(1, _PAIRS_PER_CHUNK // (len(body) * len(o_idx)))
                for s in range(0, N, step):  # candidate pairs (state, body shape, obstacle) of a chunk of states
                    cand = np.argwhere(_overlap(b_lo[s : s + step, :, None], b_hi[s : s + step, :, None], n_lo, n_hi, pad))
                    for k, b, o in cand.tolist():
                        k += s
                        if not out[k] and hit(geo[body[b]], W[k, body[b]], obstacles[o_idx[o]][0], o_tf[o_idx[o]]):
                            out[k] = True
        ks = np.flatnonzero(~out & np.broadcast_to(np.asarray(self_collision, bool), (N,)))
        if len(self._pair_a) and len(ks):  # every shape pair of the self pairs at once
            pa, pb = self._pair_a, self._pair_b
            cand = np.argwhere(_overlap(lo[ks][:, pa], hi[ks][:, pa], lo[ks][:, pb], hi[ks][:, pb], pad))
            for r, p in cand.tolist():
                k, u, v = ks[r], pa[p], pb[p]
                if not out[k] and hit(geo[u], W[k, u], geo[v], _place(tf2, W[k, v])):
                    out[k] = True
        return out

    def _obstacles(self, obstacles: list[tuple[object, np.ndarray]]) -> tuple[np.ndarray, np.ndarray, list]:
        """World boxes ``(O, 3)`` and coal transforms of obstacles (coal geometry, pose), kept while the same
        geometries and pose arrays come again (a planner checks many batches against one scene; a pose changed in
        place is not noticed: scenes are built anew, `scene_geometry`)."""
        import coal

        key = tuple((id(g), id(T)) for g, T in obstacles)
        if self._obstacle_boxes is None or self._obstacle_boxes[0] != key:
            lo, hi = (a[0] for a in _world_aabbs([_local_aabb(g) for g, _ in obstacles],
                                                 np.stack([T for _, T in obstacles])[None]))
            tfs = [_place(coal.Transform3s(), np.asarray(T, np.float64)) for _, T in obstacles]
            self._obstacle_boxes = (key, obstacles, lo, hi, tfs)  # (the list kept: its ids stay valid)
        return self._obstacle_boxes[2:]

    def path_collides(self, path: np.ndarray, scene: Scene, *, resolution_deg: float = 0.5, margin: float = 0.0,
                      attached: tuple | None = None, self_collision: bool = True) -> bool:
        """Whether any state of the joint path ``(T, dof)``, densified to ``resolution_deg``, collides."""
        dense = densify(np.asarray(path, np.float64), math.radians(resolution_deg))
        return bool(self.collides(dense, scene, margin, attached, self_collision).any())


__all__ = ["ExactChecker", "mesh_geometry", "object_geometry", "scene_geometry", "urdf_collision_geometry"]
