"""Malformed robot descriptions fail at load time with a message naming the file, the field and the value."""

from __future__ import annotations

import re

import pytest

import jaxplan
from conftest import copy_robot as _copy, edit
from jaxplan.description import robots_dir

ROBOTS_DIR = robots_dir()

UR10_IK = 'family = "ur"\nd1 = 0.1273\na2 = -0.612\na3 = -0.5723\nd4 = 0.163941\nd5 = 0.1157\nd6 = 0.0922\n'
FANUC_IK = (
    'family = "opw"\na1 = 0.15\na2 = -0.15\nb = 0.0\nc1 = 0.525\nc2 = 0.79\nc3 = 0.86\nc4 = 0.10\n'
    "joint_offsets = [0.0, 0.0, -1.5707963267948966, 0.0, 0.0, 3.141592653589793]\n"
    "joint_sign_corrections = [1, 1, -1, -1, -1, -1]\n"
)


def copy_robot(tmp_path, name):
    """A copy of the robot whose meshes are a link to the shipped ones (the loader checks that they exist)."""
    return _copy(tmp_path, name, link_meshes=True)


def set_ik(d, body):
    """Replace the whole [ik] table of d/robot.toml by ``body``."""
    text = (d / "robot.toml").read_text()
    start = text.index("[ik]\n")
    end = text.index("\n[", start + 1)
    (d / "robot.toml").write_text(text[:start] + "[ik]\n" + body + text[end:])


def raises(d, *parts):
    """load_robot(d) raises RobotDescriptionError whose message contains ``parts`` in this order."""
    pattern = ".*".join(re.escape(p) for p in parts)
    with pytest.raises(jaxplan.RobotDescriptionError, match=pattern) as e:
        jaxplan.load_robot(d)
    return str(e.value)


def toml_of(d):
    return f"'{d / 'robot.toml'}'"


# ---------------------------------------------------------------- tool link
@pytest.mark.parametrize("name", ["xarm6", "ur10"])
def test_missing_tool_link(tmp_path, name):
    d = copy_robot(tmp_path, name)
    edit(d / "robot.toml", 'tool_link = "tool0"', 'tool_link = "gripper_tip"')
    raises(d, toml_of(d), ": tool_link = 'gripper_tip': not a link of the URDF",
           f"'{d / (name + '.urdf')}'", "links are [", "'tool0'")


def test_missing_tool_link_bare_urdf():
    urdf = ROBOTS_DIR / "xarm6" / "xarm6.urdf"
    with pytest.raises(jaxplan.RobotDescriptionError,
                       match=re.escape(f"'{urdf}': tool_link = 'gripper': not a link of the URDF")):
        jaxplan.load_robot(urdf, tool_link="gripper")


