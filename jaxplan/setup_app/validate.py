"""Each step's validation, through the library, and the live indicators of a configuration (no GUI).

A step is valid when the draft loads with `jaxplan.load_cell` (written to ``<out>/.setup/draft.toml``, the only
file the checks write) and passes the step's own checks, which call the same library functions the grid
computation calls: the tool-vertical chart of the initial configuration (`chart_for`), the final
configuration on it, the pose grid (`PoseGrid.from_spec`) and its reachability (`check_reachability`). Every
failure is the library's `JaxplanError`, with its message unchanged.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import NamedTuple

import numpy as np

from jaxplan.cell import Cell, CellWarning, check_reachability, load_cell
from jaxplan.cell_file import dumps_cell
from jaxplan.collision import scene_distances, self_distances
from jaxplan.description import links_without_spheres, require_collision_spheres
from jaxplan.errors import InvalidInput, RobotDescriptionError, WorkspaceError
from jaxplan.kinematics import tool_pose
from jaxplan.planning.chart import align_to_chart, chart_for
from jaxplan.planning.checker import states_valid
from jaxplan.planning.params import CheckParams
from jaxplan.robot import Robot, limit_violation
from jaxplan.scene import Scene
from jaxplan.setup_app.preview import ReachabilityPreview, live_robot
from jaxplan.setup_app.state import CellDraft, OutputDir, RegionDraft, TaskDraft

STEPS = ("robot", "constraints", "configurations", "workspace", "test", "generate")
"""The set-up steps, in order."""

STEP_TITLES = {"robot": "Robot", "constraints": "Constraints", "configurations": "Initial and final configuration",
               "workspace": "Workspace", "test": "Test the planner", "generate": "Generate"}

DRAFT = ".setup/draft.toml"
"""Where the draft is written for checking, inside the output directory."""

_FREE = CheckParams(tilt_tol_deg=180.0, restricted=False)
"""The loader's own check of a task's configurations: limits, coupled limits, self-collision, scene."""


def new_draft(robot: str, name: str = "my_cell") -> CellDraft:
    """A new one-task cell for ``robot`` (a shipped name or a robot directory / ``robot.toml``): no environment,
    the robot's own configurations and restrictions, its default workspace as the pick region."""
    from jaxplan.description import default_workspace, load_robot

    r = load_robot(robot)
    task = TaskDraft(name="pick", symmetry=r.grasp_symmetry)
    try:
        ws = default_workspace(robot)
        task.regions = [RegionDraft.from_dict(dataclasses.asdict(reg)) for reg in ws.region_list()]
        task.step_xy, task.step_z, task.yaw_samples = ws.step_xy, ws.step_z, ws.yaw_samples
    except RobotDescriptionError:
        pass  # no workspace.toml: the default region
    task.regions[0].name = "region0" if task.regions[0].name == "workspace" else task.regions[0].name
    task.initial = np.asarray(r.q_initial, np.float64).tolist()
    task.final = np.asarray(r.q_final, np.float64).tolist()
    lo, hi = np.asarray(r.lower, np.float64), np.asarray(r.upper, np.float64)
    rlo, rhi = np.asarray(r.restrict_lower, np.float64), np.asarray(r.restrict_upper, np.float64)
    task.restrictions = {jn: [float(rlo[i]), float(rhi[i])] for i, jn in enumerate(r.joint_names)
                         if rlo[i] != lo[i] or rhi[i] != hi[i]}
    return CellDraft(name=name, robot=str(robot), task=task)


def draft_from_cell(path, task: str | None = None) -> CellDraft:
    """A draft of an existing cell file (loaded and checked by `jaxplan.load_cell` first), editing ``task``."""
    from jaxplan.cell_file import cell_to_dict

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CellWarning)
        cell = load_cell(path)
    return CellDraft.from_dict(cell_to_dict(cell), task)


