"""The one batched state checker every stored or returned motion goes through.

A state is valid when it is inside the joint limits and the task's joint restrictions, the tool tilt is
within tolerance, the robot's spheres clear the scene (with a margin), themselves, and per-state
virtual boxes (thesis §4.2.3.2: the storage surface and the object below the target), and the optional
tool-attached object clears the scene and its own virtual boxes. Paths are densified in joint space
(≤ 1° per joint by default, and no sphere moving more than the margin between two samples); all paths' samples
are checked together, coarse to fine (`paths_valid`: sparse samples with swept clearance first, the samples
between only where those fail), with the answer of checking every sample.
"""

from __future__ import annotations

import math
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan.collision import attached_soa, scene_hits_soa, self_hits_soa, spheres_soa
from jaxplan.kinematics import frames_soa, link_soa, tool_tilt
from jaxplan.errors import InvalidInput
from jaxplan.paths import densify_groups, path_order, sample_positions
from jaxplan.planning.params import CheckParams
from jaxplan.robot import Robot
from jaxplan.scene import Scene

CHUNK = 4096
"""Largest padded batch of the full-scene check (and of swept boxes): measured on this 2-core machine, 64k UR10 /
FANUC states in one core take 1.5 µs per state in chunks of 4,096, 1.6–1.7 at 2,048 or 1,024, 2.6 at 16,384
(larger batches leave the CPU caches)."""
FULL_SIZES = (64, 256, 1024, CHUNK)
"""The padded batch sizes of the full-scene check: four shapes to compile (a new shape costs ~1.4 s here; padding
a 65-state batch to 256 costs about 0.3 ms). OMPL's edges (100–200 states) share one shape."""
GROUP = 64
"""States per obstacle selection of the check near obstacles (`states_valid` with ``near``): each run of 64
consecutive states (a stretch of one path, or of a few short ones) is checked against only the obstacles near it,
so a batch of many picks' paths spread over the whole cell costs what its stretches cost one by one."""
NEAR_GROUPS = (1, 2, 4, 8, 16)
"""The padded group counts of one call of the near check (up to 1,024 states; larger batches leave the CPU caches:
measured 21 µs per UR10 state at 1,024, 88 µs at 16,384), so more states go in several calls."""


def _vbox_hits(x, y, z, r, boxes):
    """Spheres ``(S, N)`` against per-state axis-aligned boxes ``boxes (V, 6, N)`` (lo xyz, hi xyz)."""
    hit = jnp.zeros(x.shape[1:], bool)
    for v in range(boxes.shape[0]):
        b = boxes[v][:, None]  # (6, 1, N)
        ex = jnp.maximum(jnp.maximum(b[0] - x, x - b[3]), 0.0)
        ey = jnp.maximum(jnp.maximum(b[1] - y, y - b[4]), 0.0)
        ez = jnp.maximum(jnp.maximum(b[2] - z, z - b[5]), 0.0)
        hit |= jnp.any(ex * ex + ey * ey + ez * ez < r * r, axis=0)
    return hit


def _pose_ok(robot, q, tool, lo, hi, cos_tol):
    """Joint limits, restrictions, coupled limits and tool tilt of states ``q (dof, N)``: ``(N,)``."""
    ok = jnp.all((q >= lo[:, None]) & (q <= hi[:, None]), axis=0)  # guard: joint limits and restrictions
    if robot.coupled_A.shape[0]:
        s = robot.coupled_A @ q
        ok &= jnp.all((s >= robot.coupled_lower[:, None]) & (s <= robot.coupled_upper[:, None]), axis=0)  # guard: coupled limits
    return ok & (-tool[0][8] >= cos_tol)  # guard: tool tilt


@jax.jit
def _pose_core(robot, q, lo, hi, cos_tol):
    """`_pose_ok` of states ``q (dof, N)`` alone (no spheres): the check of the states a coarse sample's
    swept clearance already covers (`paths_valid`)."""
    return _pose_ok(robot, q, link_soa(robot, frames_soa(robot, q), len(robot.link_names) - 1), lo, hi, cos_tol)


@jax.jit
def _self_core(robot, q):
    """Whether the spheres of states ``q (dof, N)`` clear each other (the active self-collision pairs, no margin,
    as in `_valid_core`): ``(N,)``."""
    x, y, z = spheres_soa(robot, frames_soa(robot, q))
    return ~self_hits_soa(robot, x, y, z, 0.0)


def _pair_sweep(robot, cum):
    """``(P, N)``: per active self-collision pair, the sweep of the joints between its two spheres' frames."""
    ia, ib = (np.asarray(i, dtype=np.int32) for i in robot.self_pairs)
    f = np.asarray(robot.sphere_frame)
    lo, hi = np.minimum(f[ia], f[ib]), np.maximum(f[ia], f[ib])
    return cum[hi] - cum[lo]


