"""Mesh and sphere-union geometry shared by `fit_spheres.py`, `make_fanuc_20m_meshes.py` and the tests.

Everything is plain numpy in float64 on (N, 3) point arrays and (F, 3, 3) triangle arrays, metres.

* `subdivide`: longest-edge bisection of triangles until every edge is <= ``max_edge``. Every point of a
  triangle whose longest edge is l lies within l/sqrt(3) of one of its three vertices (see `COVER_FACTOR`),
  so the vertices of the subdivision are a certificate set for the whole surface.
* `MeshQuery`: exact point-to-mesh distance (coal's BVH distance to a radius-0 sphere) and inside/outside
  from the generalized winding number
  (Jacobson et al., "Robust Inside-Outside Segmentation using Generalized Winding Numbers", SIGGRAPH 2013;
  solid angle of a triangle after Van Oosterom & Strackee 1983). The winding number decides inside/outside
  also for meshes with small holes (the UR10 forearm STL is not watertight).
* `union_excess`, `sample_surface`, `sample_union_surface`, `link_metrics`: the coverage and protrusion
  metrics (definitions in `link_metrics`).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from jaxplan._toml import read_toml
from jaxplan.errors import RobotDescriptionError, finite_number, is_number, where

ROOT = Path(__file__).resolve().parent.parent
ROBOTS_DIR = ROOT / "robots"

COVER_FACTOR = 1.0 / math.sqrt(3.0)
"""Every point of a triangle with longest edge l is within ``COVER_FACTOR * l`` of a vertex.

