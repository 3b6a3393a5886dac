"""The six steps' controls (viser GUI), each a thin layer over the draft and the library.

A step builds its controls once in its folder (`build`), copies the draft into them when it is entered
(`enter`), copies them back into the draft (`read`, called before every check, so the check never sees a stale
value) and leaves validation to `jaxplan.setup_app.validate.Workbench.check` (the app calls it on "Next").
Live feedback (indicators, the reachability preview, the planner trials, the grid's progress) goes through
the app (`jaxplan.setup_app.app.SetupApp`), which serialises callbacks and runs long work in the background.
"""

from __future__ import annotations

import html
import math

import numpy as np

from jaxplan.description import available_robots
from jaxplan.errors import InvalidInput
from jaxplan.ik import select_branch, solve_ik, solve_ik_numeric
from jaxplan.setup_app.preview import live_robot
from jaxplan.setup_app.state import SHAPES, RegionDraft, parse_numbers
from jaxplan.setup_app.validate import STEP_TITLES, chart_text, coupling_text, indicators
from jaxplan.workspace import gripper_down

OTHER_ROBOT = "robot.toml path…"


def fmt(v, digits: int = 9) -> str:
    """Numbers for display and for the joint-values field (9 digits: a float32 exactly)."""
    return ", ".join(f"{float(x):.{digits}g}" for x in v)


def rows_html(rows: list[tuple[str, bool, str]]) -> str:
    """Indicator rows as a small HTML table (✔ / ✘)."""
    out = ['<table style="font-size: 0.85em; border-collapse: collapse; width: 100%">']
    for name, ok, text in rows:
        color = "#2b8a3e" if ok else "#c92a2a"
        mark = "✔" if ok else "✘"
        out.append(f'<tr data-indicator="{html.escape(name)}" data-ok="{str(ok).lower()}">'
                   f'<td style="color:{color}; padding-right: 4px">{mark}</td><td><b>{html.escape(name)}</b></td>'
                   f'<td style="color:{color}">{html.escape(text)}</td></tr>')
    return "".join(out) + "</table>"


class Step:
    """Base of the steps: its name (one of `jaxplan.setup_app.validate.STEPS`) and folder."""

    name = ""

    def __init__(self, app, order: float):
        """``app``: the `jaxplan.setup_app.app.SetupApp` the step belongs to."""
        self.app = app
        self.gui = app.server.gui
        self.folder = self.gui.add_folder(STEP_TITLES[self.name], order=order, visible=False)
        with self.folder:
            self.build()

    def build(self) -> None:
        raise NotImplementedError

    def enter(self) -> None:
        """The draft → the controls, and the 3-D view for this step."""

    def read(self) -> None:
        """The controls → the draft."""

    def leave(self) -> None:
        """Hide this step's gizmos."""


# --------------------------------------------------------------------------------------------------