@partial(jax.jit, static_argnames=("scene_only",))
def _valid_core(robot, scene, q, lo, hi, cos_tol, margin, vboxes, attached, vboxes_att, sweep, scene_only=False):
    """``q (dof, N)`` → ``(N,)`` valid. Each guard is one line, so that a test can delete it.

    ``sweep (dof, N)`` [m]: per state and joint, how far that joint's turning may move any sphere (or the held
    object) in the motions this state stands for (0: the plain check, for the state alone). Each sphere's
    clearance grows by the sweep of the joints that move it, each sphere pair's by that of the joints between
    its two links (the ones below move both alike), so that a valid state stays valid over all those motions
    (`paths_valid`'s coarse samples)."""
    # cum[f]: the sweep of joints 0 .. f-1, the ones that move frame f (frame 0, the base: none)
    cum = jnp.concatenate([jnp.zeros_like(sweep[:1]), jnp.cumsum(sweep, axis=0)])
    frames = frames_soa(robot, q)
    x, y, z = spheres_soa(robot, frames)
    grow = cum[np.asarray(robot.sphere_frame)]  # (S, N)
    r = robot.sphere_radius[:, None] + grow
    tool = link_soa(robot, frames, len(robot.link_names) - 1)
    has_obj = attached.shape[0] > 0
    if has_obj:
        ax, ay, az, ar = attached_soa(tool, attached)
    # The base (frame 0) never moves: an obstacle it touches (the platform it stands on) cannot be reached by a
    # motion, so only the moving links' spheres are checked against the scene.
    mv = np.asarray([f >= 1 for f in robot.sphere_frame])
    hit = scene_hits_soa(scene, x[mv], y[mv], z[mv], r[mv] + margin)  # guard: robot spheres vs scene, with the margin
    if has_obj:
        ar = ar + cum[-1][None]
        hit |= scene_hits_soa(scene, ax, ay, az, ar + margin)  # guard: attached object vs scene
    if scene_only:
        return ~hit
    ok = _pose_ok(robot, q, tool, lo, hi, cos_tol)
    hit |= self_hits_soa(robot, x, y, z, _pair_sweep(robot, cum))  # guard: self-collision pairs
    # Virtual boxes are task geometry away from the base: the base and shoulder (frames 0, 1) skip them.
    moving = np.asarray([f >= 2 for f in robot.sphere_frame])
    if moving.any() and vboxes.shape[0]:
        hit |= _vbox_hits(x[moving], y[moving], z[moving], r[moving], vboxes)  # guard: storage surface, pick object
    if has_obj and vboxes_att.shape[0]:
        hit |= _vbox_hits(ax, ay, az, ar, vboxes_att)  # guard: attached object vs storage surface
    return ok & ~hit


_KINDS = ("plane", "box", "sphere", "capsule", "cylinder")
_FIELDS = {"plane": ("plane_n", "plane_d"), "box": ("box_center", "box_R", "box_half"),
           "sphere": ("sphere_center", "sphere_radius"), "capsule": ("capsule_p0", "capsule_p1", "capsule_radius"),
           "cylinder": ("cylinder_p0", "cylinder_p1", "cylinder_radius")}


def _primitive_boxes(scene: Scene, kind: str) -> tuple[jax.Array, jax.Array]:
    """In-jit AABBs ``lo, hi (n, 3)`` of one kind's primitives (planes: unbounded)."""
    if kind == "plane":
        n = scene.plane_d.shape[0]
        return jnp.full((n, 3), -jnp.inf), jnp.full((n, 3), jnp.inf)
    if kind == "box":
        ext = jnp.einsum("kij,kj->ki", jnp.abs(scene.box_R), scene.box_half)
        return scene.box_center - ext, scene.box_center + ext
    if kind == "sphere":
        r = scene.sphere_radius[:, None]
        return scene.sphere_center - r, scene.sphere_center + r
    p0, p1 = getattr(scene, f"{kind}_p0"), getattr(scene, f"{kind}_p1")
    r = getattr(scene, f"{kind}_radius")[:, None]  # a capsule's box bounds a cylinder too
    return jnp.minimum(p0, p1) - r, jnp.maximum(p0, p1) + r