class Workbench:
    """Loads drafts through the library (caching the last one) and runs the per-step checks."""

    def __init__(self, out: OutputDir):
        self.out = out
        self._text: str | None = None
        self._cell: Cell | None = None

    def load(self, draft: CellDraft) -> Cell:
        """The draft as a `Cell`, loaded by `jaxplan.load_cell` (`CellError` with the loader's message)."""
        text = dumps_cell(draft.to_dict())
        if text == self._text and self._cell is not None:
            return self._cell
        path = self.out.path(DRAFT)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        self._text, self._cell = None, None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", CellWarning)
            cell = load_cell(path)
        self._text, self._cell = text, cell
        return cell

    def check(self, step: str, draft: CellDraft) -> tuple[Cell, list[str]]:
        """Validate ``step`` of ``draft``: the loaded cell and warnings (that do not block), or the library's
        `JaxplanError`."""
        if step not in STEPS:
            raise InvalidInput(f"unknown step {step!r}; steps are {list(STEPS)}")
        cell = self.load(draft)
        name = draft.task.name
        notes: list[str] = []
        if step in ("configurations", "workspace", "test", "generate"):
            check_chart(cell, name)
        if step == "workspace":
            notes += check_workspace(cell, name)
        missing = links_without_spheres(cell.robot)
        if missing and step in ("test", "generate"):  # their picks and grid would not check those links
            require_collision_spheres(cell.task_robot(name), "the trial picks" if step == "test" else
                                      "a grid computed for it")
        elif missing:
            notes.append(f"links {missing} have no collision spheres yet (scripts/fit_spheres.py): the Test and "
                         "Generate steps need them")
        return cell, notes


def check_chart(cell: Cell, task: str) -> None:
    """The initial configuration spans a tool-vertical chart and the final one lies on it (what
    `jaxplan.grid.compute_grid` requires before it starts)."""
    robot = cell.task_robot(task)
    try:
        chart = chart_for(robot, robot.q_initial)
    except InvalidInput as e:
        raise InvalidInput(f"task {task!r}: the initial configuration: {e}") from None
    _, on = align_to_chart(robot, chart, np.asarray(robot.q_final)[None])
    if not bool(np.asarray(on)[0]):
        raise WorkspaceError(f"{robot.name}: the final configuration {np.asarray(robot.q_final).tolist()} is not on "
                             "the initial configuration's tool-vertical chart")


def check_workspace(cell: Cell, task: str) -> list[str]:
    """The task's pose grid is not empty and not wholly out of reach (`check_reachability`); a partly
    reachable grid is a warning (returned)."""
    res = ReachabilityPreview(cell.task_robot(task)).compute(cell.task(task).workspace)  # padded: no recompiling
    found = res.found
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", CellWarning)
        check_reachability(cell, task, found, len(found))
    return [str(w.message) for w in caught if issubclass(w.category, CellWarning)]


class Indicators(NamedTuple):
    """What is wrong with one configuration, for the live display (None / False where all is well)."""

    tilt_deg: float
    """Angle of the tool axis from world −z [deg]."""
    limits: str | None
    """The first joint outside its limits (or a coupled limit violated), as a sentence."""
    restrictions: str | None
    """The first joint outside the task's restriction."""
    self_collision: bool
    environment: str | None
    """The name of the first environment object the arm collides with (with the clearance margin)."""
    bad_spheres: np.ndarray
    """(S,) spheres in collision (with the environment or each other), for drawing."""

    @property
    def ok(self) -> bool:
        return not (self.limits or self.restrictions or self.self_collision or self.environment)

    def summary(self, tilt_tol_deg: float = 1.0) -> list[tuple[str, bool, str]]:
        """(indicator, ok, text) rows."""
        return [
            ("tilt", self.tilt_deg <= tilt_tol_deg, f"{self.tilt_deg:.2f}° from vertical"),
            ("limits", self.limits is None, self.limits or "inside the joint limits"),
            ("restrictions", self.restrictions is None, self.restrictions or "inside the task's restrictions"),
            ("self-collision", not self.self_collision, "the arm hits itself" if self.self_collision else "none"),
            ("environment", self.environment is None,
             f"collides with {self.environment!r}" if self.environment else "clear of the fixed environment"),
        ]


