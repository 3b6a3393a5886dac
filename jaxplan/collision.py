"""Scenes of primitive obstacles and the batched sphere-model collision checks.

The robot is a set of spheres (``robot.sphere_*``); the scene holds half-spaces, oriented boxes,
spheres and capsules, each padded to a capacity bucket with a validity mask so that adding an
obstacle inside the bucket reuses the compiled code. The hot check (`in_collision_soa`) works on a
structure-of-arrays layout and compares squared distances (no square roots); the distance functions
(`scene_distances`, `self_distances`) return signed distances and are what coal verifies.
"""

from __future__ import annotations

import math
from typing import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._pytree import pytree_dataclass
from jaxplan.kinematics import Frame, _sum, _term, check_q, frames_soa, link_soa
from jaxplan.robot import Robot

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

    @staticmethod
    def build(
        planes: Sequence[tuple[Sequence[float], float]] = (),
        boxes: Sequence[tuple[Sequence[float], Sequence[Sequence[float]] | None, Sequence[float]]] = (),
        spheres: Sequence[tuple[Sequence[float], float]] = (),
        capsules: Sequence[tuple[Sequence[float], Sequence[float], float]] = (),
        *,
        capacity: dict[str, int] | None = None,
    ) -> "Scene":
        """Build a scene from plain lists.

        planes: ``(normal, d)``; boxes: ``(center, R or None, half_extents)``; spheres: ``(center, r)``;
        capsules: ``(p0, p1, r)``. ``capacity`` forces bucket sizes per kind (``"box"`` etc.).
        """
        cap = capacity or {}

        def arr(x, shape, what):
            a = np.asarray(x, dtype=np.float64)
            if a.shape != shape:
                raise ValueError(f"{what}: expected shape {shape}, got {a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"{what}: non-finite value {a.tolist()}")
            return a

        pn, pd = [], []
        for i, (n, d) in enumerate(planes):
            n = arr(n, (3,), f"plane #{i} normal")
            if np.linalg.norm(n) < 1e-9:
                raise ValueError(f"plane #{i} normal is zero")
            pn.append(n / np.linalg.norm(n))
            pd.append(float(arr(d, (), f"plane #{i} offset")))
        bc, bR, bh = [], [], []
        for i, (c, R, h) in enumerate(boxes):
            bc.append(arr(c, (3,), f"box #{i} center"))
            R = np.eye(3) if R is None else arr(R, (3, 3), f"box #{i} rotation")
            if not np.allclose(R.T @ R, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
                raise ValueError(f"box #{i} rotation is not a rotation matrix: {R.tolist()}")
            bR.append(R)
            h = arr(h, (3,), f"box #{i} half extents")
            if np.any(h < 0):
                raise ValueError(f"box #{i} half extents must be >= 0, got {h.tolist()}")
            bh.append(h)
        sc, sr = [], []
        for i, (c, r) in enumerate(spheres):
            sc.append(arr(c, (3,), f"sphere #{i} center"))
            r = float(arr(r, (), f"sphere #{i} radius"))
            if r < 0:
                raise ValueError(f"sphere #{i} radius must be >= 0, got {r}")
            sr.append(r)
        c0, c1, cr = [], [], []
        for i, (a, b, r) in enumerate(capsules):
            c0.append(arr(a, (3,), f"capsule #{i} p0"))
            c1.append(arr(b, (3,), f"capsule #{i} p1"))
            r = float(arr(r, (), f"capsule #{i} radius"))
            if r < 0:
                raise ValueError(f"capsule #{i} radius must be >= 0, got {r}")
            cr.append(r)

        def pad(rows, n, fill, shape):
            out = np.broadcast_to(np.asarray(fill, np.float64), (n, *shape)).copy()
            if rows:
                out[: len(rows)] = np.asarray(rows).reshape(len(rows), *shape)
            return jnp.asarray(out, jnp.float32)

        def mask(k, n):
            return jnp.asarray(np.arange(n) < k)

        nP = cap.get("plane", bucket(len(pn), 4))
        nB = cap.get("box", bucket(len(bc)))
        nS = cap.get("sphere", bucket(len(sc)))
        nC = cap.get("capsule", bucket(len(c0)))
        for kind, k, n in (("plane", len(pn), nP), ("box", len(bc), nB), ("sphere", len(sc), nS), ("capsule", len(c0), nC)):
            if k > n:
                raise ValueError(f"{k} {kind}s do not fit the requested capacity {n}")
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
        )

    def counts(self) -> dict[str, int]:
        """Number of real primitives per kind."""
        return {
            "plane": int(self.plane_mask.sum()),
            "box": int(self.box_mask.sum()),
            "sphere": int(self.sphere_mask.sum()),
            "capsule": int(self.capsule_mask.sum()),
        }

    def capacity(self) -> dict[str, int]:
        return {
            "plane": self.plane_mask.shape[0],
            "box": self.box_mask.shape[0],
            "sphere": self.sphere_mask.shape[0],
            "capsule": self.capsule_mask.shape[0],
        }

    def merge(self, other: "Scene") -> "Scene":
        """Both scenes' primitives in one scene (re-bucketed)."""
        a, b = _lists(self), _lists(other)
        return Scene.build(planes=a[0] + b[0], boxes=a[1] + b[1], spheres=a[2] + b[2], capsules=a[3] + b[3])


def _lists(s: Scene) -> tuple[list, list, list, list]:
    g = lambda x: np.asarray(x, np.float64)  # noqa: E731
    pm, bm, sm, cm = (np.asarray(m) for m in (s.plane_mask, s.box_mask, s.sphere_mask, s.capsule_mask))
    planes = [(g(n), float(d)) for n, d, m in zip(s.plane_n, s.plane_d, pm) if m]
    boxes = [(g(c), g(R), g(h)) for c, R, h, m in zip(s.box_center, s.box_R, s.box_half, bm) if m]
    spheres = [(g(c), float(r)) for c, r, m in zip(s.sphere_center, s.sphere_radius, sm) if m]
    caps = [(g(a), g(b), float(r)) for a, b, r, m in zip(s.capsule_p0, s.capsule_p1, s.capsule_radius, cm) if m]
    return planes, boxes, spheres, caps


def empty_scene() -> Scene:
    return Scene.build()


# --------------------------------------------------------------------------------------------------
# Sphere centres


def spheres_soa(robot: Robot, frames: list[Frame]) -> tuple[jax.Array, jax.Array, jax.Array]:
    """World sphere centres ``(x, y, z)``, each ``(S, *B)``, from the internal frames."""
    xs, ys, zs = [], [], []
    for k, f in enumerate(robot.sphere_frame):
        R, p = frames[f]
        c, code = robot.sphere_center[k], robot.sphere_pattern[k]
        row = lambda a: _sum(p[a], *(_term(R[3 * a + j], code[j], c[j]) for j in range(3)))  # noqa: E731
        xs.append(row(0))
        ys.append(row(1))
        zs.append(row(2))
    shape = jnp.broadcast_shapes(*[jnp.shape(v) for v in xs + ys + zs])
    st = lambda v: jnp.stack([jnp.broadcast_to(a, shape) for a in v])  # noqa: E731
    return st(xs), st(ys), st(zs)


def attached_soa(tool: Frame, attached: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """World centres and radii of spheres ``(A, 4)`` ``[x, y, z, r]`` fixed in the tool frame."""
    R, p = tool
    c = attached[:, :3]
    cx, cy, cz = (c[:, i].reshape((-1,) + (1,) * jnp.ndim(p[0])) for i in range(3))
    x = p[0] + R[0] * cx + R[1] * cy + R[2] * cz
    y = p[1] + R[3] * cx + R[4] * cy + R[5] * cz
    z = p[2] + R[6] * cx + R[7] * cy + R[8] * cz
    r = attached[:, 3].reshape((-1,) + (1,) * jnp.ndim(p[0]))
    return x, y, z, jnp.broadcast_to(r, x.shape)


# --------------------------------------------------------------------------------------------------
# Hot boolean check (squared distances, no roots)


def _e(a: jax.Array, nd: int) -> jax.Array:
    """Primitive parameter ``(K,)`` → ``(K, 1, ..., 1)`` against ``(S, *B)`` sphere arrays."""
    return a.reshape((-1,) + (1,) * nd)


def scene_hits_soa(scene: Scene, x: jax.Array, y: jax.Array, z: jax.Array, r: jax.Array) -> jax.Array:
    """Whether any sphere (``x, y, z, r``: ``(S, *B)``, ``r`` already inflated by the margin) touches
    the scene. Returns ``(*B,)`` bool."""
    nd = x.ndim
    X, Y, Z, Rr = x[None], y[None], z[None], r[None]
    hit = jnp.zeros(x.shape[1:], bool)
    # Half-spaces: n·c − d < r.
    n = scene.plane_n
    sd = _e(n[:, 0], nd) * X + _e(n[:, 1], nd) * Y + _e(n[:, 2], nd) * Z - _e(scene.plane_d, nd)
    hit |= jnp.any((sd < Rr) & _e(scene.plane_mask, nd), axis=(0, 1))
    # Oriented boxes: local coordinates, squared distance of the clamped excess.
    bc, bR, bh = scene.box_center, scene.box_R, scene.box_half
    dx, dy, dz = X - _e(bc[:, 0], nd), Y - _e(bc[:, 1], nd), Z - _e(bc[:, 2], nd)
    sq = 0.0
    for a in range(3):
        loc = _e(bR[:, 0, a], nd) * dx + _e(bR[:, 1, a], nd) * dy + _e(bR[:, 2, a], nd) * dz
        ex = jnp.maximum(jnp.abs(loc) - _e(bh[:, a], nd), 0.0)
        sq = sq + ex * ex
    hit |= jnp.any((sq < Rr * Rr) & _e(scene.box_mask, nd), axis=(0, 1))
    # Spheres.
    sc = scene.sphere_center
    d2 = (X - _e(sc[:, 0], nd)) ** 2 + (Y - _e(sc[:, 1], nd)) ** 2 + (Z - _e(sc[:, 2], nd)) ** 2
    rr = Rr + _e(scene.sphere_radius, nd)
    hit |= jnp.any((d2 < rr * rr) & _e(scene.sphere_mask, nd), axis=(0, 1))
    # Capsules: distance to the segment.
    p0, p1 = scene.capsule_p0, scene.capsule_p1
    u = p1 - p0
    uu = jnp.maximum(jnp.sum(u * u, -1), 1e-12)
    ax, ay, az = X - _e(p0[:, 0], nd), Y - _e(p0[:, 1], nd), Z - _e(p0[:, 2], nd)
    t = jnp.clip((ax * _e(u[:, 0], nd) + ay * _e(u[:, 1], nd) + az * _e(u[:, 2], nd)) / _e(uu, nd), 0.0, 1.0)
    ex, ey, ez = ax - t * _e(u[:, 0], nd), ay - t * _e(u[:, 1], nd), az - t * _e(u[:, 2], nd)
    rr = Rr + _e(scene.capsule_radius, nd)
    hit |= jnp.any((ex * ex + ey * ey + ez * ez < rr * rr) & _e(scene.capsule_mask, nd), axis=(0, 1))
    return hit


def self_hits_soa(robot: Robot, x: jax.Array, y: jax.Array, z: jax.Array, margin: float | jax.Array) -> jax.Array:
    """Whether any active self-collision sphere pair overlaps (``(*B,)`` bool)."""
    ia, ib = (np.asarray(i, dtype=np.int32) for i in robot.self_pairs)
    if ia.size == 0:
        return jnp.zeros(x.shape[1:], bool)
    r = robot.sphere_radius
    rr = (r[ia] + r[ib] + margin).reshape((-1,) + (1,) * (x.ndim - 1))
    d2 = (x[ia] - x[ib]) ** 2 + (y[ia] - y[ib]) ** 2 + (z[ia] - z[ib]) ** 2
    return jnp.any(d2 < rr * rr, axis=0)


def in_collision_soa(
    robot: Robot,
    scene: Scene,
    q: jax.Array,
    margin: float | jax.Array = 0.0,
    attached: jax.Array | None = None,
) -> jax.Array:
    """Collision flag for ``q`` of shape ``(dof, *B)``: robot spheres vs scene (inflated by ``margin``),
    self-collision over the active pairs, and optional tool-attached spheres ``(A, 4)`` vs scene."""
    frames = frames_soa(robot, q)
    x, y, z = spheres_soa(robot, frames)
    r = jnp.broadcast_to((robot.sphere_radius + margin).reshape((-1,) + (1,) * (x.ndim - 1)), x.shape)
    hit = scene_hits_soa(scene, x, y, z, r) | self_hits_soa(robot, x, y, z, 0.0)
    if attached is not None and attached.shape[0] > 0:
        tool = link_soa(robot, frames, len(robot.link_names) - 1)
        ax, ay, az, ar = attached_soa(tool, attached)
        hit |= scene_hits_soa(scene, ax, ay, az, ar + margin)
    return hit


@jax.jit
def _in_collision(robot: Robot, scene: Scene, q: jax.Array, margin: jax.Array, attached: jax.Array) -> jax.Array:
    return in_collision_soa(robot, scene, jnp.moveaxis(q, -1, 0), margin, attached)


def in_collision(
    robot: Robot, scene: Scene, q: object, margin: float = 0.0, attached: object | None = None
) -> jax.Array:
    """``(*batch,)`` bool: configuration ``q`` ``(*batch, dof)`` collides with the scene or itself."""
    q = check_q(robot, q)
    att = jnp.zeros((0, 4), jnp.float32) if attached is None else _check_attached(attached)
    return _in_collision(robot, scene, q, jnp.float32(margin), att)


def _check_attached(a: object) -> jax.Array:
    a = np.asarray(a, np.float64)
    if a.ndim != 2 or a.shape[1] != 4 or not np.all(np.isfinite(a)) or np.any(a[:, 3] < 0):
        raise ValueError(f"attached spheres must be finite (A, 4) rows [x, y, z, r>=0], got shape {a.shape}")
    return jnp.asarray(a, jnp.float32)


# --------------------------------------------------------------------------------------------------
# Signed distances (verification against coal, diagnostics)


def _safe_norm(sq: jax.Array) -> jax.Array:
    """sqrt that is NaN-free in value and gradient at 0."""
    pos = sq > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, sq, 1.0)), 0.0)