Proof: ``f(x) = min_i |x - v_i|`` is maximal over the triangle at a vertex of the vertices' Voronoi diagram
restricted to the triangle. Inside the triangle that is the circumcentre, present only for a non-obtuse
triangle, where ``f = R = l / (2 sin A)`` with A the largest angle, 60° <= A <= 90°, so ``R <= l / sqrt(3)``.
On an edge (v_i, v_j) it is a point x on a Voronoi boundary that is at least as close to v_i or v_j as to
the others; as ``|x - v_i| + |x - v_j| = |v_i - v_j| <= l``, ``f(x) <= l / 2 < l / sqrt(3)``."""


# --------------------------------------------------------------------------------------------------
# Parts: the meshes that get spheres, in the frames the spheres are written in


@dataclass
class Part:
    """A robot (every URDF link with a collision mesh) or an end effector (one mesh in its mount frame)."""

    name: str
    kind: str
    """``robot`` or ``end_effector``."""
    directory: Path
    spheres_path: Path
    meshes: dict[str, trimesh.Trimesh]
    """Link name -> collision mesh in the link frame (URDF collision origin applied)."""
    mesh_files: dict[str, str]
    """Link name -> mesh file relative to the part directory."""
    settings: dict = field(default_factory=dict)
    """The optional ``[sphere_fit]`` table of robot.toml / end_effector.toml (fit settings, `fit_settings`)."""


FIT_KEYS = ("total", "end_effector", "budget", "edge", "bound")
"""The keys of a ``[sphere_fit]`` table (`fit_settings`)."""


def fit_settings(path: Path, table: object) -> dict:
    """The ``[sphere_fit]`` table of the file ``path``, checked: ``total`` an integer >= 1, ``budget`` a table of
    link name -> integer >= 1, ``edge`` > 0 and ``bound`` >= 0 numbers [m], ``end_effector`` a directory path.
    Any other key or value is a `RobotDescriptionError` naming the file, the field and the value."""
    if table is None:
        return {}
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{where(path, 'sphere_fit')} = {table!r}: expected a table")
    for key in table:
        if key not in FIT_KEYS:
            raise RobotDescriptionError(f"{where(path, 'sphere_fit.' + key)}: unknown key (known: {', '.join(FIT_KEYS)})")
    out = dict(table)

    def count(field: str, value: object) -> int:
        if not (is_number(value) and float(value).is_integer() and value >= 1):
            raise RobotDescriptionError(f"{where(path, field)} = {value!r}: expected an integer >= 1")
        return int(value)

    if "total" in out:
        out["total"] = count("sphere_fit.total", out["total"])
    for key, ok, rule in (("edge", lambda v: v > 0, "> 0"), ("bound", lambda v: v >= 0, ">= 0")):
        if key in out:
            v = finite_number(RobotDescriptionError, where(path, f"sphere_fit.{key}"), out[key])
            if not ok(v):
                raise RobotDescriptionError(f"{where(path, 'sphere_fit.' + key)} = {out[key]!r}: must be {rule} [m]")
            out[key] = v
    if "budget" in out:
        if not isinstance(out["budget"], dict):
            raise RobotDescriptionError(f"{where(path, 'sphere_fit.budget')} = {out['budget']!r}: expected a table "
                                        "of link name = sphere count")
        out["budget"] = {str(k): count(f"sphere_fit.budget.{k}", v) for k, v in out["budget"].items()}
    if "end_effector" in out and not isinstance(out["end_effector"], str):
        raise RobotDescriptionError(f"{where(path, 'sphere_fit.end_effector')} = {out['end_effector']!r}: expected "
                                    "a directory path (a string)")
    return out


def resolve_part(spec: str | Path) -> Path:
    """A directory holding ``robot.toml`` or ``end_effector.toml``, from a name or a path."""
    for cand in (Path(spec), ROBOTS_DIR / str(spec), ROBOTS_DIR / "end_effectors" / str(spec)):
        if cand.is_file() and cand.name in ("robot.toml", "end_effector.toml"):
            return cand.parent
        if cand.is_dir() and ((cand / "robot.toml").is_file() or (cand / "end_effector.toml").is_file()):
            return cand
    raise RobotDescriptionError(f"{str(spec)!r} is neither a robot/end-effector directory nor a name in "
                                f"{str(ROBOTS_DIR)!r}")


def load_part(spec: str | Path) -> Part:
    """Load the collision meshes of a robot directory (URDF ``<collision>`` meshes) or an end effector."""
    d = resolve_part(spec)
    if (d / "robot.toml").is_file():
        path = d / "robot.toml"
        cfg = read_toml(path, "robot", RobotDescriptionError)
        _require(path, cfg, ("name", "urdf"))
        meshes, files = urdf_collision_meshes(d / cfg["urdf"])
        return Part(cfg["name"], "robot", d, d / cfg.get("spheres", "spheres.toml"), meshes, files,
                    fit_settings(path, cfg.get("sphere_fit")))
    path = d / "end_effector.toml"
    cfg = read_toml(path, "end effector", RobotDescriptionError)
    _require(path, cfg, ("name", "mesh", "spheres", "link"))
    if not (d / cfg["mesh"]).is_file():
        raise RobotDescriptionError(f"{where(path, 'mesh')} = {cfg['mesh']!r}: no such file {str(d / cfg['mesh'])!r}")
    mesh = trimesh.load(d / cfg["mesh"], force="mesh", process=False)
    return Part(cfg["name"], "end_effector", d, d / cfg["spheres"], {cfg["link"]: _as_f64(mesh)},
                {cfg["link"]: cfg["mesh"]}, fit_settings(path, cfg.get("sphere_fit")))


def _require(path: Path, cfg: dict, keys: tuple[str, ...]) -> None:
    """Each of ``keys`` is a string in ``cfg`` (the TOML file ``path``)."""
    for key in keys:
        if key not in cfg:
            raise RobotDescriptionError(f"{where(path)} lacks the key {key!r}")
        if not isinstance(cfg[key], str):
            raise RobotDescriptionError(f"{where(path, key)} = {cfg[key]!r}: expected a string")


def _as_f64(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    return trimesh.Trimesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int64), process=False)


def urdf_collision_meshes(urdf: Path) -> tuple[dict[str, trimesh.Trimesh], dict[str, str]]:
    """Link -> collision mesh in the link frame; several ``<collision>`` meshes of one link are concatenated."""
    meshes, files = {}, {}
    if not urdf.is_file():
        raise RobotDescriptionError(f"URDF file not found: {str(urdf)!r}")
    for link in ET.parse(urdf).getroot().findall("link"):
        parts = []
        for col in link.findall("collision"):
            geom = col.find("geometry/mesh")
            if geom is None:
                raise RobotDescriptionError(f"{str(urdf)!r}: link {link.get('name')!r} has a non-mesh collision "
                                            "geometry (the sphere fit needs meshes)")
            fn = geom.get("filename")
            if fn.startswith("package://"):
                raise RobotDescriptionError(f"{str(urdf)!r}: use mesh paths relative to the URDF, not {fn!r}")
            org = col.find("origin")
            xyz = [float(v) for v in (org.get("xyz", "0 0 0") if org is not None else "0 0 0").split()]
            rpy = [float(v) for v in (org.get("rpy", "0 0 0") if org is not None else "0 0 0").split()]
            scale = [float(v) for v in geom.get("scale", "1 1 1").split()]
            if not (urdf.parent / fn).is_file():
                raise RobotDescriptionError(f"{str(urdf)!r}: link {link.get('name')!r}: collision mesh "
                                            f"{str(urdf.parent / fn)!r} not found")
            m = _as_f64(trimesh.load(urdf.parent / fn, force="mesh", process=False))
            T = np.eye(4)
            T[:3, :3] = Rotation.from_euler("xyz", rpy).as_matrix() @ np.diag(scale)  # URDF rpy = Rz Ry Rx
            T[:3, 3] = xyz
            m.apply_transform(T)
            parts.append(m)
            files[link.get("name")] = fn
        if parts:
            meshes[link.get("name")] = trimesh.util.concatenate(parts) if len(parts) > 1 else parts[0]
    return meshes, files


# --------------------------------------------------------------------------------------------------
# Surface point sets


def subdivide(triangles: np.ndarray, max_edge: float) -> np.ndarray:
    """Longest-edge bisection of ``triangles (F, 3, 3)`` until every edge is <= ``max_edge``; (T, 3, 3)."""
    done, work = [], np.asarray(triangles, np.float64)
    while len(work):
        e = np.stack([np.linalg.norm(work[:, 1] - work[:, 0], axis=1),
                      np.linalg.norm(work[:, 2] - work[:, 1], axis=1),
                      np.linalg.norm(work[:, 0] - work[:, 2], axis=1)], axis=1)
        big = e.max(1) > max_edge
        done.append(work[~big])
        w = work[big]
        k = e[big].argmax(1)
        w = np.take_along_axis(w, ((np.arange(3)[None] + k[:, None]) % 3)[:, :, None], axis=1)  # longest = v0 v1
        m = 0.5 * (w[:, 0] + w[:, 1])
        work = np.concatenate([np.stack([w[:, 0], m, w[:, 2]], 1), np.stack([m, w[:, 1], w[:, 2]], 1)])
    return np.concatenate(done)


def certificate_points(mesh: trimesh.Trimesh, max_edge: float) -> np.ndarray:
    """The distinct vertices of `subdivide` (mesh faces, edges <= ``max_edge``): every surface point is within
    ``COVER_FACTOR * max_edge`` of one of them."""
    t = subdivide(mesh.triangles, max_edge)
    return np.unique(t.reshape(-1, 3), axis=0)


def sample_surface(mesh: trimesh.Trimesh, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` area-uniform random surface points and the unit normals of their faces."""
    tri = mesh.triangles
    area = mesh.area_faces
    idx = rng.choice(len(tri), size=n, p=area / area.sum())
    u = rng.random((n, 2))
    flip = u.sum(1) > 1
    u[flip] = 1 - u[flip]
    t = tri[idx]
    p = t[:, 0] + u[:, :1] * (t[:, 1] - t[:, 0]) + u[:, 1:] * (t[:, 2] - t[:, 0])
    nrm = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    nrm /= np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-300)
    return p, nrm


