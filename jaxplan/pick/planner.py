"""Online pick planning with a stored cell grid (thesis §4.4).

`PickPlanner.plan_approaches` answers many picks against one live scene in a few batched calls: for every
target it looks up the ok cells within a radius (spatial hash), solves the target's IK for each cell (the
symmetric grasp yaw nearest the cell's, so the wrist turns no more than the gripper's symmetry needs), ranks
the options — the stored approach plus a short straight chart motion, or the straight chart motion from the
start — by predicted executed time, and re-checks the best ones in one dense check against only the
obstacles near them (`LiveScene`: fixed array shapes, so a scene of any size up to the capacity never
recompiles). A stored approach blocked near its end is repaired from its last clear state; when nothing
stored can be used, OMPL plans the whole motion to every valid IK branch of the target. `plan_retract` is
the mirror image with the picked object attached. Nothing is returned that has not been checked densely
against the current scene (collisions, tool tilt, limits, restrictions).
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from jaxplan._files import atomic_write
from jaxplan.errors import InvalidInput
from jaxplan.grid.store import OK, SOURCE, CellGrid, require_robot
from jaxplan.ik import check_pose_array, select_branch, within_limits
from jaxplan.kinematics import tool_pose
from jaxplan.paths import densify_batch, line_durations, pad_paths, path_corners, path_durations, polyline_durations
from jaxplan.pick.index import CellIndex
from jaxplan.pick.live import KINDS, LiveScene
from jaxplan.pick.params import QUERY_CAPACITY, QUERY_CAPACITY_SMALL, PickParams, PickResult
from jaxplan.pick.warp import warp
from jaxplan.planning.chart import (align_to_chart, chart_for, chart_from_joints, chart_solutions, chart_to_joints,
                                    realize_lines)
from jaxplan.planning.checker import (FULL_SIZES, GROUP, NEAR_GROUPS, paths_valid, poses_valid, ranked_paths_valid,
                                      resolve_margin, sampling, self_clear, states_valid)
from jaxplan.planning.motion import plan_motion
from jaxplan.planning.params import PlannerConfig
from jaxplan.robot import Robot, limit_violation
from jaxplan.scene import Scene, voxel_spheres
from jaxplan.timing import blend, blendable, parameterize, parameterize_many
from jaxplan.trajectory import concatenate_paths
from jaxplan.workspace import gripper_down


@jax.jit
def _branches_core(robot: Robot, chart, T: jax.Array, q_ref: jax.Array):
    """Every IK branch of ``T (R, 4, 4)`` on ``chart`` inside the limits, coupling and restrictions:
    ``q (R, K, dof)``, ``ok (R, K)``; and the one nearest ``q_ref (R, dof)``: ``q (R, dof)``, ``found (R,)``."""
    qs, valid = chart_solutions(robot, chart, T, q_ref)
    qa, on = align_to_chart(robot, chart, qs)
    ok = valid & on & within_limits(robot, qa)
    best, found = select_branch(qa, ok, q_ref, robot.restrict_lower, robot.restrict_upper)
    inside = ok & jnp.all((qa >= robot.restrict_lower - 1e-6) & (qa <= robot.restrict_upper + 1e-6), -1)
    return qa, inside, best, found


@jax.jit
def _branches_packed(robot: Robot, chart, T: jax.Array, q_ref: jax.Array) -> jax.Array:
    """`_branches_core` in one ``(R, K·dof + K + dof + 1)`` float32 array: one transfer to the host, not four
    (~50 µs each here)."""
    qa, inside, best, found = _branches_core(robot, chart, T, q_ref)
    R = qa.shape[0]
    return jnp.concatenate([qa.reshape(R, -1), inside.astype(jnp.float32), best, found[:, None].astype(jnp.float32)], 1)


TIMING = {"max_step": 0.05, "min_pieces": 32}
"""How returned paths are time-parameterized (`jaxplan.timing.parameterize`): points at most 0.05 rad apart, at
least 32 intervals on an edge that starts or ends at rest."""

STRAIGHT = math.radians(0.1)
"""Turns below this [rad] between the edges of a stored motion count as straight (`path_corners`)."""


def _rows(n: int) -> int:
    """Padded IK batch sizes (16, 64, 256, …): few shapes, compiled at warm-up."""
    return 16 << (2 * max(0, math.ceil(math.log(max(n, 1) / 16, 4))))


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclasses.dataclass(eq=False)  # compared by identity (options hold arrays)
class _Option:
    """One way to serve a pick: ``direct`` (a straight chart motion), ``lift`` (straight via the lift point above the
    target), ``grid`` (stored + short motion) or ``warp`` (the stored motion warped onto the target)."""

    predicted: float
    kind: str
    q_target: np.ndarray
    cell: int = -1
    """Row among the grid's ok cells (``grid``), -1 for ``direct``."""
    variant: int = 0
    line: np.ndarray | None = None
    """The straight chart motion (start → target, or grasp → cell for a retract)."""
    stored: np.ndarray | None = None
    """The stored motion (``grid``) or the warped one (``warp``; on a non-linear chart mapped only when the option
    comes up for its check, `PickPlanner._realize_warps`)."""
    q_warp: np.ndarray | None = None
    """The configuration a ``warp`` option moves its stored motion's end (approach) or start (retract) to."""
    approach: bool = True
    """Whether a ``warp`` option warps a stored approach (else a retract)."""
    first_hit: int = 0
    """First piece of the stored motion whose swept AABB may meet an obstacle (`SEGMENTS`: none)."""
    via: np.ndarray | None = None
    """The lift configuration above the target (``lift``)."""
    first: np.ndarray | None = None
    """The first straight motion of a ``lift`` option (to the lift configuration)."""
    check: list = dataclasses.field(default_factory=list)
    passed: list = dataclasses.field(default_factory=list)
    """The dense check's verdict per path of ``check`` (empty until checked)."""
    checked: bool = False
    end_blocked: bool = False
    """``q_target`` (a state of the option's last checked path) is invalid: the option fails without its paths
    checked (`_fail_at_end`)."""


def _one_pose(T) -> np.ndarray:
    T = np.asarray(T)
    if T.shape != (4, 4):
        raise InvalidInput(f"target pose must be one (4, 4) matrix, got shape {T.shape}")
    return T[None]


def _rank(o: _Option) -> tuple[float, int]:
    """Options in order of predicted time; times equal to a nanosecond (a warped straight motion is the direct one,
    its time summed another way) in the order direct, lift, grid, warp, so that rounding does not pick the label."""
    return round(o.predicted, 9), _KIND_ORDER[o.kind]


_KIND_ORDER = {"direct": 0, "lift": 1, "grid": 2, "warp": 3}


def _fail_at_end(o: _Option) -> None:
    """Mark option ``o``, whose ``q_target`` is invalid, checked and failed without its paths checked; a stored
    approach's own verdict (which decides a repair) is left open, ``None``, until a repair may use it
    (`PickPlanner._repairable`)."""
    o.checked = True
    deferred = o.kind == "grid" and len(o.check) == 2 and o.check[0] is o.stored
    o.passed = [None, False] if deferred else [False] * max(1, len(o.check))


