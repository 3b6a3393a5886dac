"""scripts/make_gripper.py: the shipped gripper mesh is what its [dimensions] give, and a malformed table fails
with the file, the field and the value."""

from __future__ import annotations

import importlib
import shutil
import sys
from pathlib import Path

import pytest

import jaxplan
from jaxplan.description import robots_dir

ROOT = Path(__file__).resolve().parent.parent
GRIPPER = robots_dir() / "end_effectors" / "parallel_gripper"


@pytest.fixture(scope="module")
def make_gripper():
    scripts = str(ROOT / "scripts")
    if scripts not in sys.path:
        sys.path.insert(0, scripts)
    return importlib.import_module("make_gripper")


def test_the_shipped_mesh_is_the_one_its_dimensions_make(make_gripper, tmp_path):
    d = tmp_path / "parallel_gripper"
    shutil.copytree(GRIPPER, d)
    (d / "parallel_gripper.stl").unlink()
    assert make_gripper.main(make_gripper.Args(gripper=d)) == 0
    assert (d / "parallel_gripper.stl").read_bytes() == (GRIPPER / "parallel_gripper.stl").read_bytes()


@pytest.mark.parametrize("edit, message", [
    (("opening = 0.110", "opening = \"0.110\""), r"dimensions\.opening = '0\.110': expected a number, not a string"),
    (("opening = 0.110", "opening = -0.110"), r"dimensions\.opening = -0\.11: lengths must be > 0"),
    (("body = [0.100, 0.060, 0.080]", "body = [0.100, 0.060]"), r"dimensions\.body = \[0\.1, 0\.06\]: expected 3"),
    (("pad_height = 0.050", "pad_heigth = 0.050"), r"dimensions\.pad_heigth: unknown key"),
    (("cylinder_sections = 32", "cylinder_sections = 2"), r"dimensions\.cylinder_sections = 2: expected an integer"),
    (("xyz = [0.0, 0.0, 0.145]", "xyz = [0.0, 0.0, 0.150]"), r"tcp\.xyz = \[0\.0, 0\.0, 0\.15\]: does not match"),
])
def test_a_malformed_gripper_file_names_the_field(make_gripper, tmp_path, edit, message):
    d = tmp_path / "parallel_gripper"
    shutil.copytree(GRIPPER, d)
    f = d / "end_effector.toml"
    text = f.read_text()
    assert edit[0] in text
    f.write_text(text.replace(edit[0], edit[1]))
    before = (d / "parallel_gripper.stl").read_bytes()
    with pytest.raises(jaxplan.RobotDescriptionError, match=rf"end_effector\.toml': {message}"):
        make_gripper.main(make_gripper.Args(gripper=d))
    assert (d / "parallel_gripper.stl").read_bytes() == before  # nothing written