def point_distances(scene: Scene, c: jax.Array) -> jax.Array:
    """Signed distance of points ``c`` ``(N, 3)`` to each primitive kind, min over real primitives:
    returns ``(N,)`` (``+inf`` for an empty scene). Negative inside an obstacle."""
    inf = jnp.inf
    d = jnp.full(c.shape[:1], inf)
    sd = c @ scene.plane_n.T - scene.plane_d[None]
    d = jnp.minimum(d, jnp.min(jnp.where(scene.plane_mask[None], sd, inf), -1, initial=inf))
    loc = jnp.einsum("kji,nkj->nki", scene.box_R, c[:, None, :] - scene.box_center[None])
    qd = jnp.abs(loc) - scene.box_half[None]
    out = _safe_norm(jnp.sum(jnp.maximum(qd, 0.0) ** 2, -1)) + jnp.minimum(jnp.max(qd, -1), 0.0)
    d = jnp.minimum(d, jnp.min(jnp.where(scene.box_mask[None], out, inf), -1, initial=inf))
    ds = _safe_norm(jnp.sum((c[:, None] - scene.sphere_center[None]) ** 2, -1)) - scene.sphere_radius[None]
    d = jnp.minimum(d, jnp.min(jnp.where(scene.sphere_mask[None], ds, inf), -1, initial=inf))
    u = scene.capsule_p1 - scene.capsule_p0
    a = c[:, None] - scene.capsule_p0[None]
    t = jnp.clip(jnp.sum(a * u[None], -1) / jnp.maximum(jnp.sum(u * u, -1), 1e-12)[None], 0.0, 1.0)
    dc = _safe_norm(jnp.sum((a - t[..., None] * u[None]) ** 2, -1)) - scene.capsule_radius[None]
    d = jnp.minimum(d, jnp.min(jnp.where(scene.capsule_mask[None], dc, inf), -1, initial=inf))
    return d


