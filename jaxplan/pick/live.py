"""The live scene of online planning at fixed array shapes: a scene of any size up to the capacity is padded to
it, and each check uses only the obstacles near the motion it checks, padded to the (small) query capacity.
Both shapes are compiled once at start-up, so a scene that changes size every frame never recompiles."""

from __future__ import annotations

import numpy as np

from jaxplan.errors import SceneError
from jaxplan.scene import FAR, Scene

KINDS = ("plane", "box", "sphere", "capsule", "cylinder")
_FIELDS = {
    "plane": ("plane_n", "plane_d"),
    "box": ("box_center", "box_R", "box_half"),
    "sphere": ("sphere_center", "sphere_radius"),
    "capsule": ("capsule_p0", "capsule_p1", "capsule_radius"),
    "cylinder": ("cylinder_p0", "cylinder_p1", "cylinder_radius"),
}
_FILL = {"plane_n": (0.0, 0.0, 1.0), "plane_d": -FAR, "box_R": np.eye(3), "box_half": 0.0, "sphere_radius": 0.0,
         "capsule_radius": 0.0, "cylinder_radius": 0.0, "capsule_p1": (FAR, FAR, FAR + 1.0),
         "cylinder_p1": (FAR, FAR, FAR + 1.0)}


def _aabbs(kind: str, a: dict[str, np.ndarray]) -> np.ndarray:
    """``(n, 6)`` boxes ``[lo, hi]`` of the real primitives of one kind (planes: unbounded)."""
    if kind == "plane":
        n = len(a["plane_d"])
        return np.concatenate([np.full((n, 3), -np.inf), np.full((n, 3), np.inf)], 1)
    if kind == "box":
        ext = np.einsum("kij,kj->ki", np.abs(a["box_R"]), a["box_half"])
        return np.concatenate([a["box_center"] - ext, a["box_center"] + ext], 1)
    if kind == "sphere":
        r = a["sphere_radius"][:, None]
        return np.concatenate([a["sphere_center"] - r, a["sphere_center"] + r], 1)
    p0, p1, r = a[f"{kind}_p0"], a[f"{kind}_p1"], a[f"{kind}_radius"][:, None]  # a capsule's box bounds a cylinder
    return np.concatenate([np.minimum(p0, p1) - r, np.maximum(p0, p1) + r], 1)


class LiveScene:
    """A scene padded to ``capacity`` (per kind), with every obstacle's AABB for the per-query selection."""

    def __init__(self, scene: Scene, capacity: dict[str, int], what: str = "scene"):
        counts = scene.counts()
        for kind in KINDS:
            if counts[kind] > capacity[kind]:  # guard: live-scene capacity
                plural = "boxes" if kind == "box" else kind + "s"
                raise SceneError(f"{what}: {counts[kind]} {plural} exceed the live-scene capacity of {capacity[kind]} "
                                 f"(PickParams.capacity; a point cloud: use a coarser voxel)")
        self.capacity = dict(capacity)
        self.source = scene
        self.arrays: dict[str, dict[str, np.ndarray]] = {}
        boxes, kinds = [], []
        for k, kind in enumerate(KINDS):
            m = np.asarray(getattr(scene, f"{kind}_mask"))
            a = {f: np.asarray(getattr(scene, f), np.float32)[m] for f in _FIELDS[kind]}
            self.arrays[kind] = a
            boxes.append(_aabbs(kind, a))
            kinds.append(np.full(len(boxes[-1]), k))
        self.aabb = np.concatenate(boxes).astype(np.float64)
        self.kind = np.concatenate(kinds)
        self.full = self._take({kind: np.arange(counts[kind]) for kind in KINDS}, self.capacity)

    def _take(self, rows: dict[str, np.ndarray], capacity: dict[str, int]) -> Scene:
        out = {}
        for kind in KINDS:
            n, idx = capacity[kind], rows[kind]
            for f in _FIELDS[kind]:
                src = self.arrays[kind][f]
                fill = _FILL.get(f, (FAR, FAR, FAR))
                a = np.empty((n,) + src.shape[1:], np.float32)
                a[...] = np.asarray(fill, np.float32)
                a[: len(idx)] = src[idx]
                out[f] = a
            out[f"{kind}_mask"] = np.arange(n) < len(idx)
        return Scene(**out)

    def may_hit(self, aabbs: np.ndarray, pad: float) -> np.ndarray:
        """``(...)``: whether each AABB ``(..., 6)``, grown by ``pad``, may touch an obstacle (conservative)."""
        A = np.asarray(aabbs, np.float64)
        if A.size == 0:
            return np.zeros(A.shape[:-1], bool)
        lo, hi = A[..., None, :3] - pad, A[..., None, 3:] + pad
        flat = A.reshape(-1, 6)
        ulo, uhi = flat[:, :3].min(0) - pad, flat[:, 3:].max(0) + pad  # only obstacles near any of the boxes
        ob = self.aabb[(self.kind != 0) & np.all((self.aabb[:, :3] <= uhi) & (self.aabb[:, 3:] >= ulo), axis=1)]
        hit = np.any(np.all((lo <= ob[:, 3:]) & (hi >= ob[:, :3]), axis=-1), axis=-1) if len(ob) else np.zeros(A.shape[:-1], bool)
        p = self.arrays["plane"]
        if len(p["plane_d"]):  # the AABB corner lowest along n: the obstacle side is n·x < d
            n, d = p["plane_n"].astype(np.float64), p["plane_d"].astype(np.float64)
            low = np.where(n >= 0, lo, hi)  # (..., P, 3)
            hit |= np.any(np.einsum("...pk,pk->...p", low, n) < d, axis=-1)
        return hit


__all__ = ["KINDS", "LiveScene"]
