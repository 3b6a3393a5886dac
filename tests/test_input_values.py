"""Input values: every number of robot.toml, spheres.toml, end_effector.toml, workspace.toml and cell files is a TOML
integer or float (never a boolean, never a numeric string), the workspace frame is checked, the URDF's joints and
collision meshes are checked at load time, and grids and pick planners refuse arm links without collision spheres.
All quick: loading files only, no grid is computed."""

from __future__ import annotations

import re
import shutil

import pytest

import jaxplan
from conftest import ROBOTS, copy_robot as _copy, edit
from jaxplan.description import links_without_spheres, robots_dir
from jaxplan.workspace import WorkspaceSpec

ROBOTS_DIR = robots_dir()
BOOL = "expected a number, not a boolean"
STRING = "expected a number, not a string (write it without quotes)"


def copy_robot(tmp_path, name, meshes=True):
    """A copy of the robot with its meshes linked (``meshes=False``: none at all)."""
    if meshes:
        return _copy(tmp_path, name, link_meshes=True)
    return _copy(tmp_path, name, ignore=shutil.ignore_patterns("meshes"))


def message(error, fn, *args):
    with pytest.raises(error) as e:
        fn(*args)
    return str(e.value)


# ---------------------------------------------------------------- 1. numbers: robot.toml, spheres, end effector
@pytest.mark.parametrize(
    "name, file, old, new, field, value, problem",
    [
        ("ur10", "robot.toml", "initial = [-2.149,", "initial = [true,", "configurations.initial[0]", "True", BOOL),
        ("ur10", "robot.toml", "initial = [-2.149,", 'initial = ["-2.149",', "configurations.initial[0]", "'-2.149'",
         STRING),
        ("ur10", "robot.toml", "d1 = 0.1273", 'd1 = "0.1273"', "ik.d1", "'0.1273'", STRING),
        ("ur10", "robot.toml", "d1 = 0.1273", "d1 = true", "ik.d1", "True", BOOL),
        ("ur10", "robot.toml", "elbow_joint = [0.0, 2.9]", 'elbow_joint = ["0", "2.9"]', "restrictions.elbow_joint[0]",
         "'0'", STRING),
        ("ur10", "robot.toml", "acceleration = [1.4,", "acceleration = [true,", "limits.acceleration[0]", "True", BOOL),
        ("ur10", "robot.toml", "[collision]\n", "[collision]\nmargin = true\n", "collision.margin", "True", BOOL),
        ("fanuc_m20ia20m", "robot.toml", "joint_offsets = [0.0,", "joint_offsets = [false,", "ik.joint_offsets[0]",
         "False", BOOL),
        ("fanuc_m20ia20m", "robot.toml", "lower = -3.2288591161895095", 'lower = "-3.2288591161895095"',
         "limits.coupled[0].lower", "'-3.2288591161895095'", STRING),
        ("xarm6", "spheres.toml", "radius = 0.0340", "radius = true", "sphere #0: radius", "True", BOOL),
        ("xarm6", "spheres.toml", "center = [-0.0640,", 'center = ["-0.0640",', "sphere #0 center[0]", "'-0.0640'",
         STRING),
        ("ur10", "spheres.toml", "coverage_bound_m = 0.0", "coverage_bound_m = false", "coverage_bound_m", "False",
         "must be a number >= 0"),  # the loader's message for every bad bound (tests/test_spheres.py)
    ],
    ids=["initial-bool", "initial-string", "ik-string", "ik-bool", "restriction-strings", "acceleration-bool",
         "margin-bool", "opw-offsets-bool", "coupled-string", "radius-bool", "center-string", "bound-bool"],
)
def test_robot_numbers_are_toml_numbers(tmp_path, name, file, old, new, field, value, problem):
    d = copy_robot(tmp_path, name)
    f = d / file
    text = f.read_text()
    assert old in text
    f.write_text(text.replace(old, new, 1))
    msg = message(jaxplan.RobotDescriptionError, jaxplan.load_robot, d)
    assert f"'{f}'" in msg and f"{field} = {value}: {problem}" in msg, msg


@pytest.mark.parametrize(
    "old, new, field, value",
    [
        ("grasp_depth = 0.025", "grasp_depth = true", "grasp_depth", "True"),
        ("xyz = [0.0, 0.0, 0.145]", 'xyz = [0.0, 0.0, "0.145"]', "tcp.xyz[2]", "'0.145'"),
    ],
)
def test_end_effector_numbers_are_toml_numbers(tmp_path, old, new, field, value):
    d = copy_robot(tmp_path, "xarm6")
    ee = d.parent / "end_effectors" / "parallel_gripper" / "end_effector.toml"
    edit(ee, old, new)
    msg = message(jaxplan.RobotDescriptionError, jaxplan.load_robot, d)
    f = d / "../end_effectors/parallel_gripper/end_effector.toml"  # as robot.toml's end_effector.path names it
    assert msg.startswith(f"'{f}': {field} = {value}: expected a number, not a "), msg