class RobotStep(Step):
    name = "robot"

    def build(self) -> None:
        a = self.app
        self.robot = self.gui.add_dropdown("Robot", available_robots() + [OTHER_ROBOT],
                                           hint="a shipped robot, or a robot.toml of your own")
        self.path = self.gui.add_text("robot.toml path", "", visible=False)
        self.load = self.gui.add_button("Load robot", visible=False)
        self.cell_name = self.gui.add_text("Cell name", "")
        self.mount = self.gui.add_vector3("Mount xyz [m]", (0.0, 0.0, 0.0), step=0.01)
        self.yaw = self.gui.add_number("Mount yaw [rad]", 0.0, step=0.01)
        self.spheres = self.gui.add_checkbox("Show collision spheres", True)
        self.env = self.gui.add_checkbox("Show environment", True)
        self.info = self.gui.add_markdown("")

        @self.robot.on_update
        @a.callback
        def _(_):
            other = self.robot.value == OTHER_ROBOT
            self.path.visible = self.load.visible = other
            if not other and self.robot.value != a.draft.robot:
                a.change_robot(self.robot.value)

        @self.load.on_click
        @a.callback
        def _(_):
            a.change_robot(self.path.value.strip())

        for h in (self.mount, self.yaw):
            @h.on_update
            @a.callback
            def _(_):
                self.read()
                a.reload()

        @self.cell_name.on_update
        @a.callback
        def _(_):
            self.read()

        @self.spheres.on_update
        def _(_):
            a.view.show_spheres(self.spheres.value)

        @self.env.on_update
        def _(_):
            a.view.show_group("/environment", self.env.value)

    def enter(self) -> None:
        d, a = self.app.draft, self.app
        with a.quiet():
            shipped = d.robot in available_robots()
            self.robot.value = d.robot if shipped else OTHER_ROBOT
            self.path.value = "" if shipped else d.robot
            self.path.visible = self.load.visible = not shipped
            self.cell_name.value = d.name
            self.mount.value = tuple(d.mount_xyz)
            self.yaw.value = d.mount_yaw
        self.describe()
        if a.cell is not None:
            a.show_q(a.draft.task.initial)

    def describe(self) -> None:
        a = self.app
        if a.cell is None:
            self.info.content = ""
            return
        r = a.cell.robot
        objs = ", ".join(f"`{o.name}` ({o.kind})" for o in a.cell.environment) or "none"
        self.info.content = (f"**{r.name}**: {r.dof} joints, {r.num_spheres} collision spheres (clearance margin "
                             f"{float(r.margin) * 1000:.0f} mm), IK `{r.ik_family}`, end effector "
                             f"`{r.end_effector or 'none'}`.  \nEnvironment: {objs}.")

    def read(self) -> None:
        d = self.app.draft
        d.name = self.cell_name.value.strip()
        d.mount_xyz = [float(v) for v in self.mount.value]
        d.mount_yaw = float(self.yaw.value)


# --------------------------------------------------------------------------------------------------


