"""Loading robots by name and path, and clear errors for bad robot data."""


import numpy as np
import pytest

import jaxplan
from conftest import copy_robot
from jaxplan.description import robots_dir

ROBOTS_DIR = robots_dir()


def test_load_by_name_and_path(ur10):
    by_dir = jaxplan.load_robot(ROBOTS_DIR / "ur10")
    by_file = jaxplan.load_robot(ROBOTS_DIR / "ur10" / "robot.toml")
    assert by_dir.model_hash == by_file.model_hash == ur10.model_hash
    assert ur10.dof == 6 and ur10.num_spheres <= 64
    assert ur10.joint_names[0] == "shoulder_pan_joint"
    assert len(ur10.self_pairs[0]) > 0


def test_bare_urdf_loads_without_spheres():
    r = jaxplan.load_robot(ROBOTS_DIR / "ur10" / "ur10.urdf", tool_link="tool0")
    assert r.num_spheres == 0 and r.ik_family == "numeric" and r.dof == 6


def test_unknown_robot_name():
    with pytest.raises(ValueError, match=r"unknown robot 'ur11'.*ur10"):
        jaxplan.load_robot("ur11")


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'/><joint name='j' type='revolute'>")
    with pytest.raises(ValueError, match=r"malformed URDF .*bad.urdf"):
        jaxplan.load_robot(bad)


def test_unknown_tool_link():
    with pytest.raises(ValueError, match=r"ur10.urdf': tool_link = 'gripper': not a link of the URDF"):
        jaxplan.load_robot(ROBOTS_DIR / "ur10" / "ur10.urdf", tool_link="gripper")


def _copy_robot(tmp_path):
    return copy_robot(tmp_path, "ur10")


@pytest.mark.parametrize(
    "text, message",
    [
        ('[[sphere]]\nlink = "nope"\ncenter = [0, 0, 0]\nradius = 0.1\n', r"sphere #0: link = 'nope': unknown link"),
        ('[[sphere]]\nlink = "forearm_link"\ncenter = [0, 0]\nradius = 0.1\n', r"expected 3 numbers"),
        ('[[sphere]]\nlink = "forearm_link"\ncenter = [0, 0, 0]\nradius = -0.1\n', r"radius must be positive"),
        ('[[sphere]]\nlink = "forearm_link"\ncenter = [0, 0, 0]\nradius = 0.1\ncolor = 1\n', r"keys must be"),
        ("[[sphere]\n", r"malformed sphere file"),
    ],
)
def test_bad_sphere_files_fail_loudly(tmp_path, text, message):
    d = _copy_robot(tmp_path)
    (d / "spheres.toml").write_text(text)
    with pytest.raises(ValueError, match=message):
        jaxplan.load_robot(d)


def test_bad_restriction_is_named(tmp_path):
    d = _copy_robot(tmp_path)
    text = (d / "robot.toml").read_text()
    text = text.replace("[restrictions]", "[restrictions]\nwrist_9_joint = [0.0, 1.0]")
    (d / "robot.toml").write_text(text)
    with pytest.raises(ValueError, match=r"unknown joint 'wrist_9_joint'"):
        jaxplan.load_robot(d)


def test_restrictions_inside_limits(robot):
    lo, hi = np.asarray(robot.restrict_lower), np.asarray(robot.restrict_upper)
    assert np.all(lo >= np.asarray(robot.lower) - 1e-6) and np.all(hi <= np.asarray(robot.upper) + 1e-6)
    assert np.all((np.asarray(robot.q_initial) >= lo - 1e-6) & (np.asarray(robot.q_initial) <= hi + 1e-6))
    assert np.all((np.asarray(robot.q_final) >= lo - 1e-6) & (np.asarray(robot.q_final) <= hi + 1e-6))


def test_urdf_tree_is_cached_so_a_second_process_skips_torch(tmp_path):
    """A second process loads the robot from the URDF-tree cache without importing torch (start-up time) and
    gets the same robot; a corrupt cache entry is parsed again."""
    import os
    import subprocess
    import sys

    code = ("import sys, jaxplan; r = jaxplan.load_robot('ur10'); "
            "print(r.model_hash, 'torch' in sys.modules, 'pytorch_kinematics' in sys.modules)")
    env = dict(os.environ, JAXPLAN_CACHE_DIR=str(tmp_path))

    def run():
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
        return out.stdout.split()

    first = run()
    (entry,) = list((tmp_path / "urdf").glob("*.json"))
    second = run()
    assert second[0] == first[0] and second[1:] == ["False", "False"]
    entry.write_text("{not json")
    third = run()
    assert third[0] == first[0] and third[2] == "True"  # parsed again