def test_wrong_length_is_named(tmp_path):
    d = copy_robot(tmp_path, "ur10")
    edit(d / "robot.toml", "elbow_joint = [0.0, 2.9]", "elbow_joint = [0.0]")
    msg = message(jaxplan.RobotDescriptionError, jaxplan.load_robot, d)
    assert msg == f"'{d / 'robot.toml'}': restrictions.elbow_joint = [0.0]: expected 2 numbers, got 1"


# ---------------------------------------------------------------- 1. numbers: workspace.toml
WS = 'name = "w"\nframe = "base_link"\nmin = [0.2, -0.8, 0.0]\nmax = [0.5, -0.5, 0.3]\nstep_xy = 0.07\nstep_z = 0.14\n'


@pytest.mark.parametrize(
    "old, new, field, value, problem",
    [
        ("step_z = 0.14", "step_z = true", "step_z", "True", BOOL),
        ("step_xy = 0.07", 'step_xy = "0.07"', "step_xy", "'0.07'", STRING),
        ("min = [0.2,", "min = [true,", "min[0]", "True", BOOL),
        ("step_z = 0.14", "step_z = 0.14\nyaw_offset = false", "yaw_offset", "False", BOOL),
        ("min = [0.2, -0.8, 0.0]\nmax = [0.5, -0.5, 0.3]\nstep_xy = 0.07\nstep_z = 0.14\n",  # regions, no single one
         'step_xy = 0.07\nstep_z = 0.14\n[[region]]\nname = "r"\nshape = "sphere"\ncenter = [0.4, -0.6, 0.2]\n'
         'radius = true\n', "region[0].radius", "True", BOOL),
    ],
)
def test_workspace_numbers_are_toml_numbers(tmp_path, old, new, field, value, problem):
    p = tmp_path / "workspace.toml"
    assert old in WS
    p.write_text(WS.replace(old, new))
    msg = message(jaxplan.WorkspaceError, WorkspaceSpec.from_toml, p)
    assert msg == f"workspace file '{p}': {field} = {value}: {problem}", msg


def test_workspace_bool_step_rejected_in_code():
    with pytest.raises(jaxplan.WorkspaceError, match=r"step_z must be > 0, got True"):
        WorkspaceSpec(name="w", step_z=True)
    with pytest.raises(jaxplan.WorkspaceError, match=r"needs radius > 0, got True"):
        WorkspaceSpec(name="w", shape="sphere", radius=True)


# ---------------------------------------------------------------- 2. workspace frame
def test_workspace_frame_is_checked(tmp_path):
    p = tmp_path / "workspace.toml"
    p.write_text(WS.replace('frame = "base_link"', 'frame = "world"'))
    msg = message(jaxplan.WorkspaceError, WorkspaceSpec.from_toml, p)
    assert msg.startswith(f"workspace file '{p}': workspace 'w': frame = 'world': unknown frame; allowed ['base_link']")
    with pytest.raises(jaxplan.WorkspaceError, match=r"frame = 'tool0': unknown frame"):
        WorkspaceSpec(name="w", frame="tool0")
    p.write_text(WS)
    assert WorkspaceSpec.from_toml(p).frame == "base_link"
    for name in ROBOTS:  # the shipped default workspaces
        assert jaxplan.default_workspace(name).frame == "base_link"


# ---------------------------------------------------------------- 1. numbers: cell files
CELL = """name = "c"
robot = "ur10"

[[task]]
name = "pick"
step_xy = 0.07
initial = [-2.149, -2.25, 1.82, -1.1407963267948966, -1.5707963267948966, -2.149]
object = { diameter = 0.06, height = 0.1 }

[[task.region]]
shape = "cylinder"
center = [0.4, -0.6, 0.0]
radius = 0.1
min = [0.0, 0.0, 0.0]
max = [0.0, 0.0, 0.2]
"""