@jax.jit
def _sphere_centers(robot: Robot, q: jax.Array) -> jax.Array:
    x, y, z = spheres_soa(robot, frames_soa(robot, jnp.moveaxis(q, -1, 0)))
    return jnp.moveaxis(jnp.stack([x, y, z], -1), 0, -2)


def sphere_centers(robot: Robot, q: object) -> jax.Array:
    """World centres of the robot's collision spheres, ``(*batch, S, 3)``."""
    return _sphere_centers(robot, check_q(robot, q))


@jax.jit
def _scene_distances(robot: Robot, scene: Scene, q: jax.Array) -> jax.Array:
    c = _sphere_centers(robot, q)
    flat = c.reshape(-1, 3)
    d = point_distances(scene, flat).reshape(c.shape[:-1])
    return d - robot.sphere_radius


def scene_distances(robot: Robot, scene: Scene, q: object) -> jax.Array:
    """Signed distance of each robot sphere to the nearest obstacle, ``(*batch, S)`` [m]."""
    return _scene_distances(robot, scene, check_q(robot, q))


@jax.jit
def _self_distances(robot: Robot, q: jax.Array) -> jax.Array:
    c = _sphere_centers(robot, q)
    ia, ib = (np.asarray(i, dtype=np.int32) for i in robot.self_pairs)
    d = _safe_norm(jnp.sum((c[..., ia, :] - c[..., ib, :]) ** 2, -1))
    return d - robot.sphere_radius[ia] - robot.sphere_radius[ib]