# --------------------------------------------------------------------------------------------------
# Point-to-mesh distance and inside/outside


def _chunks(n: int, faces: int, budget: int = 1_000_000):
    step = max(1, budget // max(faces, 1))
    for s in range(0, n, step):
        yield slice(s, min(n, s + step))


class MeshQuery:
    """Exact distances to one mesh: unsigned distance and closest point through coal's BVH (a point is a
    sphere of radius 0), inside/outside from the generalized winding number."""

    def __init__(self, mesh: trimesh.Trimesh):
        import coal

        self._coal = coal
        self.triangles = np.asarray(mesh.triangles, np.float64)
        self._bvh = coal.BVHModelOBBRSS()
        self._bvh.beginModel(len(mesh.faces), len(mesh.vertices))
        self._bvh.addVertices(np.asarray(mesh.vertices, np.float64))
        self._bvh.addTriangles(np.asarray(mesh.faces, np.int64))
        self._bvh.endModel()
        self._point = coal.Sphere(0.0)
        self._req = coal.DistanceRequest()
        self._I = coal.Transform3s()

    def closest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Unsigned distance ``(N,)`` to the surface and the closest surface point ``(N, 3)``."""
        coal = self._coal
        d = np.empty(len(points))
        q = np.empty((len(points), 3))
        res = coal.DistanceResult()
        R = np.eye(3)
        for i, x in enumerate(np.asarray(points, np.float64)):
            res.clear()
            d[i] = coal.distance(self._bvh, self._I, self._point, coal.Transform3s(R, x), self._req, res)
            q[i] = res.getNearestPoint1()
        return np.abs(d), q

    def inside(self, points: np.ndarray) -> np.ndarray:
        """``|winding number| >= 0.5`` (either face orientation)."""
        return np.abs(winding_number(points, self.triangles)) >= 0.5

    def signed(self, points: np.ndarray) -> np.ndarray:
        """Signed distance to the surface, negative inside."""
        d, _ = self.closest(points)
        return np.where(self.inside(points), -d, d)


def winding_number(points: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Generalized winding number ``(N,)`` of a triangle soup at each point (±1 inside a closed surface,
    0 outside; the sign follows the face orientation)."""
    P = np.asarray(points, np.float64)
    A, B, C = (np.ascontiguousarray(triangles[:, i], dtype=np.float64) for i in range(3))
    AA, BB, CC = (np.einsum("ij,ij->i", X, X) for X in (A, B, C))
    AB, BC, CA = (np.einsum("ij,ij->i", X, Y) for X, Y in ((A, B), (B, C), (C, A)))
    det0 = np.einsum("ij,ij->i", A, np.cross(B, C))
    N = np.cross(A, B) + np.cross(B, C) + np.cross(C, A)
    out = np.empty(len(P))
    for sl in _chunks(len(P), len(A), 1_000_000):
        p = P[sl]
        pp = np.einsum("ij,ij->i", p, p)[:, None]
        pa, pb, pc = p @ A.T, p @ B.T, p @ C.T
        la = np.sqrt(np.maximum(AA - 2 * pa + pp, 0.0))
        lb = np.sqrt(np.maximum(BB - 2 * pb + pp, 0.0))
        lc = np.sqrt(np.maximum(CC - 2 * pc + pp, 0.0))
        ab = AB - pa - pb + pp
        bc = BC - pb - pc + pp
        ca = CA - pc - pa + pp
        det = det0 - p @ N.T
        den = la * lb * lc + ab * lc + bc * la + ca * lb
        out[sl] = np.arctan2(det, den).sum(1) / (2 * math.pi)
    return out


# --------------------------------------------------------------------------------------------------
# Sphere unions


def union_excess(points: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """``min_k(|p - c_k| - r_k)`` per point: <= 0 inside the union, else the distance to it (``(N,)``)."""
    out = np.empty(len(points))
    for sl in _chunks(len(points), len(radii), 4_000_000):
        d = np.linalg.norm(points[sl, None, :] - centers[None], axis=2) - radii[None]
        out[sl] = d.min(1)
    return out


def sample_union_surface(centers: np.ndarray, radii: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` area-uniform random points on the boundary of the union of spheres (rejection: uniform points on
    each sphere, in proportion to its area, kept where no other sphere contains them)."""
    w = radii**2 / (radii**2).sum()
    kept: list[np.ndarray] = []
    total = 0
    while total < n:
        m = max(1024, 2 * (n - total))
        k = rng.choice(len(radii), size=m, p=w)
        d = rng.normal(size=(m, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        x = centers[k] + radii[k, None] * d
        ex = np.linalg.norm(x[:, None] - centers[None], axis=2) - radii[None]
        ex[np.arange(m), k] = np.inf
        x = x[ex.min(1) >= 0]
        kept.append(x)
        total += len(x)
    return np.concatenate(kept)[:n]


def link_metrics(mesh: trimesh.Trimesh, centers: np.ndarray, radii: np.ndarray, n: int, seed: int) -> dict:
    """cuRobo-style quality figures of one link's spheres from ``n`` fresh random samples.

    * coverage: share of ``n`` area-uniform mesh-surface samples inside the (closed) sphere union.
    * max_gap_mm / p95_gap_mm: over the uncovered samples, their distance to the union (0 if none).
    * p95_protrusion_mm / max_protrusion_mm: ``n`` area-uniform samples of the union's *boundary*; each
      protrudes by ``max(0, signed distance to the mesh)`` (exact closest point, winding-number sign);
      the 95th percentile and the maximum over all of them.
    """
    rng = np.random.default_rng(seed)
    s, _ = sample_surface(mesh, n, rng)
    gap = np.maximum(union_excess(s, centers, radii), 0.0)
    unc = gap[gap > 0]
    u = sample_union_surface(centers, radii, n, rng)
    prot = np.maximum(MeshQuery(mesh).signed(u), 0.0)
    return {
        "spheres": len(radii),
        "coverage": float(np.mean(gap <= 0)),
        "max_gap_mm": float(unc.max() * 1e3) if len(unc) else 0.0,
        "p95_gap_mm": float(np.percentile(unc, 95) * 1e3) if len(unc) else 0.0,
        "p95_protrusion_mm": float(np.percentile(prot, 95) * 1e3),
        "max_protrusion_mm": float(prot.max() * 1e3),
        "area_m2": float(mesh.area),
    }


def read_spheres(path: Path) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], float | None]:
    """``{link: (centers (k, 3), radii (k,))}`` and the file's ``coverage_bound_m`` (None if absent)."""
    data = read_toml(path, "sphere")
    out: dict[str, list] = {}
    for s in data.get("sphere", []):
        out.setdefault(s["link"], []).append((s["center"], s["radius"]))
    spheres = {k: (np.array([c for c, _ in v], np.float64), np.array([r for _, r in v], np.float64))
               for k, v in out.items()}
    return spheres, data.get("coverage_bound_m")