class ConstraintsStep(Step):
    name = "constraints"

    def build(self) -> None:
        self.box = None
        self.sliders: dict[str, object] = {}
        self.reset = self.gui.add_button("Reset to the robot's restrictions", order=2)
        self.chart = self.gui.add_markdown("", order=3)
        self.coupling = self.gui.add_markdown("", order=4)
        self._joints: tuple = ()

        @self.reset.on_click
        @self.app.callback
        def _(_):
            from jaxplan.setup_app.validate import new_draft

            self.app.draft.task.restrictions = new_draft(self.app.draft.robot).task.restrictions
            self.app.reload()
            self.enter()

    def _rebuild(self) -> None:
        """One range slider per joint (again when the robot changed)."""
        a = self.app
        r = a.cell.robot
        if self.box is not None and self._joints == (r.name, r.joint_names):
            return
        if self.box is not None:
            self.box.remove()
        self._joints = (r.name, r.joint_names)
        self.sliders = {}
        with self.folder:
            self.box = self.gui.add_folder("Joint-range restrictions [rad]", order=1)
        lo, hi = np.asarray(r.lower, np.float64), np.asarray(r.upper, np.float64)
        with self.box:
            for i, jn in enumerate(r.joint_names):
                s = self.gui.add_multi_slider(jn, min=round(float(lo[i]), 3), max=round(float(hi[i]), 3), step=0.001,
                                              initial_value=(round(float(lo[i]), 3), round(float(hi[i]), 3)))
                self.sliders[jn] = s

                @s.on_update
                @a.callback
                def _(_):
                    self.read()
                    a.reload()
                    self.describe()

    def enter(self) -> None:
        a = self.app
        self._rebuild()
        r = a.cell.robot
        t = a.cell.task(a.draft.task.name)
        with a.quiet():
            for i, jn in enumerate(r.joint_names):
                self.sliders[jn].value = (float(t.restrict_lower[i]), float(t.restrict_upper[i]))
        self.describe()
        a.show_q(a.draft.task.initial)

    def read(self) -> None:
        a = self.app
        if a.cell is None or not self.sliders:
            return
        r = a.cell.robot
        lo, hi = np.asarray(r.lower, np.float64), np.asarray(r.upper, np.float64)
        rest = {}
        for i, (jn, s) in enumerate(self.sliders.items()):
            x, y = (float(v) for v in s.value)
            # A slider at its end means the limit itself (the slider's range is the limits rounded to 1 mrad).
            x = float(lo[i]) if x <= round(float(lo[i]), 3) + 1e-12 else x
            y = float(hi[i]) if y >= round(float(hi[i]), 3) - 1e-12 else y
            rest[jn] = [x, y]
        a.draft.task.restrictions = rest

    def describe(self) -> None:
        a = self.app
        if a.cell is None:
            return
        name = a.draft.task.name
        self.chart.content = "**Tool-vertical chart** (of the initial configuration): " + chart_text(a.cell, name)
        r = a.cell.task_robot(name)
        if r.coupled_A.shape[0] == 0:
            self.coupling.content = "No coupled joint limits."
            return
        lines = ["**Coupled limits** (robot.toml `limits.coupled`, checked on every state):"]
        q0, q1 = np.asarray(r.q_initial, np.float64), np.asarray(r.q_final, np.float64)
        A = np.asarray(r.coupled_A, np.float64)
        for k in range(A.shape[0]):
            lo, hi = float(r.coupled_lower[k]), float(r.coupled_upper[k])
            v0, v1 = float(A[k] @ q0), float(A[k] @ q1)
            ok = all(lo - 1e-9 <= v <= hi + 1e-9 for v in (v0, v1))
            lines.append(f"- {coupling_text(r, k)} ∈ [{lo:.4f}, {hi:.4f}] rad ({math.degrees(lo):.1f}° … "
                         f"{math.degrees(hi):.1f}°); initial {v0:.4f}, final {v1:.4f} {'✔' if ok else '✘'}")
        self.coupling.content = "\n".join(lines)


# --------------------------------------------------------------------------------------------------