def self_distances(robot: Robot, q: object) -> jax.Array:
    """Signed distances of the active self-collision sphere pairs, ``(*batch, P)`` [m]."""
    return _self_distances(robot, check_q(robot, q))


def random_box_scene(
    robot: Robot,
    rng: np.random.Generator,
    count: int,
    avoid_xy: np.ndarray,
    *,
    avoid_radius: float = 0.35,
    low: Sequence[float] = (-1.2, -1.4, 0.0),
    high: Sequence[float] = (1.2, 0.8, 1.4),
    half: tuple[float, float] = (0.04, 0.12),
    keep_clear: np.ndarray | None = None,
    clear_margin: float = 0.05,
    capacity: int | None = None,
) -> Scene:
    """``count`` random axis-aligned boxes in the robot's surroundings (tests, benchmarks, demos).

    Boxes keep ``avoid_radius`` (xy) from every point of ``avoid_xy (K, 2)`` (e.g. pick targets) and do not
    touch the configurations ``keep_clear (N, dof)`` (default: the initial one) within ``clear_margin``.
    """
    keep = np.asarray(robot.q_initial, np.float32)[None] if keep_clear is None else np.asarray(keep_clear, np.float32)
    avoid = np.asarray(avoid_xy, np.float64).reshape(-1, 2)
    boxes = []
    while len(boxes) < count:
        c = rng.uniform(low, high)
        h = rng.uniform(half[0], half[1], 3)
        if len(avoid) and np.min(np.linalg.norm(avoid - c[:2], axis=1)) < avoid_radius:
            continue
        if bool(np.any(np.asarray(in_collision(robot, Scene.build(boxes=[(c, None, h)]), keep, margin=clear_margin)))):
            continue
        boxes.append((c, None, h))
    return Scene.build(boxes=boxes, capacity={"box": capacity or bucket(count)})