# ---------------------------------------------------------------- spheres
def test_sphere_on_unknown_link(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    text = (d / "spheres.toml").read_text()
    i = text.index('link = "link_base"')  # the first sphere
    (d / "spheres.toml").write_text(text[:i] + 'link = "link7"' + text[i + len('link = "link_base"'):])
    raises(d, f"sphere file '{d / 'spheres.toml'}', sphere #0: link = 'link7': unknown link", "links are [")


def test_sphere_with_bad_radius(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    (d / "spheres.toml").write_text('[[sphere]]\nlink = "link2"\ncenter = [0, 0, 0]\nradius = -0.02\n')
    raises(d, f"sphere file '{d / 'spheres.toml'}', sphere #0: radius = -0.02: radius must be positive")


# ---------------------------------------------------------------- IK family
def test_unknown_ik_family(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", 'family = "numeric"', 'family = "ikfast"')
    raises(d, toml_of(d), ": ik.family = 'ikfast': unknown IK family; known ('ur', 'opw', 'numeric')")


def test_ur_family_on_xarm6_default_frames_missing(tmp_path):
    """The UR solver's default frames do not exist on the xArm6."""
    d = copy_robot(tmp_path, "xarm6")
    set_ik(d, UR10_IK)
    raises(d, toml_of(d), ": ik.base_frame = 'base_link_inertia' (the default of family 'ur'): not a link of the chain")


@pytest.mark.parametrize(
    "name, body, family",
    [
        ("xarm6", UR10_IK + 'base_frame = "base_link"\ntip_frame = "link6"\n', "ur"),
        ("xarm6", FANUC_IK + 'base_frame = "base_link"\ntip_frame = "link6"\n', "opw"),
        ("fanuc_m20ia20m", UR10_IK + 'base_frame = "base_link"\ntip_frame = "link_6"\n', "ur"),
        ("ur10", UR10_IK.replace("a2 = -0.612", "a2 = -0.5"), "ur"),  # right family, wrong length
        ("fanuc_m20ia20m", FANUC_IK.replace("c3 = 0.86", "c3 = 0.835"), "opw"),  # the standard M-20iA forearm
    ],
    ids=["ur-on-xarm6", "opw-on-xarm6", "ur-on-fanuc", "ur10-wrong-a2", "fanuc-wrong-c3"],
)
def test_ik_family_that_does_not_fit_the_kinematics(tmp_path, name, body, family):
    d = copy_robot(tmp_path, name)
    set_ik(d, body)
    msg = raises(d, toml_of(d), f": ik.family = '{family}': the family's closed form does not fit this robot's "
                 "kinematics", "m /", "rad away from the URDF", f"'{d / (name + '.urdf')}'")
    assert 'family = "numeric"' in msg


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m"])
def test_shipped_analytic_families_fit(name):
    r = jaxplan.load_robot(name)
    assert r.ik_family in ("ur", "opw") and r.ik_params is not None


def test_ik_family_with_missing_parameters(tmp_path):
    d = copy_robot(tmp_path, "ur10")
    set_ik(d, UR10_IK.replace("d5 = 0.1157\n", ""))
    raises(d, toml_of(d), ": ik: family 'ur' needs keys ['d5']")


# ---------------------------------------------------------------- configurations and other fields
@pytest.mark.parametrize("which", ["initial", "final"])
def test_configuration_outside_limits(tmp_path, which):
    d = copy_robot(tmp_path, "xarm6")
    text = (d / "robot.toml").read_text()
    line = next(ln for ln in text.splitlines() if ln.startswith(f"{which} = ["))
    q = [v.strip() for v in line.split("[")[1].rstrip("]").split(",")]
    q[2] = "0.5"  # joint3 upper limit is 0.19198
    edit(d / "robot.toml", line, f"{which} = [{', '.join(q)}]")
    raises(d, toml_of(d), f": configurations.{which} = [", "]: joint3 = 0.5 is outside its limits [-3.927, 0.19198]")


def test_configuration_wrong_length(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", "final = [0.0, ", "final = [")
    raises(d, toml_of(d), ": configurations.final = [", "]: expected 6 numbers, got 5")


def test_restriction_on_unknown_joint(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", "[restrictions]\n", "[restrictions]\njoint7 = [0.0, 1.0]\n")
    raises(d, toml_of(d), ": restrictions: unknown joint 'joint7'; joints are [")


def test_disabled_pair_on_unknown_link(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", '["link4", "link6"],', '["link4", "link7"],')
    raises(d, toml_of(d), ": collision.disabled_pairs[", "] = ['link4', 'link7']: unknown link 'link7'; links are [")


def test_disabled_pair_with_three_links(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", '["link4", "link6"],', '["link4", "link5", "link6"],')
    raises(d, toml_of(d), ": collision.disabled_pairs[", "] = ['link4', 'link5', 'link6']: expected 2 link names")


def test_non_positive_acceleration(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", "acceleration = [20.0, 20.0,", "acceleration = [0.0, 20.0,")
    raises(d, toml_of(d), ": limits.acceleration = [0.0, 20.0", "]: limits must be > 0")


def test_missing_urdf_key(tmp_path):
    d = copy_robot(tmp_path, "xarm6")
    edit(d / "robot.toml", 'urdf = "xarm6.urdf"\n', "")
    raises(d, toml_of(d), ": urdf: missing (required)")
