"""Testing the planner before the grid is generated: plan a few sample targets of the task's regions with the
grid's own method and constraints, and say for each what happened and where it failed.

Every target goes through the pieces `jaxplan.grid.compute_grid` uses, in the same order: batched IK onto the
initial configuration's tool-vertical chart within the restrictions (`reachability`), the batch candidates
(straight, then via the lift waypoint) for the approach from the initial configuration and the retract to
the final one with the object attached (`batch_candidates`, one batched dense check each; a retract may also
be the approach reversed, then initial → final, as in the grid), then OMPL on the
chart for what is left (`plan_motion`, a short time budget). The virtual storage boxes of the task geometry
are checked as in the grid.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from jaxplan.cell import Cell
from jaxplan.description import require_collision_spheres
from jaxplan.errors import InvalidInput
from jaxplan.grid.compute import batch_candidates, lift_configs, reachability
from jaxplan.grid.params import GridParams
from jaxplan.paths import pad_paths
from jaxplan.planning.chart import chart_for, realize
from jaxplan.planning.checker import paths_valid, states_valid
from jaxplan.planning.motion import plan_motion
from jaxplan.planning.params import PlannerConfig
from jaxplan.setup_app.preview import live_robot
from jaxplan.setup_app.validate import indicators
from jaxplan.workspace import PoseGrid, WorkspaceSpec, gripper_down

PAD = 64
"""Targets are padded to a multiple of this for the batched IK (one compiled shape)."""


@dataclasses.dataclass(frozen=True)
class Trial:
    """One sample target and what the planner made of it."""

    position: np.ndarray
    """(3,) target tool position [m] (cell frame)."""
    yaw: float
    success: bool
    approach: str
    """How the approach was found: ``straight``, ``lift``, ``ompl`` or ``-`` (a retract also ``reversed approach``:
    the approach backwards, then initial → final)."""
    retract: str
    seconds: float
    """Planning time spent on this target [s] (its share of the batched calls plus its own OMPL time)."""
    reason: str
    """Why it failed (empty on success)."""
    approach_path: np.ndarray | None = None
    """(T, dof) joint waypoints."""
    retract_path: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class TrialReport:
    trials: list[Trial]
    blocked: str | None
    """Why every motion fails before any target is tried (initial or final configuration invalid), or None."""
    seconds: float

    @property
    def successes(self) -> int:
        return sum(t.success for t in self.trials)

    def summary(self) -> str:
        s = f"{self.successes} of {len(self.trials)} targets planned in {self.seconds:.2f} s"
        return s if self.blocked is None else f"{s}; {self.blocked}"


def sample_targets(spec: WorkspaceSpec, n: int, seed: int = 0, corners: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """``n`` gripper-down targets in the regions: the corners of each region's bounding box first (when
    ``corners``, the places most likely out of reach) that lie in the region, then uniform random ones;
    yaws uniform over one symmetry period. Returns positions ``(n, 3)`` and yaws ``(n,)``."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidInput(f"number of sample targets = {n!r}: must be an integer >= 1")
    rng = np.random.default_rng(seed)
    regions = spec.region_list()
    pts: list[np.ndarray] = []
    if corners:
        for r in regions:
            lo, hi = r.bounds()
            c = np.array([[x, y, z] for z in (lo[2], hi[2]) for y in (lo[1], hi[1]) for x in (lo[0], hi[0])])
            c = np.unique(c, axis=0)
            pts += list(c[r.contains(c)])
    pts = pts[:n]
    vol = np.array([np.prod(np.maximum(r.bounds()[1] - r.bounds()[0], 1e-3)) for r in regions])
    tries = 0
    while len(pts) < n and tries < 10_000:
        tries += 1
        r = regions[rng.choice(len(regions), p=vol / vol.sum())]
        lo, hi = r.bounds()
        p = lo + rng.random(3) * (hi - lo)
        if r.contains(p)[0]:
            pts.append(p)
    P = np.asarray(pts[:n], np.float64).reshape(-1, 3)
    yaws = spec.yaw_offset + rng.random(len(P)) * spec.yaw_period
    return P, yaws


def _why(cell: Cell, task: str, q: np.ndarray, what: str) -> str:
    ind = indicators(cell, task, q)
    if ind.environment:
        return f"{what} collides with environment object {ind.environment!r}"
    if ind.self_collision:
        return f"{what} collides with the robot itself"
    for s in (ind.limits, ind.restrictions):
        if s:
            return f"{what}: {s}"
    if ind.tilt_deg > 1.0:
        return f"{what} is not gripper-down (tilt {ind.tilt_deg:.2f}°)"
    return f"{what} is invalid"


