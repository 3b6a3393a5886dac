"""Batched sphere-model collision checks and signed distances.

The robot is a set of spheres (``robot.sphere_*``) and the obstacles a padded `Scene`. The hot check
(`in_collision_soa`, used by `jaxplan.planning.checker`) works on a structure-of-arrays layout and
compares squared distances (no square roots); the distance functions (`scene_distances`,
`self_distances`) return signed distances and are what tests compare with coal.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._arrays import device_f32
from jaxplan.errors import InvalidInput
from jaxplan.kinematics import Frame, check_q, frames_soa, link_soa
from jaxplan.robot import Robot
from jaxplan.scene import Scene

# --------------------------------------------------------------------------------------------------
# Sphere centres


def spheres_soa(robot: Robot, frames: list[Frame]) -> tuple[jax.Array, jax.Array, jax.Array]:
    """World sphere centres ``(x, y, z)``, each ``(S, *B)``, from the internal frames.

    One group of array operations per frame (its spheres' centres ``(K, 1, …)`` against the frame's
    ``(*B,)`` entries), not one per sphere: the same numbers in a twentieth of the operations, which cut the
    checker's compile time from ~3 s to ~0.6 s and its run time by ~15 % (measured, UR10 and FANUC).
    A centre column that is zero for every sphere of a frame is skipped, as are the identity's zeros and ones.
    """
    frame_of = np.asarray(robot.sphere_frame, int)
    order = np.argsort(frame_of, kind="stable")
    B = jnp.broadcast_shapes(*[jnp.shape(v) for R, p in frames for v in (*R, *p)])
    ones = (1,) * len(B)
    codes = np.asarray(robot.sphere_pattern, int).reshape(-1, 3)
    rows: tuple[list, list, list] = ([], [], [])
    for f in np.unique(frame_of):
        idx = order[frame_of[order] == f]
        R, p = frames[int(f)]
        C = robot.sphere_center[idx[0]: idx[-1] + 1] if np.all(np.diff(idx) == 1) else robot.sphere_center[idx]
        for a, out in enumerate(rows):
            terms = [] if isinstance(p[a], float) and p[a] == 0.0 else [p[a]]
            for j in range(3):
                Rj = R[3 * a + j]
                if not codes[idx, j].any() or (isinstance(Rj, float) and Rj == 0.0):
                    continue
                c = C[:, j].reshape((-1,) + ones)
                terms.append(c if isinstance(Rj, float) and Rj == 1.0 else Rj * c)
            v = sum(terms[1:], terms[0]) if terms else jnp.zeros((len(idx),) + ones, jnp.float32)
            out.append(jnp.broadcast_to(v, (len(idx),) + B))
    inv = np.argsort(order)
    st = lambda v: jnp.concatenate(v) if np.array_equal(inv, np.arange(len(inv))) else jnp.concatenate(v)[inv]  # noqa: E731
    return st(rows[0]), st(rows[1]), st(rows[2])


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
    # Cylinders: squared distance to the solid (radial and axial excess).
    if scene.cylinder_mask.shape[0]:
        q0 = scene.cylinder_p0
        u = scene.cylinder_p1 - q0
        L = jnp.sqrt(jnp.maximum(jnp.sum(u * u, -1), 1e-12))
        u = u / L[:, None]
        ax, ay, az = X - _e(q0[:, 0], nd), Y - _e(q0[:, 1], nd), Z - _e(q0[:, 2], nd)
        a = ax * _e(u[:, 0], nd) + ay * _e(u[:, 1], nd) + az * _e(u[:, 2], nd)
        rho2 = jnp.maximum(ax * ax + ay * ay + az * az - a * a, 0.0)
        dr = jnp.maximum(jnp.sqrt(rho2) - _e(scene.cylinder_radius, nd), 0.0)
        da = jnp.maximum(jnp.maximum(-a, a - _e(L, nd)), 0.0)
        hit |= jnp.any((dr * dr + da * da < Rr * Rr) & _e(scene.cylinder_mask, nd), axis=(0, 1))
    return hit


def self_hits_soa(robot: Robot, x: jax.Array, y: jax.Array, z: jax.Array, margin: float | jax.Array) -> jax.Array:
    """Whether any active self-collision sphere pair overlaps by more than ``margin`` (a scalar or ``(*B,)``):
    ``(*B,)`` bool."""
    ia, ib = (np.asarray(i, dtype=np.int32) for i in robot.self_pairs)
    if ia.size == 0:
        return jnp.zeros(x.shape[1:], bool)
    r = robot.sphere_radius
    rr = (r[ia] + r[ib]).reshape((-1,) + (1,) * (x.ndim - 1)) + margin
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
def in_collision_core(robot: Robot, scene: Scene, q: jax.Array, margin: jax.Array, attached: jax.Array) -> jax.Array:
    return in_collision_soa(robot, scene, jnp.moveaxis(q, -1, 0), margin, attached)


def in_collision(
    robot: Robot, scene: Scene, q: object, margin: float = 0.0, attached: object | None = None
) -> jax.Array:
    """``(*batch,)`` bool: configuration ``q`` ``(*batch, dof)`` collides with the scene or itself."""
    q = check_q(robot, q)
    att = jnp.zeros((0, 4), jnp.float32) if attached is None else _check_attached(attached)
    return in_collision_core(robot, scene, q, jnp.float32(margin), att)


def _check_attached(a: object) -> jax.Array:
    a = np.asarray(a, np.float64)
    if a.ndim != 2 or a.shape[1] != 4 or not np.all(np.isfinite(a)) or np.any(a[:, 3] < 0):
        raise InvalidInput(f"attached spheres must be finite (A, 4) rows [x, y, z, r>=0], got shape {a.shape}")
    return device_f32(a)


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
    u = scene.cylinder_p1 - scene.cylinder_p0
    L = _safe_norm(jnp.sum(u * u, -1))
    u = u / jnp.maximum(L, 1e-12)[:, None]
    w = c[:, None] - scene.cylinder_p0[None]
    a = jnp.sum(w * u[None], -1)
    dr = _safe_norm(jnp.maximum(jnp.sum(w * w, -1) - a * a, 0.0)) - scene.cylinder_radius[None]
    da = jnp.maximum(-a, a - L[None])
    dy = jnp.where((dr <= 0) & (da <= 0), jnp.maximum(dr, da),
                   _safe_norm(jnp.maximum(dr, 0.0) ** 2 + jnp.maximum(da, 0.0) ** 2))
    d = jnp.minimum(d, jnp.min(jnp.where(scene.cylinder_mask[None], dy, inf), -1, initial=inf))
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