class ConfigurationsStep(Step):
    name = "configurations"

    def build(self) -> None:
        a = self.app
        self.which = self.gui.add_dropdown("Configuration", ("initial", "final"), order=1)
        self.branch = self.gui.add_dropdown("IK branch", ("nearest",) + tuple(str(k) for k in range(1, 9)),
                                            hint="the IK solution the tool gizmo uses", order=2)
        self.values = self.gui.add_text("Joint values [rad]", "", order=4)
        self.box = None
        self.sliders: list = []
        self.ind = self.gui.add_html("", order=5)
        self._joints: tuple = ()
        self.gizmo = a.server.scene.add_transform_controls("/tool_gizmo", scale=0.25, disable_sliders=True,
                                                           visible=False, depth_test=False)

        @self.which.on_update
        @a.callback
        def _(_):
            self.enter()

        @self.values.on_update
        @a.callback
        def _(_):
            q = parse_numbers(self.values.value, len(self.sliders), f"{self.which.value} joint values")
            self.set_q(q, from_text=True)

        @self.branch.on_update
        @a.callback
        def _(_):
            self.solve(self.gizmo.position, self.gizmo.wxyz)

        @self.gizmo.on_update
        @a.callback
        def _(ev):
            self.solve(self.gizmo.position, self.gizmo.wxyz)

    def _rebuild(self) -> None:
        a = self.app
        r = a.cell.robot
        if self.box is not None and self._joints == (r.name, r.joint_names):
            return
        if self.box is not None:
            self.box.remove()
        self._joints = (r.name, r.joint_names)
        self.sliders = []
        with self.folder:
            self.box = self.gui.add_folder("Joints [rad]", order=3)
        lo, hi = np.asarray(r.lower, np.float64), np.asarray(r.upper, np.float64)
        with self.box:
            for i, jn in enumerate(r.joint_names):
                s = self.gui.add_slider(jn, min=float(lo[i]), max=float(hi[i]), step=0.001, initial_value=0.0)
                self.sliders.append(s)

                @s.on_update
                @a.callback
                def _(_):
                    self.set_q([float(x.value) for x in self.sliders])

    def q(self) -> list[float]:
        t = self.app.draft.task
        return list(t.initial if self.which.value == "initial" else t.final)

    def enter(self) -> None:
        self._rebuild()
        self.gizmo.visible = True
        self.set_q(self.q())

    def leave(self) -> None:
        self.gizmo.visible = False

    def set_q(self, q, from_text: bool = False) -> None:
        """A new configuration for the edited one: the draft, the controls, the robot, the gizmo, the indicators."""
        a = self.app
        q = [float(v) for v in q]
        if self.which.value == "initial":
            a.draft.task.initial = q
        else:
            a.draft.task.final = q
        with a.quiet():
            for s, v in zip(self.sliders, q):
                s.value = min(max(v, s.min), s.max)
            if not from_text:
                self.values.value = fmt(q)
        ind = indicators(a.cell, a.draft.task.name, np.asarray(q))
        T = a.show_q(q, ind.bad_spheres)
        with a.quiet():
            self.gizmo.position = T[:3, 3]
            self.gizmo.wxyz = _yaw_wxyz(T)
        self.ind.content = rows_html([(f"{self.which.value}: " + n if k == 0 else n, ok, text)
                                      for k, (n, ok, text) in enumerate(ind.summary())])

    def read(self) -> None:
        if self.sliders and self.values.value.strip():
            try:
                q = parse_numbers(self.values.value, len(self.sliders), f"{self.which.value} joint values")
            except InvalidInput:
                return  # the field's own callback shows the error
            if self.which.value == "initial":
                self.app.draft.task.initial = q
            else:
                self.app.draft.task.final = q

    def solve(self, position, quat) -> None:
        """IK for the gizmo's pose (made gripper-down: its yaw kept) on the chosen branch."""
        a = self.app
        robot = live_robot(a.cell.task_robot(a.draft.task.name))
        import viser.transforms as vtf

        R = vtf.SO3(np.asarray(quat, np.float64)).as_matrix()
        yaw = math.atan2(R[1, 0], R[0, 0])
        T = gripper_down(np.asarray(position, np.float64)[None], np.array([yaw]))[0]
        q_ref = np.asarray(self.q(), np.float32)
        if robot.ik_family in ("ur", "opw"):
            qs, valid = solve_ik(robot, T, q_ref)
            qs, valid = np.asarray(qs), np.asarray(valid)
            if self.branch.value == "nearest":
                q, found = select_branch(qs, valid, q_ref, robot.lower, robot.upper)
                q, found = np.asarray(q), bool(found)
            else:
                k = int(self.branch.value) - 1
                q, found = qs[k], bool(valid[k])
        else:
            q, found = solve_ik_numeric(robot, T, q_ref)
            q, found = np.asarray(q), bool(found)
        if not found:
            raise InvalidInput(f"tool pose {np.round(T[:3, 3], 3).tolist()} (yaw {yaw:.3f} rad): no IK solution inside "
                               f"the joint limits on branch {self.branch.value!r}")
        a.clear_status()
        self.set_q(np.asarray(q, np.float64).tolist())


def _yaw_wxyz(T: np.ndarray) -> np.ndarray:
    """The gizmo's orientation: the tool's yaw about world z only (the gizmo stays upright)."""
    yaw = math.atan2(T[1, 0], T[0, 0])
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


# --------------------------------------------------------------------------------------------------