def _select(scene: Scene, lo: jax.Array, hi: jax.Array, capacity: tuple[int, ...]) -> tuple[Scene, jax.Array]:
    """The primitives whose AABBs meet the box ``[lo, hi]`` (3,), gathered into a scene of ``capacity`` per kind
    (`_KINDS` order); ``overflow`` when more meet it than fit (the caller then checks against the whole scene)."""
    out, overflow = {}, jnp.zeros((), bool)
    for kind, cap in zip(_KINDS, capacity):
        if getattr(scene, f"{kind}_mask").shape[0] == 0:  # none of this kind at all: an empty, masked slot set
            for f in _FIELDS[kind]:
                a = getattr(scene, f)
                out[f] = jnp.zeros((cap,) + a.shape[1:], a.dtype)
            out[f"{kind}_mask"] = jnp.zeros((cap,), bool)
            continue
        plo, phi = _primitive_boxes(scene, kind)
        hit = getattr(scene, f"{kind}_mask") & jnp.all((plo <= hi) & (phi >= lo), axis=-1)
        count = jnp.sum(hit)
        overflow |= count > cap
        idx = jnp.nonzero(hit, size=cap, fill_value=0)[0] if cap else jnp.zeros((0,), jnp.int32)
        for f in _FIELDS[kind]:
            out[f] = getattr(scene, f)[idx]
        out[f"{kind}_mask"] = jnp.arange(cap) < count
    return Scene(**out), overflow


@partial(jax.jit, static_argnames=("capacity",))
def _near_valid_core(robot, scene, q, lo, hi, cos_tol, margin, vboxes, attached, vboxes_att, sweep, capacity):
    """`_valid_core` against only the obstacles near the states ``q (dof, N)`` (their spheres' AABB grown by the
    margin and the largest total ``sweep``), gathered into a small fixed-capacity scene: the cost does not grow
    with the live scene. Returns ``(valid (N,), overflow)``; on overflow the result is not to be used."""
    box = _state_aabbs(robot, q, attached)
    pad = margin + jnp.max(jnp.sum(sweep, axis=0)) + 1e-3
    sub, overflow = _select(scene, jnp.min(box[:3], axis=1) - pad, jnp.max(box[3:], axis=1) + pad, capacity)
    return _valid_core(robot, sub, q, lo, hi, cos_tol, margin, vboxes, attached, vboxes_att, sweep), overflow


@partial(jax.jit, static_argnames=("capacity",))
def _near_groups_core(robot, scene, q, lo, hi, cos_tol, margin, vboxes, attached, vboxes_att, sweep, capacity):
    """`_near_valid_core` of groups of states, each against its own near obstacles: ``q (G, dof, GROUP)``,
    ``vboxes (G, V, 6, GROUP)``, ``vboxes_att (G, V', 6, GROUP)``, ``sweep (G, dof, GROUP)`` → ``valid (G, GROUP)``,
    ``overflow (G,)``. One group (most of a single query's calls) is the plain program with a group axis: smaller
    than the vmapped one, so a later process loads it faster from the persistent cache."""
    core = partial(_near_valid_core, capacity=capacity)
    if q.shape[0] == 1:
        valid, overflow = core(robot, scene, q[0], lo, hi, cos_tol, margin, vboxes[0], attached, vboxes_att[0], sweep[0])
        return valid[None], overflow[None]
    axes = (None, None, 0, None, None, None, None, 0, None, 0, 0)
    return jax.vmap(core, in_axes=axes)(robot, scene, q, lo, hi, cos_tol, margin, vboxes, attached, vboxes_att, sweep)


def resolve_margin(robot: Robot, params: CheckParams) -> float:
    """The clearance margin a check uses: ``params.margin``, or the robot's own (`Robot.margin`)."""
    # (np.asarray first: float() of a JAX array costs ~10 µs here, of its cached host copy ~2)
    return float(np.asarray(robot.margin)) if params.margin is None else float(params.margin)


def sampling(robot: Robot, params: CheckParams) -> tuple[float, np.ndarray, float]:
    """How paths are sampled for the dense check: ``(resolution [rad], weights (dof,) [m/rad], max_move [m])``.

    ``Robot.joint_reach`` bounds how far any robot sphere (or a held object) is from each joint axis, so
    with ``Σ_j reach_j |Δq_j| ≤ max_move`` between two samples no sphere moves more than ``max_move`` =
    margin − the spheres' coverage bound: a state between two clear samples is clear of the real arm's
    meshes by at least half the margin."""
    bound = float(np.asarray(robot.sphere_bound))
    max_move = resolve_margin(robot, params) - bound
    if not max_move > 0:
        raise InvalidInput(f"the check margin {resolve_margin(robot, params)} m must exceed the spheres' coverage "
                           f"bound {bound} m")
    return math.radians(params.resolution_deg), np.asarray(robot.joint_reach, np.float64), max_move


def _padded(s: int, e: int, size: int) -> np.ndarray:
    """Indices of rows ``s .. e-1`` padded to ``size`` with the last one (a compiled batch size)."""
    return np.minimum(np.arange(s, s + size), e - 1)


def _bounds(robot: Robot, params: CheckParams) -> tuple[np.ndarray, np.ndarray, np.float32]:
    """The joint bounds a check keeps (limits, or the task's restrictions) and the cosine of the tilt tolerance."""
    lo = robot.restrict_lower if params.restricted else robot.lower  # guard: restrictions (lower)
    hi = robot.restrict_upper if params.restricted else robot.upper  # guard: restrictions (upper)
    return lo, hi, np.float32(math.cos(math.radians(params.tilt_tol_deg)))