@pytest.mark.parametrize(
    "old, new, field, value, problem",
    [
        ("initial = [-2.149,", "initial = [true,", "task 'pick'.initial[0]", "True", BOOL),
        ("initial = [-2.149,", 'initial = ["0.99",', "task 'pick'.initial[0]", "'0.99'", STRING),
        ("step_xy = 0.07", "step_xy = true", "task 'pick'.step_xy", "True", BOOL),
        ("diameter = 0.06", 'diameter = "0.06"', "task 'pick'.object.diameter", "'0.06'", STRING),
        ("radius = 0.1", "radius = true", "task 'pick'.region[0].radius", "True", BOOL),
        ("center = [0.4,", "center = [false,", "task 'pick'.region[0].center[0]", "False", BOOL),
        ('robot = "ur10"\n', 'robot = "ur10"\n[mount]\nyaw = true\n', "mount.yaw", "True", BOOL),
    ],
)
def test_cell_numbers_are_toml_numbers(tmp_path, old, new, field, value, problem):
    f = tmp_path / "cell.toml"
    assert old in CELL
    f.write_text(CELL.replace(old, new))
    msg = message(jaxplan.CellError, jaxplan.load_cell, f)
    assert msg == f"'{f}': {field} = {value}: {problem}", msg


# ---------------------------------------------------------------- 3. URDF: collision meshes and joints at load time
def test_missing_collision_mesh_is_named_at_load_time(tmp_path):
    d = copy_robot(tmp_path, "ur10", meshes=False)
    (d / "meshes").mkdir()
    for m in (ROBOTS_DIR / "ur10" / "meshes").iterdir():
        if m.name != "forearm.stl":
            (d / "meshes" / m.name).symlink_to(m)
    msg = message(jaxplan.RobotDescriptionError, jaxplan.load_robot, d)
    assert msg == (f"'{d / 'ur10.urdf'}': link 'forearm_link': collision mesh = 'meshes/forearm.stl': file not found "
                   f"({d / 'meshes' / 'forearm.stl'})")
    with pytest.raises(jaxplan.RobotDescriptionError, match=re.escape("link 'forearm_link': collision mesh")):
        jaxplan.load_robot(d / "ur10.urdf", tool_link="tool0")  # a bare URDF too


def test_joint_with_unknown_parent_link_is_named(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "xarm6.urdf", '<parent link="link3"/>', '<parent link="lnk3"/>')
    msg = message(jaxplan.RobotDescriptionError, jaxplan.load_robot, d)
    assert msg.startswith(f"'{d / 'xarm6.urdf'}': joint 'joint4': parent link = 'lnk3': not a link of the URDF; "
                          "links are ["), msg
    assert "tool_link" not in msg


# ---------------------------------------------------------------- 4. arm links without collision spheres
def test_shipped_robots_have_spheres_on_every_link_with_geometry():
    for name in ROBOTS:
        assert links_without_spheres(jaxplan.load_robot(name)) == [], name


def test_robot_without_spheres_loads_but_gets_no_grid_and_no_planner(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", 'spheres = "spheres.toml"\n', "")
    robot = jaxplan.load_robot(d)  # loading stays possible (to look at it, to fit its spheres)
    assert robot.num_spheres > 0 and all(robot.link_names[i] == "gripper" for i in robot.sphere_link)
    links = ["link_base", "link1", "link2", "link3", "link4", "link5", "link6"]
    assert links_without_spheres(robot) == links
    spec = WorkspaceSpec(name="w", min=(0.2, -0.4, 0.1), max=(0.2, -0.4, 0.1))
    msg = message(jaxplan.RobotDescriptionError, jaxplan.compute_grid, robot, spec)
    assert msg == (f"'{d / 'robot.toml'}': robot 'xarm6': links {links} have collision geometry in the URDF but no "
                   "collision sphere, so a grid computed for it would not check them against obstacles or the rest of "
                   f"the arm; fit them with `python scripts/fit_spheres.py --robot {d}`, which writes spheres.toml, "
                   'and name it in robot.toml: spheres = "spheres.toml"'), msg
    # refused before the grid is looked at
    with pytest.raises(jaxplan.RobotDescriptionError, match=r"so the pick planner would not check them"):
        jaxplan.PickPlanner(robot, None)


def test_bare_urdf_robot_gets_no_grid():
    robot = jaxplan.load_robot(ROBOTS_DIR / "ur10" / "ur10.urdf", tool_link="tool0")
    spec = WorkspaceSpec(name="w", min=(0.4, -0.6, 0.1), max=(0.4, -0.6, 0.1))
    msg = message(jaxplan.RobotDescriptionError, jaxplan.compute_grid, robot, spec)
    assert "links ['base_link_inertia', 'shoulder_link'," in msg
    assert "robot.toml names spheres = 'spheres.toml': load the robot by its robot.toml, not by its bare URDF" in msg