def indicators(cell: Cell, task: str, q: np.ndarray) -> Indicators:
    """The live indicators of configuration ``q (dof,)`` for ``task`` of ``cell`` (a few compiled calls)."""
    robot = live_robot(cell.task_robot(task))
    q = np.asarray(q, np.float64).reshape(robot.dof)
    q32 = q.astype(np.float32)[None]
    T = np.asarray(tool_pose(robot, q32))[0]
    tilt = math.degrees(math.acos(max(-1.0, min(1.0, -float(T[2, 2])))))
    names = robot.joint_names
    limits = None
    bad = limit_violation(robot, q, 1e-9)
    if bad is not None and bad[0] == "joint":
        _, i, v, lo, hi = bad
        limits = f"{names[i]} = {v:.4g} is outside its limits [{lo:.4g}, {hi:.4g}]"
    elif bad is not None:
        _, k, v, lo, hi = bad
        limits = f"coupled limit #{k} ({coupling_text(robot, k)}) = {v:.4g} not in [{lo:.4g}, {hi:.4g}]"
    rlo, rhi = np.asarray(robot.restrict_lower, np.float64), np.asarray(robot.restrict_upper, np.float64)
    restrictions = None
    badr = np.nonzero((q < rlo - 1e-9) | (q > rhi + 1e-9))[0]
    if badr.size:
        i = int(badr[0])
        restrictions = f"{names[i]} = {q[i]:.4g} is outside the task's restriction [{rlo[i]:.4g}, {rhi[i]:.4g}]"
    bad_spheres = np.zeros(robot.num_spheres, bool)
    pa, pb = (np.asarray(p, int) for p in robot.self_pairs)
    if len(pa):
        hit = np.asarray(self_distances(robot, q32))[0] < 0
        bad_spheres[pa[hit]] = True
        bad_spheres[pb[hit]] = True
        self_hit = bool(hit.any())
    else:
        self_hit = False
    env = None
    moving = np.asarray([f >= 1 for f in robot.sphere_frame])  # the base is not checked against the scene
    d = np.asarray(scene_distances(robot, cell.scene, q32))[0] - float(robot.margin)
    bad_spheres |= (d < 0) & moving
    if not states_valid(robot, cell.scene, q32, dataclasses.replace(_FREE, scene_only=True))[0]:
        cap = cell.scene.capacity()
        for o in cell.environment:
            alone = Scene.build(**o.primitives(), capacity=cap)  # same shapes as the cell's scene: no recompiling
            if not states_valid(robot, alone, q32, dataclasses.replace(_FREE, scene_only=True))[0]:
                env = o.name
                break
    return Indicators(tilt, limits, restrictions, self_hit, env, bad_spheres)


def coupling_text(robot: Robot, k: int) -> str:
    """Coupled limit row ``k`` as a sum of joints, ``"joint_3 − joint_2"`` for the FANUC's J2/J3 coupling."""
    A = np.asarray(robot.coupled_A, np.float64)[k]
    parts = []
    for c, jn in zip(A, robot.joint_names):
        if c == 0:
            continue
        sign = "−" if c < 0 else "+"
        mag = "" if abs(c) == 1 else f"{abs(c):g}·"
        parts.append((sign, f"{mag}{jn}"))
    if not parts:
        return "0"
    parts.sort(key=lambda p: p[0] == "−")  # positive terms first: "joint_3 − joint_2"
    head = ("−" if parts[0][0] == "−" else "") + parts[0][1]
    return " ".join([head] + [f"{s} {t}" for s, t in parts[1:]])


def chart_text(cell: Cell, task: str) -> str:
    """The tool-vertical chart of the task's initial configuration, in words (or why there is none)."""
    robot = cell.task_robot(task)
    try:
        chart = chart_for(robot, robot.q_initial)
    except InvalidInput as e:
        return f"no tool-vertical chart: {e}"
    n = robot.joint_names
    if chart.family == "ur":
        return (f"UR chart (linear): {n[4]} = {float(chart.q5):.4f} rad, {n[1]} + {n[2]} + {n[3]} = "
                f"{float(chart.c234):.4f} rad; planned in ({n[0]}, {n[1]}, {n[2]}, {n[5]})")
    return (f"{chart.family.upper()} chart (non-linear): wrist {n[3]}..{n[5]} solved in closed form from "
            f"{n[0]}..{n[2]} and the tool yaw, wrist branch {chart.wrist_branch}; planned in ({n[0]}, {n[1]}, {n[2]}, yaw)")


__all__ = ["DRAFT", "STEPS", "STEP_TITLES", "Indicators", "Workbench", "chart_text", "check_chart", "check_workspace",
           "coupling_text", "draft_from_cell", "indicators", "new_draft"]