def _full_chunks(n: int):
    """``(s, e, idx)`` for rows ``s .. e-1`` of ``n``, in chunks of one `FULL_SIZES` size, padded to it (`_padded`):
    the compiled shapes of the checks without obstacles."""
    size = next(k for k in FULL_SIZES if k >= min(n, CHUNK)) if n else 1
    for s in range(0, n, size):
        e = min(s + size, n)
        yield s, e, _padded(s, e, size)


def _per_state(fn, q: np.ndarray, dtype=bool) -> np.ndarray:
    """``fn`` of the rows of ``q (N, dof)`` (float32) in padded `FULL_SIZES` chunks (`_full_chunks`): ``(N,)``."""
    out = np.empty(len(q), dtype)
    for s, e, idx in _full_chunks(len(q)):
        out[s:e] = np.asarray(fn(q[idx]))[: e - s]
    return out


def poses_valid(robot: Robot, q: np.ndarray, params: CheckParams = CheckParams()) -> np.ndarray:
    """Joint limits (or restrictions), coupled limits and tool tilt of states ``q (N, dof)``, no collision: ``(N,)``."""
    lo, hi, cos_tol = _bounds(robot, params)
    return _per_state(lambda x: _pose_core(robot, np.ascontiguousarray(x.T), lo, hi, cos_tol),
                      np.asarray(q, np.float32).reshape(-1, robot.dof))


def self_clear(robot: Robot, q: np.ndarray) -> np.ndarray:
    """``(N,)``: the robot's spheres at states ``q (N, dof)`` clear each other (the check's own self-collision test;
    the spheres cover the meshes, so where they clear each other the meshes do). Compiled for `FULL_SIZES`."""
    return _per_state(lambda x: _self_core(robot, np.ascontiguousarray(x.T)), np.asarray(q, np.float32).reshape(-1, robot.dof))