class WorkspaceStep(Step):
    name = "workspace"

    def build(self) -> None:
        a = self.app
        self.sel = 0
        self.region = self.gui.add_dropdown("Region", ("region0",))
        self.add = self.gui.add_button("Add region")
        self.remove = self.gui.add_button("Remove region")
        self.rname = self.gui.add_text("Region name", "")
        self.shape = self.gui.add_dropdown("Shape", SHAPES)
        self.min = self.gui.add_vector3("Min [m]", (0.0, 0.0, 0.0), step=0.01)
        self.max = self.gui.add_vector3("Max [m]", (0.0, 0.0, 0.0), step=0.01)
        self.center = self.gui.add_vector3("Center [m]", (0.0, 0.0, 0.0), step=0.01)
        self.radius = self.gui.add_number("Radius [m]", 0.1, step=0.01)
        self.step_xy = self.gui.add_number("Step xy [m]", 0.07, step=0.01)
        self.step_z = self.gui.add_number("Step z [m]", 0.14, step=0.01)
        self.yaws = self.gui.add_number("Yaw samples", 2, step=1)
        self.diameter = self.gui.add_number("Object diameter [m]", 0.1, step=0.01)
        self.height = self.gui.add_number("Object height [m]", 0.1, step=0.01)
        self.gap = self.gui.add_number("Approach gap [m]", 0.05, step=0.01)
        self.info = self.gui.add_html("")
        sc = a.server.scene
        self.move = sc.add_transform_controls("/region_move", scale=0.2, disable_rotations=True, visible=False,
                                              depth_test=False)
        self.corner = sc.add_transform_controls("/region_corner", scale=0.12, disable_rotations=True, visible=False,
                                                depth_test=False)

        @self.region.on_update
        @a.callback
        def _(_):
            names = [r.name for r in a.draft.task.regions]
            if self.region.value in names:
                self.sel = names.index(self.region.value)
            self.enter()

        @self.add.on_click
        @a.callback
        def _(_):
            regs = a.draft.task.regions
            r = RegionDraft.from_dict(regs[self.sel].to_dict())
            names = {x.name for x in regs}
            k = len(regs)
            while f"region{k}" in names:
                k += 1
            r.name = f"region{k}"
            lo, hi = r.bounds()
            shift = hi[1] - lo[1] + 0.1
            r.min[1] += shift
            r.max[1] += shift
            r.center[1] += shift
            regs.append(r)
            self.sel = len(regs) - 1
            self.enter()

        @self.remove.on_click
        @a.callback
        def _(_):
            regs = a.draft.task.regions
            if len(regs) <= 1:
                raise InvalidInput("a task needs at least one region")
            regs.pop(self.sel)
            self.sel = max(0, self.sel - 1)
            self.enter()

        @self.shape.on_update
        @a.callback
        def _(_):
            r = a.draft.task.regions[self.sel]
            new = self.shape.value
            if new == r.shape:
                return
            lo, hi = (np.asarray(v, float) for v in r.bounds())
            if r.shape == "box":  # the box's middle and half its smaller side
                r.center = ((lo + hi) / 2).tolist()
                r.radius = float(max(min(hi[0] - lo[0], hi[1] - lo[1]) / 2, 0.05))
            if new == "box":
                r.min, r.max = lo.tolist(), hi.tolist()
            elif new == "cylinder":
                r.min, r.max = [lo[0], lo[1], lo[2]], [hi[0], hi[1], hi[2]]
            r.shape = new
            self.enter()

        for h in (self.rname, self.min, self.max, self.center, self.radius, self.step_xy, self.step_z, self.yaws,
                  self.diameter, self.height, self.gap):
            @h.on_update
            @a.callback
            def _(_):
                self.read()
                self.redraw()

        @self.move.on_update
        @a.callback
        def _(_):
            self.on_move(self.move.position)

        @self.corner.on_update
        @a.callback
        def _(_):
            self.on_corner(self.corner.position)

    def on_move(self, position) -> None:
        """The move gizmo dragged to ``position``: the selected region's centre follows."""
        r = self.app.draft.task.regions[self.sel]
        c = np.asarray(position, float)
        if r.shape == "box":
            lo, hi = np.asarray(r.min), np.asarray(r.max)
            half = (hi - lo) / 2
            r.min, r.max = (c - half).tolist(), (c + half).tolist()
        else:
            d = c - np.asarray(r.center)
            r.center = c.tolist()
            if r.shape == "cylinder":
                r.min, r.max = (np.asarray(r.min) + [0, 0, d[2]]).tolist(), (np.asarray(r.max) + [0, 0, d[2]]).tolist()
        self.write_region()
        self.redraw(move_gizmos=False)
        with self.app.quiet():
            self.corner.position = np.asarray(r.bounds()[1], float)  # the corner gizmo goes along

    def on_corner(self, position) -> None:
        """The corner gizmo dragged to ``position``: a box's upper corner, a cylinder's or sphere's radius (and a
        cylinder's top)."""
        r = self.app.draft.task.regions[self.sel]
        p = np.asarray(position, float)
        if r.shape == "box":
            r.max = p.tolist()
        else:
            r.radius = float(max(np.hypot(*(p[:2] - np.asarray(r.center[:2]))) / math.sqrt(2), 1e-3))
            if r.shape == "cylinder":
                r.max[2] = float(p[2])
        self.write_region()
        self.redraw(move_gizmos=False)
        lo, hi = (np.asarray(v, float) for v in r.bounds())
        with self.app.quiet():
            self.move.position = (lo + hi) / 2 if r.shape == "box" else np.asarray(r.center, float)

    def write_region(self) -> None:
        """The selected region → its controls."""
        a = self.app
        r = a.draft.task.regions[self.sel]
        with a.quiet():
            self.region.options = tuple(x.name for x in a.draft.task.regions)
            self.region.value = r.name
            self.rname.value = r.name
            self.shape.value = r.shape
            self.min.value = tuple(r.min)
            self.max.value = tuple(r.max)
            self.center.value = tuple(r.center)
            self.radius.value = r.radius
        box = r.shape == "box"
        self.min.visible = self.max.visible = r.shape != "sphere"
        self.center.visible = self.radius.visible = not box

    def enter(self) -> None:
        a = self.app
        t = a.draft.task
        self.sel = min(self.sel, len(t.regions) - 1)
        self.write_region()
        with a.quiet():
            self.step_xy.value = t.step_xy
            self.step_z.value = t.step_z
            self.yaws.value = t.yaw_samples
            self.diameter.value = t.object_diameter
            self.height.value = t.object_height
            self.gap.value = t.approach_gap
        self.move.visible = self.corner.visible = True
        a.show_q(t.initial)
        self.redraw()

    def leave(self) -> None:
        self.move.visible = self.corner.visible = False

    def read(self) -> None:
        t = self.app.draft.task
        r = t.regions[self.sel]
        r.name = self.rname.value.strip()
        if r.shape != "sphere":
            r.min, r.max = [float(v) for v in self.min.value], [float(v) for v in self.max.value]
        if r.shape != "box":
            r.center, r.radius = [float(v) for v in self.center.value], float(self.radius.value)
        t.step_xy, t.step_z = float(self.step_xy.value), float(self.step_z.value)
        y = self.yaws.value
        t.yaw_samples = int(y) if float(y).is_integer() else y  # a fraction is the library's error to report
        t.object_diameter, t.object_height = float(self.diameter.value), float(self.height.value)
        t.approach_gap = float(self.gap.value)
        with self.app.quiet():
            self.region.options = tuple(x.name for x in t.regions)
            self.region.value = r.name

    def redraw(self, move_gizmos: bool = True) -> None:
        a = self.app
        t = a.draft.task
        a.view.set_regions(t.regions, self.sel)
        r = t.regions[self.sel]
        lo, hi = (np.asarray(v, float) for v in r.bounds())
        if move_gizmos:
            with a.quiet():
                self.move.position = (lo + hi) / 2 if r.shape == "box" else np.asarray(r.center, float)
                self.corner.position = hi
        a.request_preview()

    def show_preview(self, text: str, ok: bool) -> None:
        color = "#2b8a3e" if ok else "#c92a2a"
        self.info.content = f'<div data-preview="{"ok" if ok else "error"}" style="font-size:0.85em; color:{color}">' \
                            f'{html.escape(text)}</div>'


