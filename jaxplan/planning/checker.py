"""The one batched state checker every stored or returned motion goes through.

A state is valid when it is inside the joint limits and the task's joint restrictions, the robot's
spheres clear the scene (with a margin) and themselves, the tool tilt is within tolerance, the robot
stays above a per-state *storage top* inside the storage footprint (thesis §4.2.3.2: virtual collision
objects for the surface and the object below the target), and the optional tool-attached object clears
the scene and its own per-state top. Paths are checked by densifying them in joint space (≤ 1° per
joint by default) and checking every sample in one call, chunked to bound memory.
"""

from __future__ import annotations

import dataclasses
import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan.collision import Scene, attached_soa, scene_hits_soa, self_hits_soa, spheres_soa
from jaxplan.kinematics import frames_soa, link_soa
from jaxplan.robot import Robot

CHUNK = 16384
NO_TOP = -1.0e4  # a storage top this low never constrains anything


@dataclasses.dataclass(frozen=True)
class CheckParams:
    """Tolerances of the state check (plain numbers; a change recompiles nothing)."""

    margin: float = 0.01
    """Clearance added to every robot sphere against the scene [m]."""
    tilt_tol_deg: float = 1.0
    """Maximum angle between tool z and world −z [deg]."""
    resolution_deg: float = 1.0
    """Maximum joint step between densely checked path samples [deg]."""
    footprint: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    """Storage footprint (x_min, x_max, y_min, y_max) [m] under which the per-state top applies."""
    restricted: bool = True
    """Apply the task's joint restrictions (thesis §4.2.3.2) on top of the joint limits."""


def _footprint_hits(x, y, z, r, fp, top):
    """Spheres ``(S, *B)`` intersecting the box ``fp × (−∞, top]`` (``top (*B,)``)."""
    ex = jnp.maximum(jnp.maximum(fp[0] - x, x - fp[1]), 0.0)
    ey = jnp.maximum(jnp.maximum(fp[2] - y, y - fp[3]), 0.0)
    ez = jnp.maximum(z - top[None], 0.0)
    return jnp.any(ex * ex + ey * ey + ez * ez < r * r, axis=0)


@jax.jit
def _valid_core(robot, scene, q, lo, hi, cos_tol, margin, fp, top, attached, top_att):
    """``q (dof, N)`` → ``(N,)`` valid."""
    ok = jnp.all((q >= lo[:, None]) & (q <= hi[:, None]), axis=0)
    frames = frames_soa(robot, q)
    x, y, z = spheres_soa(robot, frames)
    r = jnp.broadcast_to(robot.sphere_radius[:, None], x.shape)
    hit = scene_hits_soa(scene, x, y, z, r + margin) | self_hits_soa(robot, x, y, z, 0.0)
    # The base and shoulder never move over the storage footprint: skip frames 0 and 1.
    moving = np.asarray([f >= 2 for f in robot.sphere_frame])
    if moving.any():
        hit |= _footprint_hits(x[moving], y[moving], z[moving], r[moving], fp, top)
    tool = link_soa(robot, frames, len(robot.link_names) - 1)
    ok &= -tool[0][8] >= cos_tol
    if attached.shape[0] > 0:
        ax, ay, az, ar = attached_soa(tool, attached)
        hit |= scene_hits_soa(scene, ax, ay, az, ar + margin)
        hit |= _footprint_hits(ax, ay, az, ar, fp, top_att)
    return ok & ~hit


def states_valid(
    robot: Robot,
    scene: Scene,
    q: np.ndarray,
    params: CheckParams = CheckParams(),
    top: np.ndarray | None = None,
    attached: np.ndarray | None = None,
    top_attached: np.ndarray | None = None,
) -> np.ndarray:
    """Validity of states ``q (N, dof)``; ``top``/``top_attached`` ``(N,)`` storage tops [m]."""
    q = np.asarray(q, np.float32).reshape(-1, robot.dof)
    n = len(q)
    top = np.full(n, NO_TOP, np.float32) if top is None else np.broadcast_to(np.asarray(top, np.float32), (n,))
    ta = NO_TOP if top_attached is None else top_attached
    ta = np.broadcast_to(np.asarray(ta, np.float32), (n,))
    att = np.zeros((0, 4), np.float32) if attached is None else np.asarray(attached, np.float32)
    lo = robot.restrict_lower if params.restricted else robot.lower
    hi = robot.restrict_upper if params.restricted else robot.upper
    cos_tol = jnp.float32(math.cos(math.radians(params.tilt_tol_deg)))
    fp = jnp.asarray(params.footprint, jnp.float32)
    out = np.empty(n, bool)
    size = CHUNK if n > CHUNK else max(64, 1 << max(0, (n - 1).bit_length()))  # few shapes → few compiles
    for s in range(0, n, size):
        e = min(s + size, n)
        qc = np.zeros((size, robot.dof), np.float32)
        qc[: e - s] = q[s:e]
        qc[e - s :] = q[e - 1]
        tc = np.full(size, top[e - 1], np.float32)
        tc[: e - s] = top[s:e]
        tac = np.full(size, ta[e - 1], np.float32)
        tac[: e - s] = ta[s:e]
        v = _valid_core(robot, scene, jnp.asarray(qc.T), lo, hi, cos_tol, jnp.float32(params.margin), fp,
                        jnp.asarray(tc), jnp.asarray(att), jnp.asarray(tac))
        out[s:e] = np.asarray(v)[: e - s]
    return out