def states_valid(
    robot: Robot,
    scene: Scene,
    q: np.ndarray,
    params: CheckParams = CheckParams(),
    vboxes: np.ndarray | None = None,
    attached: np.ndarray | None = None,
    vboxes_attached: np.ndarray | None = None,
    near: tuple[int, ...] | None = None,
    sweep: np.ndarray | None = None,
    overflow_invalid: bool = False,
) -> np.ndarray:
    """Validity of states ``q (N, dof)``.

    ``near``: a capacity per primitive kind (plane, box, sphere, capsule, cylinder), or several such tiers,
    smallest first: each group of `GROUP` consecutive states is checked only against the obstacles near it, gathered
    into a scene of the first tier that holds them (the whole scene when none does), so the cost and the compiled
    shapes do not depend on the size of ``scene``, and a batch of paths spread over the cell costs what its
    stretches cost one by one. The check's cost grows with the capacity (per UR10 state at 1,024: 1.9 µs
    with (4, 4, 4, 1, 1), 10.4 µs with (8, 16, 64, 8, 8), measured), so a small first tier pays off whenever
    few obstacles are near; a group it cannot hold costs one small check more.

    ``vboxes (N, V, 6)`` / ``vboxes_attached (N, V', 6)``: per-state axis-aligned virtual boxes
    ``[x_lo, y_lo, z_lo, x_hi, y_hi, z_hi]`` the robot / the attached object must clear (storage surface,
    pick object). ``attached (A, 4)``: object spheres ``[x, y, z, r]`` in the tool frame. ``sweep (N, dof)``:
    per state and joint, the farthest that joint's turning moves a sphere in the motions the state stands for
    [m] (`_valid_core`; default none: the states alone). ``overflow_invalid``: a group whose near obstacles
    overflow every tier is reported invalid instead of checked against the whole scene (for a coarse check,
    whose failures are only checked more finely).
    """
    q = np.asarray(q, np.float32).reshape(-1, robot.dof)
    n = len(q)
    sw = np.zeros((robot.dof, n), np.float32) if sweep is None else np.asarray(sweep, np.float32).reshape(n, robot.dof).T
    vb = np.zeros((n, 0, 6), np.float32) if vboxes is None else np.broadcast_to(np.asarray(vboxes, np.float32), (n,) + np.shape(vboxes)[-2:])
    va = np.zeros((n, 0, 6), np.float32) if vboxes_attached is None else np.broadcast_to(
        np.asarray(vboxes_attached, np.float32), (n,) + np.shape(vboxes_attached)[-2:])
    att = np.zeros((0, 4), np.float32) if attached is None else np.asarray(attached, np.float32)
    lo, hi, cos_tol = _bounds(robot, params)
    margin = np.float32(resolve_margin(robot, params))
    out = np.empty(n, bool)
    use_near = near is not None and not params.scene_only
    tiers = () if near is None else (tuple(tuple(t) for t in near) if np.ndim(near) == 2 else (tuple(near),))

    def args_of(idx: np.ndarray) -> tuple:
        """The core's arguments for the states ``idx (..., N)``: each state's arrays with its states last."""
        k = idx.ndim - 1  # group axis first (the near check), or none
        T = lambda a, axes: np.ascontiguousarray(np.transpose(a, axes))  # noqa: E731
        return (robot, scene, T(q[idx], tuple(range(k)) + (k + 1, k)), lo, hi, cos_tol, margin,
                T(vb[idx], tuple(range(k)) + (k + 1, k + 2, k)), att, T(va[idx], tuple(range(k)) + (k + 1, k + 2, k)),
                T(sw.T[idx], tuple(range(k)) + (k + 1, k)))

    def whole(s: int, e: int, size: int) -> None:
        out[s:e] = np.asarray(_valid_core(*args_of(_padded(s, e, size)), scene_only=params.scene_only))[: e - s]

    if not use_near:  # few shapes → few compiles (padding a small batch costs far less than compiling one more shape)
        size = next(k for k in FULL_SIZES if k >= min(n, CHUNK))
        for s in range(0, n, size):
            whole(s, min(s + size, n), size)
        return out
    # Near obstacles: groups of GROUP consecutive states, up to NEAR_GROUPS[-1] groups per call (padded to a
    # NEAR_GROUPS count: five shapes per tier to compile at start-up), each group against the obstacles near it in
    # the first tier that holds them.
    pending = list(range(0, n, GROUP))
    for cap in tiers:
        left = []
        for c in range(0, len(pending), NEAR_GROUPS[-1]):
            starts = pending[c : c + NEAR_GROUPS[-1]]
            count = next(k for k in NEAR_GROUPS if k >= len(starts))
            idx = np.stack([_padded(s, min(s + GROUP, n), GROUP) for s in starts + starts[-1:] * (count - len(starts))])
            v, overflow = _near_groups_core(*args_of(idx), capacity=cap)
            v, overflow = np.asarray(v), np.asarray(overflow)  # (bool() of a fresh JAX array costs ~80 µs here)
            for j, s in enumerate(starts):
                if overflow[j]:
                    left.append(s)
                else:
                    e = min(s + GROUP, n)
                    out[s:e] = v[j, : e - s]
        pending = left
    for s in pending:  # more obstacles near these states than the largest tier holds
        e = min(s + GROUP, n)
        if overflow_invalid:
            out[s:e] = False
        else:  # the whole scene, for these states
            whole(s, e, GROUP)
    return out


def paths_valid(
    robot: Robot,
    scene: Scene,
    paths: np.ndarray,
    lengths: np.ndarray,
    params: CheckParams = CheckParams(),
    vboxes: np.ndarray | None = None,
    attached: np.ndarray | None = None,
    vboxes_attached: np.ndarray | None = None,
    near: tuple[int, ...] | None = None,
) -> np.ndarray:
    """Validity of whole padded paths ``(C, T, dof)``, densified at ``params.resolution_deg``: ``(C,)``.

    ``vboxes``/``vboxes_attached`` are per path, ``(C, V, 6)``.
    """
    bad, _ = _paths_bad(robot, scene, paths, lengths, params, vboxes, attached, vboxes_attached, near, None)
    return ~bad