# --------------------------------------------------------------------------------------------------


class TestStep(Step):
    name = "test"

    def build(self) -> None:
        a = self.app
        self.n = self.gui.add_number("Sample targets", 8, min=1, max=200, step=1)
        self.seed = self.gui.add_number("Seed", 0, min=0, step=1)
        self.time = self.gui.add_number("Trial OMPL time [s]", 0.5, min=0.01, step=0.1)
        self.corners = self.gui.add_checkbox("Include region corners", True)
        self.plan = self.gui.add_button("Plan samples")
        self.result = self.gui.add_html("")
        self.show = self.gui.add_dropdown("Show trial", ("-",))
        self.along = self.gui.add_slider("Along path", 0.0, 1.0, 0.01, 1.0)
        self.report = None

        @self.plan.on_click
        @a.callback
        def _(_):
            n = self.n.value
            if isinstance(n, float) and n.is_integer():
                n = int(n)
            a.run_background("planning the sample targets", self.run, n, int(self.seed.value), float(self.time.value),
                             bool(self.corners.value))

        for h in (self.show, self.along):
            @h.on_update
            @a.callback
            def _(_):
                self.pose()

    def run(self, n, seed, time_limit, corners) -> None:
        from jaxplan.setup_app.trial import plan_trials

        a = self.app
        cell = a.cell
        rep = plan_trials(cell, a.draft.task.name, n, seed, time_limit, corners)
        self.report = rep
        a.view.set_trials(live_robot(cell.task_robot(a.draft.task.name)), rep)
        rows = ['<div data-trials="done" style="font-size:0.85em">',
                f'<p data-summary="trials"><b>{html.escape(rep.summary())}</b></p>']
        if rep.blocked:
            rows.append(f'<p style="color:#c92a2a">{html.escape(rep.blocked)}</p>')
        rows.append('<table style="border-collapse: collapse; width: 100%"><tr><th>#</th><th>target [m]</th>'
                    '<th></th><th>approach / retract</th><th>ms</th></tr>')
        for k, t in enumerate(rep.trials):
            color = "#2b8a3e" if t.success else "#c92a2a"
            what = f"{t.approach} / {t.retract}" if t.success else t.reason
            rows.append(f'<tr><td>{k + 1}</td><td>{fmt(t.position, 3)}</td>'
                        f'<td style="color:{color}">{"✔" if t.success else "✘"}</td>'
                        f'<td style="color:{color}">{html.escape(what)}</td><td>{t.seconds * 1000:.0f}</td></tr>')
        rows.append("</table></div>")
        self.result.content = "".join(rows)
        with a.quiet():
            self.show.options = ("-",) + tuple(str(k + 1) for k, t in enumerate(rep.trials) if t.success)
            self.show.value = "-"
        if rep.blocked:  # show where: the blocked configuration with its colliding spheres in red
            q = a.draft.task.initial if rep.blocked.startswith("initial") else a.draft.task.final
            a.show_q(q, indicators(cell, a.draft.task.name, np.asarray(q)).bad_spheres)

    def pose(self) -> None:
        """The robot along the chosen trial's approach (0 → 1) and retract (1 → 2 is not shown: the retract path
        is drawn in orange)."""
        a = self.app
        if self.report is None or self.show.value == "-":
            a.show_q(a.draft.task.initial)
            return
        t = self.report.trials[int(self.show.value) - 1]
        P = np.asarray(t.approach_path)
        k = int(round(float(self.along.value) * (len(P) - 1)))
        a.show_q(P[k])

    def enter(self) -> None:
        self.app.show_q(self.app.draft.task.initial)
        self.app.view.show_group("/trials", True)

    def leave(self) -> None:
        self.app.view.show_group("/trials", False)