def densify(path: np.ndarray, resolution: float) -> np.ndarray:
    """Waypoints ``(T, dof)`` → samples with max joint step ≤ ``resolution`` [rad], every waypoint kept."""
    path = np.asarray(path, np.float64)
    if len(path) < 2:
        return path.copy()
    out = [path[:1]]
    for a, b in zip(path[:-1], path[1:]):
        n = max(1, int(math.ceil(np.abs(b - a).max() / resolution - 1e-9)))
        t = np.arange(1, n + 1)[:, None] / n
        out.append(a + (b - a) * t)
    return np.concatenate(out)


def densify_batch(paths: np.ndarray, lengths: np.ndarray, resolution: float) -> tuple[np.ndarray, np.ndarray]:
    """Padded paths ``(C, T, dof)`` with ``lengths (C,)`` → dense samples ``(N, dof)`` and owner ``(N,)``."""
    paths = np.asarray(paths, np.float64)
    C, T, _ = paths.shape
    seg_ok = np.arange(T - 1)[None] < (np.asarray(lengths)[:, None] - 1)
    d = np.abs(np.diff(paths, axis=1)).max(-1)
    n = np.where(seg_ok, np.maximum(1, np.ceil(d / resolution - 1e-9)), 0).astype(np.int64)
    owners, samples = [np.arange(C)], [paths[:, 0]]
    cnt = n.ravel()
    if cnt.sum():
        seg = np.repeat(np.arange(cnt.size), cnt)
        k = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt) + 1
        c, t = np.divmod(seg, T - 1)
        frac = (k / cnt[seg])[:, None]
        samples.append(paths[c, t] + (paths[c, t + 1] - paths[c, t]) * frac)
        owners.append(c)
    return np.concatenate(samples), np.concatenate(owners)


def paths_valid(
    robot: Robot,
    scene: Scene,
    paths: np.ndarray,
    lengths: np.ndarray,
    params: CheckParams = CheckParams(),
    top: np.ndarray | None = None,
    attached: np.ndarray | None = None,
    top_attached: np.ndarray | None = None,
) -> np.ndarray:
    """Validity of whole padded paths ``(C, T, dof)``, densified at ``params.resolution_deg``: ``(C,)``.

    ``top``/``top_attached`` are per path ``(C,)``.
    """
    C = len(paths)
    if C == 0:
        return np.zeros(0, bool)
    samples, owner = densify_batch(paths, lengths, math.radians(params.resolution_deg))
    t = None if top is None else np.asarray(top, np.float32)[owner]
    ta = None if top_attached is None else np.asarray(top_attached, np.float32)[owner]
    ok = states_valid(robot, scene, samples, params, t, attached, ta)
    bad = np.zeros(C, bool)
    np.logical_or.at(bad, owner, ~ok)
    return ~bad


def path_tilt_deg(robot: Robot, paths: np.ndarray, lengths: np.ndarray, resolution_deg: float = 1.0) -> np.ndarray:
    """Maximum tool tilt along each densified path [deg], ``(C,)``."""
    from jaxplan.kinematics import tool_tilt

    samples, owner = densify_batch(paths, lengths, math.radians(resolution_deg))
    tilt = np.degrees(np.asarray(tool_tilt(robot, samples.astype(np.float32))))
    out = np.zeros(len(paths))
    np.maximum.at(out, owner, tilt)
    return out


# A partial for OMPL-style callers: a fixed problem, states in, flags out.
def bound_checker(robot: Robot, scene: Scene, params: CheckParams, top: float, attached=None, top_attached=NO_TOP):
    """``f(q (N, dof)) -> (N,) bool`` for one planning problem."""
    return partial(
        states_valid, robot, scene, params=params, top=np.float32(top), attached=attached,
        top_attached=np.float32(top_attached),
    )