def ranked_paths_valid(
    robot: Robot,
    scene: Scene,
    paths: np.ndarray,
    lengths: np.ndarray,
    ranked: tuple[np.ndarray, np.ndarray],
    params: CheckParams = CheckParams(),
    attached: np.ndarray | None = None,
    near: tuple[int, ...] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """`paths_valid` of the options of picks: ``(valid (C,), decided (C,))``; an undecided path is not known either way.

    ``ranked = (pick (C,), rank (C,))``: an option's paths share its pick and rank (lower is better), and a pick
    wants only its best option that passes: once all of an option's paths have passed their collision checks, its
    pick's lower-ranked options are checked no further (`_outranked`); a decided path has `paths_valid`'s verdict.
    """
    bad, left = _paths_bad(robot, scene, paths, lengths, params, None, attached, None, near, ranked)
    return ~bad, ~left


def _paths_bad(robot, scene, paths, lengths, params, vboxes, attached, vboxes_attached, near, ranked):
    """``(bad (C,), undecided (C,))`` of `paths_valid` / `ranked_paths_valid` (``ranked`` None: all decided)."""
    C = len(paths)
    bad = np.zeros(C, bool)
    left = np.zeros(C, bool)
    samp = sampling(robot, params)
    # (in groups: bounded work arrays, however many paths)
    for g, samples, owner in densify_groups(paths, lengths, *samp):  # guard: dense sampling
        vb = None if vboxes is None else np.asarray(vboxes[g], np.float32)
        va = None if vboxes_attached is None else np.asarray(vboxes_attached[g], np.float32)
        rk = None if ranked is None else (np.asarray(ranked[0])[g], np.asarray(ranked[1])[g])
        b, u = _samples_bad(robot, scene, samples, owner, g.stop - g.start, params, samp[1], vb, attached, va, near, rk)
        bad[g] |= b
        left[g] |= u
    return bad, left


COARSE_STRIDES = (16, 4)
"""`paths_valid` checks every 16th dense sample of a path first, every 4th where that fails, every sample where
that fails: a coarse sample is checked with its clearance grown by its sweep to the neighbouring ones, so that
a pass covers every sample between (the same answer as checking them all, with far fewer states checked where
the path is far from obstacles). Measured on the UR10 default grid's verification: 14.8 s with every sample,
3.4 s with (16, 4), 4.2 s with (8,)."""
COARSE_STRIDES_SMALL = (8,)
"""The strides of a check of few samples (≤ `SMALL_CHECK`, e.g. one online query's): each level is one more call
of ~0.3 ms whatever its size, so one level. Measured in one process, alternating, 200 queries each: UR10 p50 /
p95 4.5 / 11.7 ms against 5.4 / 14.7 ms checking every sample, FANUC 11.3 / 53.9 against 13.3 / 57.8 ms
(whole online-benchmark runs on this machine vary more than that between runs)."""
SMALL_CHECK = 4096
FINE_WAVE = 1024
"""A plain (last-level) check of more samples than this runs in two waves: the ends of the intervals that failed
their swept check first (in clutter most are invalid themselves, which decides their path), then the samples
between of the paths still undecided. The answer is the same; a batch of many picks whose first options run
through clutter checked ~30,000 such samples per round, ~70 % of them invalid (FANUC, measured)."""


def _outranked(pending: np.ndarray, bad: np.ndarray, o: np.ndarray, count: int, ranked) -> np.ndarray:
    """``(count,)``: the paths of options ranked below their pick's best option all of whose paths have no sample
    ``pending`` and none invalid (`paths_valid`'s ``ranked``). (That option's limits and tilt between its coarse
    samples are checked last, so it may still fail: its pick then asks again about the skipped ones.)"""
    pick, rank = (np.asarray(a, np.int64) for a in ranked)
    clear = (np.bincount(o[pending], minlength=count) == 0) & ~bad
    R = int(rank.max()) + 1
    opt = pick * R + rank  # an option's paths share it
    opt_clear = (np.bincount(opt, weights=~clear) == 0)[opt]
    best = np.full(int(pick.max()) + 1, R)
    np.minimum.at(best, pick[opt_clear], rank[opt_clear])
    return rank > best[pick]


def _samples_bad(robot, scene, samples, owner, count, params, weights, vboxes, attached, vboxes_att, near,
                 ranked=None) -> tuple[np.ndarray, np.ndarray]:
    """Whether any dense sample of each of ``count`` paths is invalid (`densify_batch` ``samples (N, dof)``,
    ``owner (N,)``; ``vboxes (count, V, 6)`` per path): ``(count,)``, the answer `states_valid` of all the
    samples gives; and ``(count,)`` which paths were left undecided (``ranked``: `_outranked`; none without).

    Coarse to fine: at stride k the samples at every k-th position of their path (and each path's last) are
    checked with a ``sweep`` of, per joint, half the weighted joint travel ``weights_j Σ |Δq_j|`` along the path
    to the farther neighbouring coarse sample. No sphere moves farther than that from the nearer end of an
    interval, so two passing ends make every sample between pass the collision part of the check; such samples
    get only the limit and tilt check (`poses_valid`). A failed interval's samples go to the next stride, and
    at the end to the plain check."""
    order, p, n = path_order(owner, count)
    q, o = samples[order], owner[order]
    last = p == n[o] - 1
    step = np.zeros(q.shape)
    step[1:] = np.abs(np.diff(q, axis=0)) * np.asarray(weights, np.float64)
    step[p == 0] = 0.0
    arc = np.cumsum(step, axis=0)  # per joint; differences within one path bound the sweep between two samples

    def per_sample(b, idx):
        return None if b is None else b[o[idx]]

    need = np.ones(len(q), bool)
    bad = np.zeros(count, bool)
    skip = np.zeros(count, bool)
    stride = COARSE_STRIDES_SMALL[-1]  # the last level's stride: its interval ends are the first wave's samples
    for k in COARSE_STRIDES if len(q) > SMALL_CHECK else COARSE_STRIDES_SMALL:
        c = np.flatnonzero(need & ((p % k == 0) | last))
        if len(c) < 2:
            break
        stride = k
        pair = (o[c[1:]] == o[c[:-1]]) & (p[c[1:]] - p[c[:-1]] <= k)  # both ends of one interval still to check
        half = np.where(pair[:, None], 0.5 * (arc[c[1:]] - arc[c[:-1]]), 0.0)
        sweep = np.zeros((len(c), q.shape[1]))
        sweep[:-1] = half
        sweep[1:] = np.maximum(sweep[1:], half)
        ok = states_valid(robot, scene, q[c], params, per_sample(vboxes, c), attached, per_sample(vboxes_att, c),
                          near, sweep=sweep, overflow_invalid=True)  # guard: coarse-to-fine sweep
        fail = pair & ~(ok[1:] & ok[:-1])
        mark = np.zeros(len(q) + 1, np.int64)
        mark[c[:-1][fail]] += 1  # fail intervals do not overlap: each coarse index starts and ends at most one
        mark[c[1:][fail] + 1] -= 1
        keep = np.cumsum(mark[:-1]) > 0  # the samples of failed intervals, ends included
        alone = ~(np.r_[pair, False] | np.r_[False, pair])  # e.g. a one-sample path: checked with no sweep
        keep[c[alone & ~ok]] = True
        need &= keep
        if ranked is not None and need.any():
            skip |= _outranked(need, bad, o, count, ranked)
            need &= ~skip[o]
    idx = np.flatnonzero(need)
    waves = [idx]
    if len(idx) > FINE_WAVE:  # (`FINE_WAVE`) interval ends first, then the rest of the paths they leave open
        first = (p[idx] % stride == 0) | last[idx]
        waves = [idx[first], idx[~first]]
    pending = need.copy()
    for w, idx in enumerate(waves):
        if w:
            if ranked is not None and len(idx):
                skip |= _outranked(pending, bad, o, count, ranked)
            idx = idx[~bad[o[idx]] & ~skip[o[idx]]]
        if len(idx):
            ok = states_valid(robot, scene, q[idx], params, per_sample(vboxes, idx), attached,
                              per_sample(vboxes_att, idx), near)
            bad[o[idx][~ok]] = True
        pending[waves[w]] = False
    if not params.scene_only and not need.all():
        idx = np.flatnonzero(~need & ~skip[o])
        bad[o[idx][~poses_valid(robot, q[idx], params)]] = True  # guard: limits and tilt between coarse samples
    return bad, skip & ~bad


def path_tilt_deg(robot: Robot, paths: np.ndarray, lengths: np.ndarray, resolution_deg: float = 1.0) -> np.ndarray:
    """Maximum tool tilt along each densified path [deg], ``(C,)`` (sampled as the dense check samples)."""
    samp = sampling(robot, CheckParams(resolution_deg=resolution_deg))
    out = np.zeros(len(paths))
    for g, samples, owner in densify_groups(paths, lengths, *samp):
        # (the check's sizes: a new path length compiles nothing)
        tilt = np.degrees(_per_state(lambda x: tool_tilt(robot, x), samples.astype(np.float32), np.float64))
        np.maximum.at(out[g], owner, tilt)
    return out




# --------------------------------------------------------------------------------------------------
# Broad phase: swept axis-aligned bounding boxes of stored paths


@jax.jit
def _state_aabbs(robot, q, attached):
    """Per-state AABB ``(6, N)`` (lo xyz, hi xyz) of all robot spheres and the attached spheres."""
    frames = frames_soa(robot, q)
    x, y, z = spheres_soa(robot, frames)
    r = robot.sphere_radius[:, None]
    lo = [jnp.min(c - r, axis=0) for c in (x, y, z)]
    hi = [jnp.max(c + r, axis=0) for c in (x, y, z)]
    if attached.shape[0] > 0:
        tool = link_soa(robot, frames, len(robot.link_names) - 1)
        ax, ay, az, ar = attached_soa(tool, attached)
        lo = [jnp.minimum(l, jnp.min(c - ar, axis=0)) for l, c in zip(lo, (ax, ay, az))]
        hi = [jnp.maximum(h, jnp.max(c + ar, axis=0)) for h, c in zip(hi, (ax, ay, az))]
    return jnp.stack(lo + hi)


SEGMENTS = 8
"""Swept AABBs are stored per stored motion for this many consecutive pieces of its dense samples."""


def segment_of(pos: np.ndarray, n: np.ndarray, segments: int = SEGMENTS) -> np.ndarray:
    """The piece (0 .. segments-1) a dense sample at index ``pos`` of a path with ``n`` samples belongs to."""
    return np.minimum((np.asarray(pos) * segments) // np.maximum(np.asarray(n), 1), segments - 1)


def swept_aabbs(robot: Robot, paths: np.ndarray, lengths: np.ndarray, resolution_deg: float = 1.0,
                attached: np.ndarray | None = None, segments: int = SEGMENTS) -> np.ndarray:
    """AABB ``(C, segments, 6)`` of every sphere (and attached sphere) over the samples of each piece of each
    densified path (piece = `segment_of` the sample's index along the path).

    The samples are exactly those `paths_valid` checks at the same resolution, so a piece whose AABB,
    grown by the check margin, misses every obstacle passes the narrow phase too: the AABB test is an
    exact broad phase for the dense check, piece by piece."""
    C = len(paths)
    out = np.empty((C, segments, 6), np.float32)
    out[..., :3], out[..., 3:] = np.inf, -np.inf
    att = np.zeros((0, 4), np.float32) if attached is None else np.asarray(attached, np.float32)
    samp = sampling(robot, CheckParams(resolution_deg=resolution_deg))
    for g, samples, owner in densify_groups(paths, lengths, *samp) if C else []:
        pos, n = sample_positions(owner, g.stop - g.start)
        key = owner * segments + segment_of(pos, n[owner], segments)
        flat = out[g].reshape(-1, 6)
        for s in range(0, len(samples), CHUNK):
            e = min(s + CHUNK, len(samples))
            idx = _padded(s, e, CHUNK)
            b = np.asarray(_state_aabbs(robot, np.ascontiguousarray(samples[idx].T.astype(np.float32)), att))[:, : e - s].T
            k = key[s:e]
            # After the paths' first samples the keys do not decrease (densify_batch's order): reduce runs of equal
            # keys at once, then merge the few runs into the output.
            starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
            uk = k[starts]
            np.minimum.at(flat[:, :3], uk, np.minimum.reduceat(b[:, :3], starts, axis=0))
            np.maximum.at(flat[:, 3:], uk, np.maximum.reduceat(b[:, 3:], starts, axis=0))
    return out


def union_aabbs(aabbs: np.ndarray) -> np.ndarray:
    """``(..., S, 6)`` piece AABBs → ``(..., 6)`` the AABB of the whole motion."""
    return np.concatenate([aabbs[..., :3].min(-2), aabbs[..., 3:].max(-2)], -1)


def scene_aabbs(scene: Scene) -> np.ndarray:
    """AABB ``(K, 6)`` of every real box, sphere, capsule and cylinder of a scene (half-spaces apart)."""
    parts = []
    m = np.asarray(scene.box_mask)
    if m.any():
        c, R, h = np.asarray(scene.box_center)[m], np.asarray(scene.box_R)[m], np.asarray(scene.box_half)[m]
        ext = np.einsum("kij,kj->ki", np.abs(R), h)
        parts.append(np.concatenate([c - ext, c + ext], 1))
    m = np.asarray(scene.sphere_mask)
    if m.any():
        c, r = np.asarray(scene.sphere_center)[m], np.asarray(scene.sphere_radius)[m][:, None]
        parts.append(np.concatenate([c - r, c + r], 1))
    m = np.asarray(scene.capsule_mask)
    if m.any():
        a, b = np.asarray(scene.capsule_p0)[m], np.asarray(scene.capsule_p1)[m]
        r = np.asarray(scene.capsule_radius)[m][:, None]
        parts.append(np.concatenate([np.minimum(a, b) - r, np.maximum(a, b) + r], 1))
    m = np.asarray(scene.cylinder_mask)
    if m.any():  # the capsule's box bounds the cylinder
        a, b = np.asarray(scene.cylinder_p0)[m], np.asarray(scene.cylinder_p1)[m]
        r = np.asarray(scene.cylinder_radius)[m][:, None]
        parts.append(np.concatenate([np.minimum(a, b) - r, np.maximum(a, b) + r], 1))
    return np.concatenate(parts) if parts else np.zeros((0, 6), np.float32)


def aabb_may_hit(aabbs: np.ndarray, scene: Scene, pad: float) -> np.ndarray:
    """``(C,)``: whether a path's swept AABB, grown by ``pad``, touches any obstacle (conservative)."""
    lo, hi = aabbs[:, None, :3] - pad, aabbs[:, None, 3:] + pad
    ob = scene_aabbs(scene)
    hit = np.zeros(len(aabbs), bool)
    if len(ob):
        hit |= np.any(np.all((lo <= ob[None, :, 3:]) & (hi >= ob[None, :, :3]), axis=-1), axis=1)
    pm = np.asarray(scene.plane_mask)
    if pm.any():
        n, d = np.asarray(scene.plane_n)[pm], np.asarray(scene.plane_d)[pm]
        # the AABB corner lowest along n: obstacle side is n·x < d
        low_corner = np.where(n[None] >= 0, lo, hi)  # (C, P, 3)
        hit |= np.any(np.einsum("cpk,pk->cp", low_corner, n) < d[None], axis=1)
    return hit