def plan_trials(cell: Cell, task: str, n: int = 8, seed: int = 0, time_limit: float = 0.5,
                corners: bool = True) -> TrialReport:
    """Plan ``n`` sample targets of ``task`` (see the module docstring)."""
    t0 = time.perf_counter()
    t = cell.task(task)
    require_collision_spheres(cell.task_robot(task), "the trial picks")  # (arm links without spheres: unchecked)
    robot = live_robot(cell.task_robot(task))
    params = GridParams(planner=PlannerConfig(time_limit=time_limit, attempts=1, repeats=1), geometry=t.geometry)
    geo = params.geometry.resolve(robot)
    scene = cell.scene
    P, Y = sample_targets(t.workspace, n, seed, corners)
    q0, q1 = np.asarray(robot.q_initial, np.float64), np.asarray(robot.q_final, np.float64)

    blocked = None
    ends_ok = states_valid(robot, scene, np.stack([q0, q1]).astype(np.float32), params.check)
    if not ends_ok[0]:
        blocked = "initial configuration blocked: " + _why(cell, task, q0, "it")
    elif not ends_ok[1]:
        blocked = "final configuration blocked: " + _why(cell, task, q1, "it")

    m = len(P)
    k = -(-m // PAD) * PAD
    idx = np.minimum(np.arange(k), m - 1)
    grid = PoseGrid(P[idx], Y[idx], gripper_down(P[idx], Y[idx]))
    q_cell, found, any_ik = reachability(robot, grid)
    q_lift, lift_ok = lift_configs(robot, grid, q_cell, params.lift)
    q_cell, found, any_ik, q_lift, lift_ok = q_cell[:m], found[:m], any_ik[:m], q_lift[:m], lift_ok[:m]
    boxes = geo.virtual_boxes(P)
    obj = geo.object_spheres()

    reason = [""] * m
    for i in range(m):
        if not any_ik[i]:
            reason[i] = "out of reach: no IK solution inside the joint limits"
        elif not found[i]:
            reason[i] = ("IK solutions exist, but none on the initial configuration's tool-vertical chart within the "
                         "restrictions")
        elif blocked:
            reason[i] = blocked
    t_ik = time.perf_counter() - t0
    seconds = np.full(m, t_ik / m)
    cells = np.asarray([i for i in range(m) if not reason[i]], int)
    if len(cells):
        ok_t = states_valid(robot, scene, q_cell[cells].astype(np.float32), params.check, boxes["storage"][cells])
        for i, ok in zip(cells, ok_t):
            if not ok:
                reason[i] = _why(cell, task, q_cell[i], "the target configuration")
                if reason[i].endswith("is invalid"):
                    reason[i] = "the target configuration hits the virtual storage surface of the task geometry"
        cells = np.asarray([i for i in cells if not reason[i]], int)
    how = {0: "-", 1: "straight", 2: "lift"}
    app = {"src": {}, "path": {}}
    ret = {"src": {}, "path": {}}
    if len(cells):
        chart = chart_for(robot, robot.q_initial)
        tb = time.perf_counter()
        src, paths = batch_candidates(robot, scene, params, chart, q0, q_cell, q_lift, lift_ok, cells, boxes["storage"])
        app["src"], app["path"] = dict(zip(cells, src)), dict(zip(cells, paths))
        src, paths = batch_candidates(robot, scene, params, chart, q_cell, q1, q_lift, lift_ok, cells, boxes["storage"],
                                      obj, boxes["storage_attached"])
        ret["src"], ret["path"] = dict(zip(cells, src)), dict(zip(cells, paths))
        # As the grid: a retract may also be the approach reversed, then initial -> final (object attached).
        need = np.asarray([c for c in cells if ret["path"][c] is None and app["path"][c] is not None], int)
        if len(need):
            res = np.radians(params.check.resolution_deg)
            tail = realize(robot, chart, np.stack([q0, q1])[None], res)[0]
            P_, L_ = pad_paths([np.concatenate([app["path"][c][::-1], tail[1:]]) for c in need], robot.dof)
            ok = paths_valid(robot, scene, P_, L_, params.check, boxes["storage"][need], obj,
                             boxes["storage_attached"][need])
            for c, good, p_, l_ in zip(need, ok, P_, L_):
                if good:
                    ret["path"][c], ret["src"][c] = p_[:l_], 4
        seconds[cells] += (time.perf_counter() - tb) / len(cells)
        for c in cells:
            for kind, m_, a, b, att in (("approach", app, q0, q_cell[c], None),
                                        ("retract", ret, q_cell[c], q1, obj)):
                if m_["path"][c] is not None:
                    continue
                path, dt = plan_motion(robot, scene, params.check, params.planner, chart, a.astype(np.float32),
                                       b.astype(np.float32), boxes["storage"][c], att,
                                       None if att is None else boxes["storage_attached"][c],
                                       seed + 1 + 2 * int(c) + (kind == "retract"))
                seconds[c] += dt
                if path is not None:
                    m_["path"][c], m_["src"][c] = path, 3
                else:
                    reason[c] = (f"{kind} blocked: straight, via the lift waypoint and OMPL ({time_limit:g} s) "
                                 "all failed")
                    break
    how[3], how[4] = "ompl", "reversed approach"
    trials = []
    for i in range(m):
        ok = not reason[i]
        trials.append(Trial(P[i], float(Y[i]), ok, how[int(app["src"].get(i, 0))] if ok else "-",
                            how[int(ret["src"].get(i, 0))] if ok else "-", float(seconds[i]), reason[i],
                            app["path"].get(i), ret["path"].get(i)))
    return TrialReport(trials, blocked, time.perf_counter() - t0)


__all__ = ["PAD", "Trial", "TrialReport", "plan_trials", "sample_targets"]