# --------------------------------------------------------------------------------------------------


class GenerateStep(Step):
    name = "generate"

    def build(self) -> None:
        a = self.app
        self.file = self.gui.add_text("Cell file", "cell.toml", hint="written inside the output directory")
        self.workers = self.gui.add_number("Workers", 1, min=1, max=64, step=1)
        self.time = self.gui.add_number("Grid OMPL time [s]", 2.0, min=0.01, step=0.1)
        self.attempts = self.gui.add_number("Grid OMPL attempts", 5, min=1, step=1)
        self.all = self.gui.add_checkbox("All tasks of the cell", False)
        self.out = self.gui.add_markdown("")
        self.go = self.gui.add_button("Generate")
        self.bar = self.gui.add_progress_bar(0.0, visible=False)
        self.result = self.gui.add_html("")

        @self.go.on_click
        @a.callback
        def _(_):
            a.out.path(self.file.value)  # refuses a path outside the output directory before anything runs
            w, att = self.workers.value, self.attempts.value
            a.run_background("generating", self.run, a.draft.copy(), self.file.value.strip(), int(w),
                             float(self.time.value), int(att), bool(self.all.value))

    def enter(self) -> None:
        a = self.app
        if not self.file.value or self.file.value == "cell.toml":
            with a.quiet():
                self.file.value = f"{a.draft.name}.toml"
        self.out.content = f"Output directory: `{a.out.root}`"
        a.show_q(a.draft.task.initial)

    def run(self, draft, file_name, workers, time_limit, attempts, all_tasks) -> None:
        from jaxplan.setup_app.generate import generate, grid_params

        a = self.app
        self.bar.visible = True
        self.bar.value = 0.0
        self.result.content = ""

        def progress(phase: str, done: int, total: int, info: dict) -> None:
            frac = {"ik": 0.05, "batch": 0.25, "ompl": 0.25 + 0.55 * done / max(total, 1), "verify": 0.9,
                    "recording": 0.95}.get(phase, 0.5)
            self.bar.value = 100.0 * frac
            task = info.get("task", "")
            a.set_status("info", f"{phase} {done}/{total}" + (f" (task {task})" if task else ""))

        res = generate(draft, a.out, file_name, all_tasks=all_tasks, params=grid_params(time_limit, attempts),
                       workers=workers, progress=progress)
        self.bar.value = 100.0
        rows = [f'<div data-generated="done" style="font-size:0.85em"><p>Cell file: <code>{html.escape(str(res.cell_file))}'
                "</code></p>"]
        for name, p in res.grids.items():
            c = ", ".join(f"{k} {v}" for k, v in res.counts[name].items() if v)
            again = " (unchanged, reused)" if name in res.reused else ""
            rows.append(f"<p>Grid of task <b>{html.escape(name)}</b>{again}: <code>{html.escape(str(p))}</code> "
                        f"({html.escape(c)})</p>")
        if res.recording is not None:
            rows.append(f"<p>Recording: <code>{html.escape(str(res.recording))}</code> "
                        f"(<code>rerun {html.escape(str(res.recording))}</code>)</p>")
        rows.append(f"<p>{res.seconds:.1f} s</p></div>")
        self.result.content = "".join(rows)
        a.set_status("ok", f"generated: {res.cell_file}")


STEP_CLASSES = (RobotStep, ConstraintsStep, ConfigurationsStep, WorkspaceStep, TestStep, GenerateStep)

__all__ = ["STEP_CLASSES", "ConfigurationsStep", "ConstraintsStep", "GenerateStep", "RobotStep", "Step", "TestStep",
           "WorkspaceStep", "fmt", "rows_html"]