class _StoredDurations:
    """Predicted durations of the ok cells' stored motions (`path_durations`), computed for a cell when a query
    first needs it: all of them at once cost a FANUC planner ~1 s of start-up, a query's candidates ~0.1 ms."""

    def __init__(self, paths: np.ndarray, lengths: np.ndarray, ok: np.ndarray, vmax: np.ndarray, amax: np.ndarray):
        self._paths, self._lengths, self._ok, self._vmax, self._amax = paths, lengths, ok, vmax, amax
        self._s = np.full(len(ok), np.nan)

    def __getitem__(self, idx):
        i = np.asarray(idx, np.int64)
        need = np.unique(i[np.isnan(self._s[i])])
        if len(need):
            c = self._ok[need]
            self._s[need] = path_durations(self._paths[c], self._lengths[c], self._vmax, self._amax)
        return self._s[idx]


class PickPlanner:
    """Pick planning against a live scene with a stored `CellGrid`.

    The scene given here (e.g. a work cell's fixed environment) plus ``params.capacity`` per primitive kind is
    the largest live scene `set_scene` takes; every scene up to it runs the same compiled code (`warm_up`)."""

    def __init__(self, robot: Robot, grid: CellGrid, scene: Scene | None = None, params: PickParams = PickParams()):
        from jaxplan.description import require_collision_spheres

        require_collision_spheres(robot, "the pick planner")  # an arm link without spheres is never checked
        require_robot(robot, grid.robot_name, grid.robot_hash, f"grid {grid.name!r}")
        self.robot, self.grid, self.params = robot, grid, params
        self.chart = chart_for(robot, robot.q_initial)
        self.gparams = grid.grid_params
        self._obj = self.gparams.geometry.object_spheres()
        base = scene if scene is not None else Scene.build()
        counts, cap = base.counts(), dict(params.capacity)
        self.capacity = {k: cap[k] + counts[k] for k in KINDS}
        """The largest live scene per primitive kind."""
        self._near = tuple(tuple(tier[k] + counts[k] for k in KINDS) for tier in (QUERY_CAPACITY_SMALL, QUERY_CAPACITY))
        """The near check's capacity tiers, smallest first (`states_valid`)."""
        self.fixed = base
        """The scene given here: the cell's fixed environment (`set_point_cloud` adds its spheres to it)."""
        self.set_scene(base)
        self._vmax, self._amax = np.asarray(robot.velocity, np.float64), np.asarray(robot.acceleration, np.float64)
        self._ok = np.nonzero(grid.status == OK)[0]
        ok = self._ok
        self._pos = grid.poses[ok, :3, 3].astype(np.float64)
        self._yaw = np.arctan2(grid.poses[ok, 1, 0], grid.poses[ok, 0, 0])
        self._index = CellIndex(self._pos, params.radius)
        self._qc = grid.q[ok].astype(np.float64)
        if len(ok):
            self._approach_s = _StoredDurations(grid.approach, grid.approach_len, ok, self._vmax, self._amax)
            self._retract_s = _StoredDurations(grid.retract, grid.retract_len, ok, self._vmax, self._amax)
            # A straight stored motion warped onto a target is the straight motion to it: such warps duplicate the
            # direct option where it is offered. Straight: a stored straight chart motion (source "direct"), which
            # warps onto the straight chart line to the target (to float precision; only its waypoints' spacing
            # differs), or on a linear chart any stored motion with no corner (a joint-space line is a chart line).
            # Up to eight copies of a pick's direct motion were checked one after another when it was blocked (FANUC
            # picks of 20 ms in five rounds of checks).
            self._approach_straight, self._retract_straight = (
                (grid.source[ok, k] == SOURCE.index("direct"))
                | (bool(self.chart.linear) & (path_corners(P[ok], n[ok], STRAIGHT) == 0))
                for k, (P, n) in enumerate(((grid.approach, grid.approach_len), (grid.retract, grid.retract_len))))
        else:
            self._approach_s = self._retract_s = np.zeros(0)
            self._approach_straight = self._retract_straight = np.zeros(0, bool)
        sym = int(robot.grasp_symmetry)
        self._variants = 4 if sym == 0 else max(1, sym)  # any yaw (suction): four yaws a quarter turn apart
        self._sampling = sampling(robot, params.check)
        self._exact = None  # `jaxplan.pick.exact.ExactFallback`, made on first need
        self._margin = resolve_margin(robot, params.check)  # [m], the clearance every returned state keeps
        self._pad = self._margin + 1e-3
        self._named: dict[str, np.ndarray] = {}

    # -- scene -------------------------------------------------------------------------------------

    @property
    def scene(self) -> Scene:
        """The live scene as it was set."""
        return self.live.source

    def set_scene(self, scene: Scene) -> None:
        """Replace the whole live scene (any size up to `capacity`: nothing recompiles). It replaces the scene given
        to the constructor too: keep the fixed environment in it (``planner.fixed.merge(obstacles)``)."""
        if not isinstance(scene, Scene):
            raise InvalidInput(f"set_scene takes a jaxplan.Scene (Scene.build(...)), got {type(scene).__name__}")
        self.live = LiveScene(scene, self.capacity, "live scene")

    def set_point_cloud(self, points: np.ndarray, voxel: float = 0.05, base: Scene | None = None) -> Scene:
        """Live scene = ``base`` primitives (default: the fixed environment given to the constructor) + the
        voxelised point cloud as spheres (coarser voxels until it fits the sphere capacity)."""
        base = base if base is not None else self.fixed
        room = self.capacity["sphere"] - base.counts()["sphere"]
        spheres = voxel_spheres(points, voxel)
        while len(spheres) > room and room > 0:
            voxel *= 1.25
            spheres = voxel_spheres(points, voxel)
        self.set_scene(base.merge(Scene.build(spheres=spheres)) if spheres else base)
        return self.scene

    # -- compiled pieces ---------------------------------------------------------------------------

    def _ik(self, T: np.ndarray, q_ref: np.ndarray):
        """`_branches_core` of rows ``T (R, 4, 4)``, ``q_ref (R, dof)``, padded to a compiled size."""
        R = len(T)
        n = _rows(R)
        Tp = np.empty((n, 4, 4), np.float32)
        Qp = np.empty((n, self.robot.dof), np.float32)
        Tp[:R], Tp[R:] = T, T[-1]
        Qp[:R], Qp[R:] = q_ref, q_ref[-1]
        out = np.asarray(_branches_packed(self.robot, self.chart, Tp, Qp))[:R].astype(np.float64)
        dof = self.robot.dof
        K = (out.shape[1] - 1 - dof) // (dof + 1)
        qa, inside = out[:, : K * dof].reshape(R, K, dof), out[:, K * dof: K * dof + K] > 0.5
        return qa, inside, out[:, K * dof + K: -1], out[:, -1] > 0.5

    def _check(self, paths: list[np.ndarray], attached: bool = False) -> np.ndarray:
        """Dense check of joint paths against the live scene (near obstacles only, fixed shapes): ``(C,)``."""
        if not paths:
            return np.zeros(0, bool)
        P, L = pad_paths(paths, self.robot.dof)
        return paths_valid(self.robot, self.live.full, P, L, self.params.check,
                           attached=self._obj if attached else None, near=self._near)

    def _check_ranked(self, paths: list[np.ndarray], attached: bool, ranked) -> tuple[np.ndarray, np.ndarray]:
        """`_check` of the options of picks, ``ranked = (pick, rank)`` per path: ``(valid, decided)``
        (`ranked_paths_valid`)."""
        if not paths:
            return np.zeros(0, bool), np.zeros(0, bool)
        P, L = pad_paths(paths, self.robot.dof)
        return ranked_paths_valid(self.robot, self.live.full, P, L, ranked, self.params.check,
                                  attached=self._obj if attached else None, near=self._near)

    def _states(self, q: np.ndarray, attached: bool = False) -> np.ndarray:
        return states_valid(self.robot, self.live.full, q, self.params.check,
                            attached=self._obj if attached else None, near=self._near)

    def _lines(self, a: np.ndarray, b: np.ndarray) -> list[np.ndarray]:
        """Straight chart motions ``a[i] → b[i]`` (joint waypoints), all in one call."""
        return realize_lines(self.robot, self.chart, a, b, math.radians(self.params.check.resolution_deg))

    def _variant_poses(self, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The grasp-equivalent poses of ``T (N, 4, 4)`` (turned about the tool axis by the gripper's
        symmetry): ``(N, V, 4, 4)`` and their yaws ``(N, V)``."""
        V = self._variants
        off = 2 * np.pi * np.arange(V) / V
        c, s = np.cos(off), np.sin(off)
        Rz = np.zeros((V, 4, 4))
        Rz[:, 0, 0], Rz[:, 0, 1], Rz[:, 1, 0], Rz[:, 1, 1] = c, -s, s, c
        Rz[:, 2, 2] = Rz[:, 3, 3] = 1.0
        TV = np.einsum("nij,vjk->nvik", T, Rz)
        yaw = np.arctan2(TV[..., 1, 0], TV[..., 0, 0])
        return TV, yaw

    def target_config(self, T: np.ndarray, q_ref: np.ndarray) -> np.ndarray | None:
        """The IK branch of tool pose ``T (4, 4)`` on the chart, within the restrictions, nearest ``q_ref`` (a pose
        within the tilt tolerance taken gripper-down, as `plan_approach` takes it)."""
        T = self._targets(_one_pose(T))
        q_ref = np.asarray(q_ref, np.float64)
        if q_ref.shape != (self.robot.dof,) or not np.all(np.isfinite(q_ref)):
            raise InvalidInput(f"q_ref must be {self.robot.dof} finite numbers, got {q_ref!r}")
        _, _, best, found = self._ik(T, q_ref[None])
        return best[0] if bool(found[0]) else None

    def goal_configs(self, T: np.ndarray, attached: bool = False, clear: bool = True) -> np.ndarray:
        """Every configuration that grasps at tool pose ``T (4, 4)``: all IK branches of all its symmetric yaws
        on the chart, inside the restrictions (and, if ``clear``, clear of the live scene): ``(G, dof)``."""
        Q, ok = self._goal_sets(self._targets(_one_pose(T)), attached)[0]
        return Q[ok] if clear else Q

    def _goal_sets(self, T: np.ndarray, attached: bool = False) -> list[tuple[np.ndarray, np.ndarray]]:
        """`goal_configs` of poses ``T (K, 4, 4)`` in one IK call and one check: per pose ``(branches (G, dof),
        clear (G,))``."""
        K, V = len(T), self._variants
        TV, _ = self._variant_poses(T)
        ref = np.repeat(np.asarray(self.robot.q_initial, np.float64)[None], K * V, 0)
        qa, inside, _, _ = self._ik(TV.reshape(-1, 4, 4), ref)
        qa, inside = qa.reshape(K, -1, self.robot.dof), inside.reshape(K, -1)
        sets = [np.unique(np.round(qa[k][inside[k]], 6), axis=0) for k in range(K)]
        flat = np.concatenate(sets) if sets else np.zeros((0, self.robot.dof))
        ok = self._states(flat, attached) if len(flat) else np.zeros(0, bool)
        return list(zip(sets, np.split(ok, np.cumsum([len(q) for q in sets])[:-1])))

    # -- warm-up -----------------------------------------------------------------------------------

    def warm_up(self, max_batch: int = 256) -> float:
        """Compile everything a query can call, for every padded size up to a batch of ``max_batch`` picks
        (IK rows, dense checks near and against the whole capacity, with and without the attached object,
        chart maps, OMPL's checks), so that no later query compiles; returns the seconds spent."""
        t = time.perf_counter()
        robot = self.robot
        q = np.asarray(robot.q_initial, np.float64)
        T = np.asarray(tool_pose(robot, q[None]), np.float64)
        n = 16
        while n <= _rows(max_batch * (self._variants + self.params.candidates)):
            self._ik(np.repeat(T, n, 0), np.repeat(q[None], n, 0))
            n *= 4
        args = (self.robot, self.live.full)
        for g in NEAR_GROUPS:  # the dense check's group counts near obstacles (`states_valid`)
            n = g * GROUP
            qs = np.repeat(q[None], n, 0)
            for att in (None, self._obj):
                for tier in self._near:  # each tier (an empty scene would only reach the first)
                    states_valid(*args, qs, self.params.check, attached=att, near=(tier,))
                if g == 1:  # the whole scene, for a group of states with more obstacles near than a tier holds
                    states_valid(*args, qs, self.params.check, attached=att)
        for n in FULL_SIZES:  # limits and tilt of the samples a coarse sample's swept check covers (`paths_valid`)
            poses_valid(robot, np.repeat(q[None], n, 0), self.params.check)
            self_clear(robot, np.repeat(q[None], n, 0))  # the mesh-exact fallback's self-collision test
        n = 64
        while n <= 16384:  # chart maps (realized paths, OMPL's states and edges)
            qs = np.repeat(q[None], n, 0)
            chart_to_joints(robot, self.chart, chart_from_joints(robot, self.chart, qs))
            n *= 4
        # Time parameterization: its passes are compiled per padded interval count, 64 … 8,192 (a path of one
        # edge is timed in closed form; two edges have at least 2 × `TIMING` min_pieces intervals), for one path
        # and for a batch's chunk of paths (`parameterize_many`).
        d = np.ones(robot.dof) / math.sqrt(robot.dof)
        e = d.copy()
        e[0] = -e[0]
        for k in range(6, 14):
            leg = 0.999 * TIMING["max_step"] * 2 ** (k - 1)  # 2^(k-1) intervals per edge (not one more)
            W = np.stack([q, q + leg * d, q + leg * (d + e)])
            parameterize(W, self._vmax, self._amax, robot.joint_names, **TIMING)  # one path: its passes alone
            parameterize_many([W] * 3, self._vmax, self._amax, robot.joint_names, **TIMING)  # a batch's passes
        if len(self._ok):
            c = int(self._ok[0])
            res = self.plan_approach(np.asarray(self.grid.poses[c], np.float64))
            if res.success:
                self.plan_retract(res.path[-1])
        return time.perf_counter() - t

    # -- queries -----------------------------------------------------------------------------------

    def _targets(self, targets) -> np.ndarray:
        T = check_pose_array(targets)
        T = T.reshape(-1, 4, 4) if T.shape[-2:] == (4, 4) else T
        if T.ndim != 3 or T.shape[1:] != (4, 4) or len(T) == 0:
            raise InvalidInput(f"targets must be (4, 4) or (N, 4, 4) tool poses, got shape {np.shape(targets)}")
        tilt = np.degrees(np.arccos(np.clip(-T[:, 2, 2], -1.0, 1.0)))
        bad = np.nonzero(tilt > self.params.check.tilt_tol_deg)[0]
        if len(bad):
            raise InvalidInput(f"target pose #{int(bad[0])} is not gripper-down: tool z is {tilt[bad[0]]:.2f}° from "
                               f"world −z (tolerance {self.params.check.tilt_tol_deg}°)")
        # A target within the tolerance (a camera's estimate) is planned for the gripper-down pose at its position
        # and yaw (tool x projected on the horizontal): the tool-vertical chart holds exactly vertical poses only.
        return gripper_down(T[:, :3, 3], np.arctan2(T[:, 1, 0], T[:, 0, 0]))

    def _config(self, q, name: str, default) -> np.ndarray:
        q = np.asarray(default if q is None else q, np.float64)
        if q.shape != (self.robot.dof,) or not np.all(np.isfinite(q)):
            raise InvalidInput(f"{name} must be {self.robot.dof} finite numbers, got {q!r}")
        bad = limit_violation(self.robot, q, 1e-6)
        if bad is not None and bad[0] == "joint":
            _, j, v, lo, hi = bad
            raise InvalidInput(f"{name}: joint {self.robot.joint_names[j]!r} = {v:.6g} rad is outside its limits "
                               f"[{lo:.6g}, {hi:.6g}]")
        if bad is not None:  # (the FANUC's J2/J3: robot.toml limits.coupled)
            _, k, v, lo, hi = bad
            A = np.asarray(self.robot.coupled_A, np.float64)
            terms = " + ".join(f"{A[k, j]:g}·{self.robot.joint_names[j]}" for j in np.nonzero(A[k])[0])
            raise InvalidInput(f"{name}: {terms} = {v:.6g} rad is outside the coupled limit #{k} [{lo:.6g}, "
                               f"{hi:.6g}] (robot.toml limits.coupled)")
        return q

    def _stored_first_hit(self, rows: np.ndarray, kind: int) -> np.ndarray:
        """The first piece of each stored motion of ok-cell rows ``rows`` whose swept AABB may meet an obstacle
        (`SEGMENTS` when none: the motion is clear without a narrow check)."""
        cells = self._ok[rows]
        hit = self.live.may_hit(self.grid.aabb[cells, kind], self._pad)  # guard: broad phase
        S = hit.shape[1]
        return np.where(hit.any(1), np.argmax(hit, 1), S)

    def _warped(self, rows: np.ndarray, q_new: np.ndarray, approach: bool, in_joints: bool = False):
        """The stored approaches (retracts) of ok-cell rows ``rows (R,)`` warped to end (start) at ``q_new (R, dof)``:
        ``(paths (R, T, dof), lengths (R,), predicted durations (R,), ok (R,))``; ``in_joints``: the joint-space
        estimate of the warp (`warp`), for ranking."""
        cells = self._ok[rows]
        paths, lens = (self.grid.approach, self.grid.approach_len) if approach else (self.grid.retract, self.grid.retract_len)
        L = lens[cells].astype(np.int64)
        T = int(L.max(initial=1))  # (the grid pads every motion to its longest: FANUC 224 waypoints, a median 138)
        W, ok = warp(self.robot, self.chart, paths[cells, :T], L, q_new, approach, self._vmax, in_joints)
        return W, L, path_durations(W, L, self._vmax, self._amax), ok

    def _warp_options(self, rows: np.ndarray, q_new: np.ndarray, approach: bool, q_target: np.ndarray,
                      variants: np.ndarray | None = None) -> list[_Option]:
        """One ``warp`` option per ok-cell row ``rows (R,)``, to ``q_new (R, dof)`` (grasp variants ``variants (R,)``),
        with its predicted time. On a non-linear chart that is the joint-space estimate of the warp: the chart maps
        of a pick's eight warps (~1 ms on the FANUC) are left to the one or two that come up for their check
        (`_realize_warps`)."""
        W, L, pw, _ = self._warped(rows, q_new, approach, in_joints=True)  # (the exact warp on a linear chart)
        return [_Option(float(pw[k]), "warp", q_target[k], int(r), 0 if variants is None else int(variants[k]),
                        q_warp=q_new[k], approach=approach, stored=W[k, : L[k]] if self.chart.linear else None)
                for k, r in enumerate(rows)]

    def _realize_warps(self, options: list[_Option]) -> None:
        """The warped motions among ``options`` as the paths to check: those not yet mapped through the chart mapped
        now (one call per direction); a warp the chart cannot map (or whose end misses) is marked checked and
        failed."""
        for approach in (True, False):
            todo = [o for o in options if o.kind == "warp" and o.stored is None and o.approach == approach]
            if not todo:
                continue
            W, L, pw, ok = self._warped(np.array([o.cell for o in todo]), np.array([o.q_warp for o in todo]), approach)
            for k, o in enumerate(todo):
                o.stored, o.predicted = W[k, : L[k]], float(pw[k])
                if not ok[k]:
                    o.checked, o.passed = True, [False]
        for o in options:
            if o.kind == "warp":
                o.check = [o.stored]  # guard: warped approach and retract check

    def _retime(self, options: list[_Option], stored_s: np.ndarray) -> None:
        """Predicted durations of straight-line options from their realized lines: on a non-linear chart a straight
        chart motion is a curve in joint space, longer than its chord (which ranked them first)."""
        lines = [o.line for o in options] + [o.first for o in options if o.kind == "lift"]
        if not lines:
            return
        t = polyline_durations(lines, self._vmax, self._amax)
        firsts = iter(t[len(options):])
        for o, t_line in zip(options, t[: len(options)]):
            o.predicted = float(t_line) + (float(next(firsts)) if o.kind == "lift" else 0.0) + (
                float(stored_s[o.cell]) if o.kind == "grid" else 0.0)

    def _serve(self, options: list[list[_Option]], attached: bool) -> list[_Option | None]:
        """The quickest option of every pick that passes the dense check (options ranked by predicted time). Per
        round every unserved pick's next unchecked options are checked, and with them, if none is one, the next
        stored + short option (cheap: a short line, its stored motion only where the broad phase may hit), so a
        failed first choice rarely costs another round; all picks' paths in one call. The number of options
        taken doubles every round (1, 2, 4, …): a pick whose first choices all fail (clutter around the target)
        costs a few rounds, not one per option, and checks at most twice the options it needed. At the second
        round the target configurations of every option still open are checked, as states, in one call
        (`_end_states`): an option that ends in collision fails without its paths checked (`_fail_at_end`), so a
        pick whose every target collides ends there. A pick takes its first option in rank order once every
        option before it has been checked and failed; options ranked below one that has passed are not checked."""
        chosen: list[_Option | None] = [None] * len(options)
        pending = [i for i in range(len(options)) if options[i]]
        width = 1

        def open_(i: int) -> tuple[list[_Option], bool]:
            """Pick ``i``'s unchecked options ranked above its best one that has passed (all, if none has), and
            whether one has."""
            best = next((k for k, o in enumerate(options[i]) if o.checked and all(o.passed)), None)
            return [o for o in options[i][:best] if not o.checked], best is not None

        opened = {i: open_(i) for i in pending}  # (each round's, from the checks of the rounds before)
        while pending:
            if width == 2:  # the second round: its picks' first choices failed, often at the target itself
                fresh = [o for i in pending for o in opened[i][0]]
                self._end_states(fresh, attached)
                for o in fresh:
                    if o.end_blocked:
                        _fail_at_end(o)
                opened = {i: ([o for o in todo if not o.checked], passed) for i, (todo, passed) in opened.items()}
            batch = []
            for i in pending:
                todo, passed = opened[i]
                take = todo[:width]
                if not passed and all(o.kind != "grid" for o in take):
                    take += [o for o in todo[width:] if o.kind == "grid"][:1]
                batch += [(i, o, r) for r, o in enumerate(take)]  # (``take`` is in rank order)
            self._realize_warps([o for _, o, _ in batch])
            batch = [b for b in batch if not b[1].checked]  # (a warp the chart could not map has failed)
            width *= 2
            paths = [p for _, o, _ in batch for p in o.check]
            n = [len(o.check) for _, o, _ in batch]
            ranked = np.repeat([i for i, _, _ in batch], n), np.repeat([r for _, _, r in batch], n)
            ok, decided = self._check_ranked(paths, attached, ranked)  # guard: stored-path re-check, short and direct motion checks
            k = 0
            for _, o, _ in batch:  # (an option ranked below a clear one of its pick is left open: it is not needed)
                if decided[k: k + len(o.check)].all():
                    o.passed, o.checked = [bool(v) for v in ok[k: k + len(o.check)]], True
                k += len(o.check)
            for i in pending:
                for o in options[i]:
                    if not o.checked:  # a later round
                        break
                    if all(o.passed):
                        chosen[i] = o
                        break
            opened = {i: open_(i) for i in pending if chosen[i] is None}
            pending = [i for i, (todo, _) in opened.items() if todo]
        return chosen

    def _end_states(self, options: list[_Option], attached: bool) -> None:
        """Mark the options whose ``q_target`` is invalid (`_Option.end_blocked`): one check of their distinct end
        states instead of their whole paths (in clutter around a target most of a pick's options end there)."""
        if not options:
            return
        Q = np.array([o.q_target for o in options])
        uq, inv = np.unique(Q, axis=0, return_inverse=True)
        ok = self._states(uq, attached)[np.ravel(inv)]
        for o, good in zip(options, ok):
            o.end_blocked = not good

    def plan_approach(self, target_pose: np.ndarray, current_q: np.ndarray | None = None) -> PickResult:
        """Motion from ``current_q`` (default: the initial configuration) to the gripper-down
        ``target_pose (4, 4)`` (a TCP pose): the quickest clear option, a repair, or a full online plan."""
        return self.plan_approaches(_one_pose(target_pose), current_q)[0]

    def plan_approaches(self, targets: np.ndarray, current_q: np.ndarray | None = None) -> list[PickResult]:
        """`plan_approach` for many targets ``(N, 4, 4)`` against the same scene, in a few batched calls."""
        t0 = time.perf_counter()
        T = self._targets(targets)
        q_init = np.asarray(self.robot.q_initial, np.float64)
        q_cur = self._config(current_q, "current_q", q_init)
        at_start = np.abs(q_cur - q_init).max() < 1e-3
        if not at_start:  # every motion is planned on the tool-vertical chart: the start must be on it
            q_on, on = align_to_chart(self.robot, self.chart, q_cur[None])
            if not bool(np.asarray(on)[0]):
                return [PickResult(False, None, [], None, "failed", "current configuration is not on the grid's "
                                   "tool-vertical chart (the tool is not vertical, or the wrist is on another branch)",
                                   -1, {"total_s": time.perf_counter() - t0}) for _ in range(len(T))]
            q_cur = np.asarray(q_on, np.float64)[0]
        N, V, dof = len(T), self._variants, self.robot.dof
        TV, yawv = self._variant_poses(T)
        # IK rows: every symmetric variant from the current configuration (direct), and per candidate cell the
        # variant nearest the cell's yaw from the cell's configuration (so the wrist turns the least).
        rows_T, rows_ref = [TV.reshape(-1, 4, 4)], [np.repeat(q_cur[None], N * V, 0)]
        if at_start and len(self._ok):
            qid, idx, dist = self._index.near(T[:, :3, 3])
            rank = np.arange(len(qid)) - np.searchsorted(qid, qid)  # 0 = nearest within its query
            keep = rank < self.params.candidates
            qid, idx, dist = qid[keep], idx[keep], dist[keep]
            var = np.argmin(np.abs(_wrap(yawv[qid] - self._yaw[idx][:, None])), 1)
            rows_T.append(TV[qid, var])
            rows_ref.append(self._qc[idx])
        else:
            qid = idx = var = dist = np.zeros(0, np.int64)
        t = time.perf_counter()
        _, _, q_t, found = self._ik(np.concatenate(rows_T), np.concatenate(rows_ref))
        qd, fd = q_t[: N * V].reshape(N, V, dof), found[: N * V].reshape(N, V)
        qg, fg = q_t[N * V:], found[N * V:]
        # The lift points above the direct targets (the grid's lift height), on the same branch as the target. (One
        # program for both IK calls saves ~0.1 ms per query but costs a FANUC process ~0.3 s more to start.)
        lifted = TV.copy()
        lifted[..., 2, 3] += self.gparams.lift
        _, _, ql, fl = self._ik(lifted.reshape(-1, 4, 4), qd.reshape(-1, dof))
        ql, fl = ql.reshape(N, V, dof), fl.reshape(N, V) & fd
        t_ik = time.perf_counter() - t
        first_hit = self._stored_first_hit(idx, 0) if len(idx) else np.zeros(0, np.int64)
        options: list[list[_Option]] = [[] for _ in range(N)]
        # Every straight motion's predicted time in one call: start → target, start → lift, lift → target, cell → target.
        t_lines = line_durations(np.concatenate([(qd - q_cur).reshape(-1, dof), (ql - q_cur).reshape(-1, dof),
                                                 (qd - ql).reshape(-1, dof), qg - self._qc[idx]]), self._vmax, self._amax)
        t_direct, t_up, t_down = (t_lines[k * N * V: (k + 1) * N * V].reshape(N, V) for k in range(3))
        if self.params.shortcut:
            for i, v in zip(*np.nonzero(fd)):
                options[i].append(_Option(float(t_direct[i, v]), "direct", qd[i, v], -1, int(v)))
            pred = t_up + t_down
            for i, v in zip(*np.nonzero(fl)):
                options[i].append(_Option(float(pred[i, v]), "lift", qd[i, v], -1, int(v), via=ql[i, v]))
        if len(idx):
            pred = self._approach_s[idx] + t_lines[3 * N * V:]
            for r in np.nonzero(fg)[0]:
                options[qid[r]].append(_Option(float(pred[r]), "grid", qg[r], int(idx[r]), int(var[r])))
            if self.params.warp:
                rows = np.nonzero(fg)[0]
                if self.params.shortcut:  # the direct option of the same configuration covers these
                    same = ((np.abs(qd[qid[rows]] - qg[rows][:, None]).max(-1) < 1e-6) & fd[qid[rows]]).any(-1)
                    rows = rows[~(same & self._approach_straight[idx[rows]])]
                for o, i in zip(self._warp_options(idx[rows], qg[rows], True, qg[rows], var[rows]), qid[rows]):
                    options[i].append(o)
        for o in options:
            o.sort(key=_rank)
        # The paths each option needs checked: straight lines in one call; a stored motion only if its broad
        # phase may hit; a warped motion always (it is new).
        flat = [o for opts in options for o in opts if o.kind != "warp"]
        starts = np.array([q_cur if o.kind == "direct" else o.via if o.kind == "lift" else self._qc[o.cell]
                           for o in flat]).reshape(-1, dof)
        lifts = [o for o in flat if o.kind == "lift"]
        lines = self._lines(np.concatenate([starts, np.repeat(q_cur[None], len(lifts), 0)]),  # one call for both
                            np.array([o.q_target for o in flat] + [o.via for o in lifts]).reshape(-1, dof))
        lines, up = lines[: len(flat)], lines[len(flat):]
        for o, line in zip(lifts, up):
            o.first = line
        hit_of = {int(c): int(h) for c, h in zip(idx, first_hit)}
        for o, line in zip(flat, lines):
            o.line = line
            o.check = [line] if o.kind != "lift" else [o.first, line]
            if o.kind == "grid":
                c = int(self._ok[o.cell])
                o.stored = self.grid.approach[c, : self.grid.approach_len[c]].astype(np.float64)
                o.first_hit = hit_of[o.cell]
                if o.first_hit < self.grid.aabb.shape[2]:
                    o.check = [o.stored, line]
        if not self.chart.linear:
            self._retime(flat, self._approach_s)
            for opts in options:
                opts.sort(key=_rank)
        t = time.perf_counter()
        chosen = self._serve(options, attached=False)
        t_check = time.perf_counter() - t
        out: list[PickResult | None] = [None] * N
        jobs, served = [], []
        unserved = [i for i in range(N) if chosen[i] is None]
        goal_sets = dict(zip(unserved, self._goal_sets(T[unserved]))) if unserved else {}
        # Targets whose every IK branch collides with the spheres go to the mesh-exact planner: their branches on
        # the meshes in one call for all of them (most fail here, in clutter at the target).
        hopeless = [i for i in unserved if len(goal_sets[i][0]) and not goal_sets[i][1].any()]
        on_meshes = {}
        if hopeless and self.params.exact is not None:
            sets = self._exact_fallback().clear_sets([goal_sets[i][0] for i in hopeless], self.live.full)
            on_meshes = dict(zip(hopeless, sets))
        for i in range(N):
            timings = {"ik_s": t_ik, "check_s": t_check}
            o = chosen[i]
            if o is not None:
                if o.kind == "direct":
                    job = ([(o.line, "online")], "direct", "straight chart motion from the start is the quickest and "
                           "clear", -1, timings, o.predicted)
                elif o.kind == "lift":
                    job = ([(o.first, "online"), (o.line, "online")], "direct",
                           f"straight chart motions via the point {self.gparams.lift * 100:.0f} cm above the target "
                           "are the quickest and clear", -1, timings, o.predicted)
                else:
                    c = int(self._ok[o.cell])
                    d = float(np.linalg.norm(self.grid.poses[c, :3, 3] - T[i, :3, 3]))
                    if o.kind == "warp":
                        job = ([(o.stored, "warped")], "grid", f"cell {c}'s stored approach warped onto the target "
                               f"({d * 100:.1f} cm away)", c, timings, o.predicted)
                    else:
                        job = ([(o.stored, "stored"), (o.line, "online")], "grid", f"cell {c} ({d * 100:.1f} cm away)",
                               c, timings, o.predicted)
                jobs.append(job)
                served.append(i)
            else:
                out[i] = self._fallback(q_cur, options[i], at_start, timings, t0, goal_sets[i], on_meshes.get(i))
        for i, res in zip(served, self._finish_many(jobs, t0)):
            out[i] = res
        return out

    def _why(self, options: list[_Option], at_start: bool) -> str:
        grid = [o for o in options if o.kind == "grid"]
        if not at_start:
            return "current configuration is not the grid's initial configuration"
        if not grid:
            return f"no ok cell within {self.params.radius * 100:.0f} cm with an IK solution on the chart"
        ends = sum(1 for o in grid if o.end_blocked)
        blocked = sum(1 for o in grid if not o.end_blocked and len(o.passed) == 2 and o.passed[0] is False)
        return (f"{len(grid)} stored approaches within {self.params.radius * 100:.0f} cm: {ends} end in collision at "
                f"the target, {blocked} collide, the others' short motions are blocked")

    def _repairable(self, options: list[_Option]) -> list[_Option]:
        """The stored + short options (rank order) whose stored approach collides at or after the repair prefix
        (`PickParams.repair_prefix`): the stored approaches of options that ended in collision checked now, in one
        call (`_fail_at_end` left them open)."""
        S = self.grid.aabb.shape[2]
        grid = [o for o in options if o.kind == "grid" and len(o.passed) == 2 and o.passed[0] is not True
                and o.first_hit / S >= self.params.repair_prefix]
        open_ = [o for o in grid if o.passed[0] is None]
        for o, ok in zip(open_, self._check([o.stored for o in open_])):  # (a repair re-checks what it keeps)
            o.passed[0] = bool(ok)
        return [o for o in grid if not o.passed[0]]

    def _fallback(self, q_cur, options, at_start, timings, t0, goal_set, on_meshes=None) -> PickResult:
        """Repair of a stored approach blocked near its end (plan from its last clear state), else a full plan;
        both to every valid IK branch of the target's symmetric poses (``goal_set``: `_goal_sets` of the target;
        ``on_meshes``: which branches clear the real meshes, when known)."""
        reason = self._why(options, at_start)
        t = time.perf_counter()
        branches, clear = goal_set
        goals = branches[clear]
        if len(goals) == 0:
            why = ("target unreachable: no IK branch on the chart within the restrictions" if len(branches) == 0 else
                   f"all {len(branches)} IK branches of the target collide or come within the "
                   f"{self._margin * 1e3:.0f} mm clearance margin")
            if len(branches):
                res = self._exact_plan(q_cur, branches, False, f"{reason}; {why} with the spheres", timings, t0,
                                       on_meshes)
                if res is not None:
                    return res
            timings["total_s"] = time.perf_counter() - t0
            return PickResult(False, None, [], None, "failed", f"{reason}; {why}", -1, timings)
        for o in self._repairable(options)[:2]:
            samples, _ = densify_batch(o.stored[None], np.array([len(o.stored)]), *self._sampling)
            ok = self._states(samples)
            bad = int(np.argmin(ok)) if not ok.all() else len(ok)
            if bad / len(ok) < self.params.repair_prefix:
                continue
            start = max(0, int(bad * 0.8) - 1)
            path = self._ompl(samples[start], goals, False, self.params.repair)
            if path is not None:
                timings["repair_s"] = time.perf_counter() - t
                c = int(self._ok[o.cell])
                return self._finish([(samples[: start + 1], "stored"), (path, "online")], "repair",
                                    reason + f"; cell {c}'s approach repaired from {100 * start / len(ok):.0f} % of it",
                                    c, timings, t0)
        path = self._ompl(q_cur, goals, False, self.params.full)
        timings["full_plan_s"] = time.perf_counter() - t
        if path is None:
            why = f"{reason}; full plan to {len(goals)} goal configurations failed"
            res = self._exact_plan(q_cur, branches, False, why + " with the spheres", timings, t0)
            if res is not None:
                return res
            timings["total_s"] = time.perf_counter() - t0
            return PickResult(False, None, [], None, "failed", why, -1, timings)
        return self._finish([(path, "online")], "full_plan", reason, -1, timings, t0)

    def _exact_fallback(self):
        """The mesh-exact planner (`jaxplan.pick.exact.ExactFallback`), made on first need (it reads the meshes)."""
        if self._exact is None:
            from jaxplan.exact import object_geometry
            from jaxplan.pick.exact import ExactFallback

            self._exact = ExactFallback(self.robot, self.chart, self.params.check, object_geometry(self.gparams.geometry),
                                        vouch=self._vouch)
        return self._exact

    def _vouch(self, q: np.ndarray, scene, attached: bool) -> np.ndarray:
        """The mesh-exact fallback's shortcut (`ExactFallback`): this planner's own state check, for the live scene
        only (its compiled shapes); a state it passes is clear on the meshes."""
        return self._states(q, attached) if scene is self.live.full else np.zeros(len(q), bool)

    def _exact_plan(self, q_from, goals, attached: bool, reason: str, timings, t0,
                    goals_clear: np.ndarray | None = None) -> PickResult | None:
        """The last fallback (`jaxplan.pick.exact`): plan and check on the real meshes (``goals_clear``: the goals'
        verdict on the meshes, when known)."""
        if self.params.exact is None:
            return None
        t = time.perf_counter()
        config = self.params.exact
        if config.seed is None:  # the same answer for the same query, as the other planners (`PickParams.seed`)
            config = dataclasses.replace(config, seed=self.params.seed)
        path = self._exact_fallback().plan(q_from, goals, self.live.full, attached, config, goals_clear)
        timings["exact_plan_s"] = time.perf_counter() - t
        if path is None:
            return None
        return self._finish([(path, "online")], "exact_plan", reason + "; planned and checked on the real meshes",
                            -1, timings, t0, attached=attached, exact=True)

    def _ompl(self, q_from, goals, attached: bool, planner: PlannerConfig) -> np.ndarray | None:
        att = self._obj if attached else None
        path, _ = plan_motion(self.robot, self.live.full, self.params.check, planner, self.chart,
                              np.asarray(q_from, np.float32), np.asarray(goals, np.float32), None, att, None,
                              self.params.seed, near=self._near)
        return None if path is None else np.asarray(path, np.float64)  # densely re-checked by plan_motion

    def _finish(self, pieces, mode, reason, cell, timings, t0, predicted=math.nan, attached=False,
                exact=False) -> PickResult:
        return self._finish_many([(pieces, mode, reason, cell, timings, predicted)], t0, attached, exact)[0]

    def _finish_many(self, jobs: list[tuple], t0: float, attached: bool = False, exact: bool = False) -> list[PickResult]:
        """The results of picks ``jobs`` ``[(pieces, mode, reason, cell, timings, predicted), ...]``: each path's
        corners blended where its blend windows pass the re-check (all picks' windows in one call; an exact
        plan's corners stay: no sphere re-check), then every path timed in one run (`parameterize_many`). In a
        batch, each pick's blend and timing phases are the batch's."""
        cat = [concatenate_paths(job[0]) for job in jobs]
        t = time.perf_counter()
        tried = [self.params.blend > 0 and len(path) > 2 and not exact for path, _ in cat]
        blends: list = [None] * len(cat)
        blended = [i for i in range(len(cat)) if tried[i]]
        for i, corner in zip(blended, blendable([cat[i][0] for i in blended])):  # (no corner: nothing to round)
            if corner:
                blends[i] = blend(cat[i][0], self.params.blend, cat[i][1])
        windows = [[b.path[i : j + 1] for i, j in b.windows] if b is not None else [] for b in blends]
        flat = [w for ws in windows for w in ws]
        ok = self._check(flat, attached) if flat else np.ones(0, bool)  # guard: blend re-check
        k = 0
        for n, (b, ws) in enumerate(zip(blends, windows)):
            if ws and ok[k : k + len(ws)].all():
                cat[n] = (b.path, b.segments)  # the rest of the blended path lies on the checked one
            k += len(ws)
        t_blend = time.perf_counter() - t
        t = time.perf_counter()
        trajs = parameterize_many([path for path, _ in cat], self._vmax, self._amax, self.robot.joint_names,
                                  [sg for _, sg in cat], **TIMING)
        t_time = time.perf_counter() - t
        out = []
        for (_, mode, reason, cell, timings, predicted), (path, segments), traj, on in zip(jobs, cat, trajs, tried):
            if on:
                timings["blend_s"] = t_blend
            timings["time_parameterization_s"] = t_time
            timings["total_s"] = time.perf_counter() - t0
            out.append(PickResult(True, path, segments, traj, mode, reason, cell, timings, predicted_s=predicted))
        return out

    def plan_retract(self, grasp_q: np.ndarray) -> PickResult:
        """Motion from the grasp configuration to the final configuration with the object attached: the
        quickest clear option of a straight chart motion and (short motion + a nearby cell's stored retract),
        else a full plan."""
        t0 = time.perf_counter()
        q_g = self._config(grasp_q, "grasp_q", None if grasp_q is None else grasp_q)
        q_on, on = align_to_chart(self.robot, self.chart, q_g[None])
        if not bool(np.asarray(on)[0]):
            return PickResult(False, None, [], None, "failed", "grasp configuration is not on the grid's "
                              "tool-vertical chart", -1, {"total_s": time.perf_counter() - t0})
        q_g = np.asarray(q_on, np.float64)[0]
        q_f = np.asarray(self.robot.q_final, np.float64)
        T = np.asarray(tool_pose(self.robot, q_g[None]), np.float64)[0]
        options = []
        if self.params.shortcut:
            options.append(_Option(float(line_durations(q_f - q_g, self._vmax, self._amax)), "direct", q_f))
            up = T.copy()
            up[2, 3] += self.gparams.lift
            _, _, ql, fl = self._ik(up[None], q_g[None])
            if fl[0]:
                p = line_durations(ql[0] - q_g, self._vmax, self._amax) + line_durations(q_f - ql[0], self._vmax, self._amax)
                options.append(_Option(float(p), "lift", q_f, via=ql[0]))
        _, idx, _ = self._index.near(T[:3, 3][None])
        idx = idx[: self.params.candidates]
        if len(idx):
            pred = line_durations(self._qc[idx] - q_g, self._vmax, self._amax) + self._retract_s[idx]
            hit = self._stored_first_hit(idx, 1)
            for r, p, h in zip(idx, pred, hit):
                o = _Option(float(p), "grid", self._qc[r], int(r))
                o.first_hit = int(h)
                options.append(o)
            if self.params.warp:
                if self.params.shortcut:  # the straight motion to the final configuration covers these
                    idx = idx[~self._retract_straight[idx]]
                options += self._warp_options(idx, np.repeat(q_g[None], len(idx), 0), False,
                                              np.repeat(q_f[None], len(idx), 0))
        options.sort(key=_rank)
        dof = self.robot.dof
        lined = [o for o in options if o.kind != "warp"]
        starts = np.array([o.via if o.kind == "lift" else q_g for o in lined]).reshape(-1, dof)
        lifts = [o for o in lined if o.kind == "lift"]
        lines = self._lines(np.concatenate([starts, np.repeat(q_g[None], len(lifts), 0)]),  # one call for both
                            np.array([o.q_target for o in lined] + [o.via for o in lifts]).reshape(-1, dof))
        lines, up = lines[: len(lined)], lines[len(lined):]
        for o, line in zip(lifts, up):
            o.first = line
        for o, line in zip(lined, lines):
            o.line, o.check = line, [line] if o.kind != "lift" else [o.first, line]
            if o.kind == "grid":
                c = int(self._ok[o.cell])
                o.stored = self.grid.retract[c, : self.grid.retract_len[c]].astype(np.float64)
                if o.first_hit < self.grid.aabb.shape[2]:
                    o.check = [line, o.stored]
        if not self.chart.linear:
            self._retime(lined, self._retract_s)
            options.sort(key=_rank)
        o = self._serve([options], attached=True)[0]
        timings: dict[str, float] = {}
        if o is not None and o.kind == "direct":
            return self._finish([(o.line, "online")], "direct", "straight chart motion to the final configuration",
                                -1, timings, t0, o.predicted, attached=True)
        if o is not None and o.kind == "lift":
            return self._finish([(o.first, "online"), (o.line, "online")], "direct", "straight chart motions via "
                                f"the point {self.gparams.lift * 100:.0f} cm above the grasp", -1, timings, t0,
                                o.predicted, attached=True)
        if o is not None and o.kind == "warp":
            c = int(self._ok[o.cell])
            return self._finish([(o.stored, "warped")], "grid", f"cell {c}'s stored retract warped onto the grasp",
                                c, timings, t0, o.predicted, attached=True)
        if o is not None:
            c = int(self._ok[o.cell])
            return self._finish([(o.line, "online"), (o.stored, "stored")], "grid", f"cell {c}", c, timings, t0,
                                o.predicted, attached=True)
        t = time.perf_counter()
        path = self._ompl(q_g, q_f, True, self.params.full)
        timings["full_plan_s"] = time.perf_counter() - t
        if path is None:
            why = "every nearby stored retract or its short motion is blocked; full plan failed"
            res = self._exact_plan(q_g, q_f[None], True, why + " with the spheres", timings, t0)
            if res is not None:
                return res
            timings["total_s"] = time.perf_counter() - t0
            return PickResult(False, None, [], None, "failed", why, -1, timings)
        return self._finish([(path, "online")], "full_plan", "every nearby stored retract or its short motion is "
                            "blocked", -1, timings, t0, attached=True)

    # -- named stored motions (thesis §4.3.1) -----------------------------------------------------------

    def save_named(self, name: str, path: np.ndarray, directory: str | os.PathLike | None = None) -> Path | None:
        """Store a named joint path (e.g. ``final_to_initial``); written atomically to
        ``directory/<name>.json`` when a directory is given."""
        P = np.array(path, np.float64)  # (a copy: a later change of the caller's array is not stored)
        if P.ndim != 2 or P.shape[1] != self.robot.dof or not np.all(np.isfinite(P)):
            raise InvalidInput(f"named motion {name!r} must be finite (T, {self.robot.dof}) waypoints, got {P.shape}")
        if not name or "/" in name:
            raise InvalidInput(f"bad motion name {name!r}")
        self._named[name] = P
        if directory is None:
            return None
        out = Path(directory) / f"{name}.json"
        with atomic_write(out) as f:
            json.dump({"name": name, "robot_hash": self.robot.model_hash, "joint_names": list(self.robot.joint_names),
                       "waypoints": P.tolist()}, f)
        return out

    def load_named(self, directory: str | os.PathLike) -> list[str]:
        """Load every named motion in ``directory``; refuses motions of another robot model."""
        names = []
        for f in sorted(Path(directory).glob("*.json")):
            try:
                data = json.loads(f.read_text())
                P = np.asarray(data["waypoints"], np.float64)
            except (json.JSONDecodeError, KeyError, ValueError) as e:
                raise InvalidInput(f"corrupt named motion file {str(f)!r}: {e}") from None
            if data.get("robot_hash") != self.robot.model_hash:
                raise InvalidInput(f"named motion {str(f)!r} belongs to another robot model")
            self.save_named(data["name"], P)
            names.append(data["name"])
        return names

    def named(self, name: str, attached: bool = False) -> PickResult:
        """A named motion, collision-checked densely against the current scene before it is returned."""
        if name not in self._named:
            raise InvalidInput(f"unknown named motion {name!r}; known: {sorted(self._named)}")
        t0 = time.perf_counter()
        P = self._named[name].astype(np.float32)
        check = dataclasses.replace(self.params.check, tilt_tol_deg=180.0)  # named motions need not be vertical
        L = np.asarray([len(P)])
        att = self._obj if attached else None
        ok = bool(paths_valid(self.robot, self.live.full, P[None], L, check, attached=att, near=self._near)[0])
        if not ok:
            return PickResult(False, None, [], None, "failed", f"named motion {name!r} collides with the scene", -1,
                              {"total_s": time.perf_counter() - t0})
        return self._finish([(P.astype(np.float64), "stored")], "named", name, -1, {}, t0)


def dense_recheck(robot: Robot, scene: Scene, path: np.ndarray, params: PickParams = PickParams(),
                  attached: np.ndarray | None = None) -> bool:
    """Re-check of a returned path with the same sphere checker at half the planning resolution (the
    independent re-check on the real meshes is `jaxplan.exact`)."""
    check = dataclasses.replace(params.check, resolution_deg=params.check.resolution_deg / 2)
    P = np.asarray(path, np.float32)[None]
    return bool(paths_valid(robot, scene, P, np.asarray([len(path)]), check, attached=attached)[0])


__all__ = ["PickParams", "PickPlanner", "PickResult", "dense_recheck"]
