"""Obstacle scenes: half-spaces, oriented boxes, spheres and capsules in the world frame.

Every primitive kind is padded to a capacity bucket with a validity mask, so that adding an obstacle
inside the bucket reuses the compiled checks (`jaxplan.collision`). A sensed point cloud becomes obstacle
spheres by voxel down-sampling (`voxel_spheres`).
"""

from __future__ import annotations

import math
from typing import Sequence

import jax
import numpy as np

from jaxplan._pytree import pytree_dataclass
from jaxplan.errors import InvalidInput, SceneError

BUCKETS = (4, 8, 12, 16, 20, 24, 32, 40, 48, 64, 80, 96, 128, 192, 256, 384, 512, 768, 1024, 2048, 4096, 8192)
FAR = 1.0e4  # padding primitives sit here (and are masked out anyway)


def bucket(n: int, minimum: int = 8) -> int:
    """Smallest capacity bucket holding ``n`` primitives; 0 for none (an absent kind costs nothing)."""
    if n == 0:
        return 0
    for b in BUCKETS:
        if b >= max(n, minimum):
            return b
    return int(2 ** math.ceil(math.log2(n)))


@pytree_dataclass
class Scene:
    """Obstacles in the world frame. Every primitive array is padded; ``*_mask`` marks real entries.

    Planes are half-spaces: the obstacle is ``{x : n·x < d}`` (``n`` unit, pointing into free space).
    """

    plane_n: jax.Array
    """(P, 3) unit normals pointing to the free side."""
    plane_d: jax.Array
    """(P,) offsets: free where n·x ≥ d."""
    plane_mask: jax.Array
    box_center: jax.Array
    """(K, 3) box centres."""
    box_R: jax.Array
    """(K, 3, 3) box orientations (columns are the box axes in the world)."""
    box_half: jax.Array
    """(K, 3) half extents."""
    box_mask: jax.Array
    sphere_center: jax.Array
    """(M, 3)."""
    sphere_radius: jax.Array
    """(M,)."""
    sphere_mask: jax.Array
    capsule_p0: jax.Array
    """(C, 3) segment start."""
    capsule_p1: jax.Array
    """(C, 3) segment end."""
    capsule_radius: jax.Array
    """(C,)."""
    capsule_mask: jax.Array
    cylinder_p0: jax.Array
    """(Y, 3) centre of one end face."""
    cylinder_p1: jax.Array
    """(Y, 3) centre of the other end face."""
    cylinder_radius: jax.Array
    """(Y,)."""
    cylinder_mask: jax.Array

    @staticmethod
    def build(
        planes: Sequence[tuple[Sequence[float], float]] = (),
        boxes: Sequence[tuple[Sequence[float], Sequence[Sequence[float]] | None, Sequence[float]]] = (),
        spheres: Sequence[tuple[Sequence[float], float]] = (),
        capsules: Sequence[tuple[Sequence[float], Sequence[float], float]] = (),
        cylinders: Sequence[tuple[Sequence[float], Sequence[float], float]] = (),
        *,
        capacity: dict[str, int] | None = None,
    ) -> "Scene":
        """Build a scene from plain lists.

        planes: ``(normal, d)``; boxes: ``(center, R or None, half_extents)``; spheres: ``(center, r)``;
        capsules and cylinders: ``(p0, p1, r)`` (axis endpoints, radius). ``capacity`` forces bucket sizes
        per kind (``"box"`` etc.).
        """
        cap = capacity or {}

        def arr(x, shape, what):
            a = np.asarray(x, dtype=np.float64)
            if a.shape != shape:
                raise SceneError(f"{what}: expected shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise SceneError(f"{what}: non-finite value {a.tolist()}")
            return a

        pn, pd = [], []
        for i, (n, d) in enumerate(planes):
            n = arr(n, (3,), f"plane #{i} normal")
            if np.linalg.norm(n) < 1e-9:
                raise SceneError(f"plane #{i} normal is zero")
            pn.append(n / np.linalg.norm(n))
            pd.append(float(arr(d, (), f"plane #{i} offset")))
        bc, bR, bh = [], [], []
        for i, (c, R, h) in enumerate(boxes):
            bc.append(arr(c, (3,), f"box #{i} center"))
            R = np.eye(3) if R is None else arr(R, (3, 3), f"box #{i} rotation")
            if not np.allclose(R.T @ R, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
                raise SceneError(f"box #{i} rotation is not a rotation matrix: {R.tolist()}")
            bR.append(R)
            h = arr(h, (3,), f"box #{i} half extents")
            if np.any(h < 0):
                raise SceneError(f"box #{i} half extents must be >= 0, got {h.tolist()}")
            bh.append(h)
        sc, sr = [], []
        for i, (c, r) in enumerate(spheres):
            sc.append(arr(c, (3,), f"sphere #{i} center"))
            r = float(arr(r, (), f"sphere #{i} radius"))
            if r < 0:
                raise SceneError(f"sphere #{i} radius must be >= 0, got {r}")
            sr.append(r)
        c0, c1, cr = [], [], []
        for i, (a, b, r) in enumerate(capsules):
            c0.append(arr(a, (3,), f"capsule #{i} p0"))
            c1.append(arr(b, (3,), f"capsule #{i} p1"))
            r = float(arr(r, (), f"capsule #{i} radius"))
            if r < 0:
                raise SceneError(f"capsule #{i} radius must be >= 0, got {r}")
            cr.append(r)
        y0, y1, yr = [], [], []
        for i, (a, b, r) in enumerate(cylinders):
            y0.append(arr(a, (3,), f"cylinder #{i} p0"))
            y1.append(arr(b, (3,), f"cylinder #{i} p1"))
            if np.linalg.norm(y1[-1] - y0[-1]) < 1e-9:
                raise SceneError(f"cylinder #{i} has zero length (p0 == p1)")
            r = float(arr(r, (), f"cylinder #{i} radius"))
            if r < 0:
                raise SceneError(f"cylinder #{i} radius must be >= 0, got {r}")
            yr.append(r)

        def pad(rows, n, fill, shape):
            out = np.broadcast_to(np.asarray(fill, np.float64), (n, *shape)).copy()
            if rows:
                out[: len(rows)] = np.asarray(rows).reshape(len(rows), *shape)
            return out.astype(np.float32)  # host arrays: building a scene runs no device op (nothing compiles)

        def mask(k, n):
            return np.arange(n) < k

        nP = cap.get("plane", bucket(len(pn), 4))
        nB = cap.get("box", bucket(len(bc)))
        nS = cap.get("sphere", bucket(len(sc)))
        nC = cap.get("capsule", bucket(len(c0)))
        nY = cap.get("cylinder", bucket(len(y0)))
        for kind, k, n in (("plane", len(pn), nP), ("box", len(bc), nB), ("sphere", len(sc), nS), ("capsule", len(c0), nC),
                           ("cylinder", len(y0), nY)):
            if k > n:  # guard: scene capacity
                raise SceneError(f"{k} {kind}s do not fit the requested capacity {n}")
        return Scene(
            plane_n=pad(pn, nP, [0.0, 0.0, 1.0], (3,)),
            plane_d=pad(pd, nP, -FAR, ()),
            plane_mask=mask(len(pn), nP),
            box_center=pad(bc, nB, [FAR, FAR, FAR], (3,)),
            box_R=pad(bR, nB, np.eye(3), (3, 3)),
            box_half=pad(bh, nB, [0.0, 0.0, 0.0], (3,)),
            box_mask=mask(len(bc), nB),
            sphere_center=pad(sc, nS, [FAR, FAR, FAR], (3,)),
            sphere_radius=pad(sr, nS, 0.0, ()),
            sphere_mask=mask(len(sc), nS),
            capsule_p0=pad(c0, nC, [FAR, FAR, FAR], (3,)),
            capsule_p1=pad(c1, nC, [FAR, FAR, FAR], (3,)),
            capsule_radius=pad(cr, nC, 0.0, ()),
            capsule_mask=mask(len(c0), nC),
            cylinder_p0=pad(y0, nY, [FAR, FAR, FAR], (3,)),
            cylinder_p1=pad(y1, nY, [FAR, FAR, FAR + 1.0], (3,)),
            cylinder_radius=pad(yr, nY, 0.0, ()),
            cylinder_mask=mask(len(y0), nY),
        )

    def counts(self) -> dict[str, int]:
        """Number of real primitives per kind."""
        return {k: int(np.count_nonzero(np.asarray(getattr(self, f"{k}_mask"))))
                for k in ("plane", "box", "sphere", "capsule", "cylinder")}

    def capacity(self) -> dict[str, int]:
        return {
            "plane": self.plane_mask.shape[0],
            "box": self.box_mask.shape[0],
            "sphere": self.sphere_mask.shape[0],
            "capsule": self.capsule_mask.shape[0],
            "cylinder": self.cylinder_mask.shape[0],
        }

    def merge(self, other: "Scene") -> "Scene":
        """Both scenes' primitives in one scene (re-bucketed)."""
        a, b = primitive_lists(self), primitive_lists(other)
        return Scene.build(planes=a[0] + b[0], boxes=a[1] + b[1], spheres=a[2] + b[2], capsules=a[3] + b[3],
                           cylinders=a[4] + b[4])


def primitive_lists(s: Scene) -> tuple[list, list, list, list, list]:
    """The real primitives of a scene as the lists `Scene.build` takes: planes, boxes, spheres, capsules,
    cylinders."""

    def real(kind: str, *fields: str) -> list[np.ndarray]:  # the masked rows only: a padded kind costs nothing
        m = np.asarray(getattr(s, f"{kind}_mask"), bool)
        return [np.asarray(getattr(s, f"{kind}_{f}"), np.float64)[m] for f in fields]

    pn, pd = real("plane", "n", "d")
    bc, bR, bh = real("box", "center", "R", "half")
    sc, sr = real("sphere", "center", "radius")
    c0, c1, cr = real("capsule", "p0", "p1", "radius")
    y0, y1, yr = real("cylinder", "p0", "p1", "radius")
    return (list(zip(pn, pd.tolist())), list(zip(bc, bR, bh)), list(zip(sc, sr.tolist())),
            list(zip(c0, c1, cr.tolist())), list(zip(y0, y1, yr.tolist())))


def empty_scene() -> Scene:
    return Scene.build()


def voxel_spheres(points: np.ndarray, voxel: float = 0.05) -> list[tuple[np.ndarray, float]]:
    """A sensed point cloud ``(N, 3)`` as obstacle spheres: one per occupied voxel, at the voxel's
    centre, with the radius that covers the voxel (as a 3D collision map would give)."""
    P = np.asarray(points, np.float64)
    if P.ndim != 2 or P.shape[1] != 3:
        raise InvalidInput(f"point cloud must have shape (N, 3), got {P.shape}")
    P = P[np.all(np.isfinite(P), axis=1)]
    if not (math.isfinite(voxel) and voxel > 0):
        raise InvalidInput(f"voxel size must be > 0, got {voxel}")
    keys = np.unique(np.floor(P / voxel).astype(np.int64), axis=0)
    r = voxel * math.sqrt(3) / 2
    return [((k + 0.5) * voxel, r) for k in keys]


__all__ = ["BUCKETS", "FAR", "Scene", "bucket", "empty_scene", "primitive_lists", "voxel_spheres"]
