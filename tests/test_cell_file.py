"""`jaxplan.cell_file`: written cell files load back to the same cell."""

import math
import tomllib

import numpy as np
import pytest

import jaxplan
from jaxplan.cell_file import cell_to_dict, dumps_cell, write_cell
from jaxplan.description import robots_dir
from jaxplan.errors import CellError

CELLS = [robots_dir() / "ur10" / "cells" / "thesis_cell.toml", robots_dir() / "fanuc_m20ia20m" / "cells" / "thesis_cell.toml"]


@pytest.mark.parametrize("path", CELLS, ids=lambda p: p.parent.parent.name)
def test_shipped_cell_round_trips(path, tmp_path):
    cell = jaxplan.load_cell(path)
    out = write_cell(cell, tmp_path / "cell.toml")
    again = jaxplan.load_cell(out)
    assert again.name == cell.name
    assert list(again.tasks) == list(cell.tasks)
    for name, task in cell.tasks.items():
        assert again.tasks[name] == task  # regions, steps, geometry, configurations, restrictions
        assert again.fingerprint(name) == cell.fingerprint(name)  # what a grid of the task depends on
    assert [(o.name, o.kind) for o in again.environment] == [(o.name, o.kind) for o in cell.environment]
    assert again.environment_digest() == cell.environment_digest()
    np.testing.assert_allclose(again.T_cell_base, cell.T_cell_base, atol=1e-12)
    assert again.robot.model_hash == cell.robot.model_hash
    # Written twice, the same text (deterministic).
    assert write_cell(again, tmp_path / "again.toml").read_text() == out.read_text()


def test_mount_yaw_and_mesh_paths(tmp_path):
    d = cell_to_dict(jaxplan.load_cell(CELLS[0]))
    d["mount"] = {"xyz": [0.1, -0.2, 0.6], "yaw": 0.3}
    d["task"] = [d["task"][0]]
    cell = jaxplan.load_cell(write_cell(d, tmp_path / "a.toml"))
    assert cell_to_dict(cell)["mount"]["yaw"] == pytest.approx(0.3, abs=1e-12)
    # A mesh inside the written file's directory is named relative to it, one outside by its absolute path.
    (tmp_path / "meshes").mkdir()
    mesh = next(o for o in cell.environment if o.kind == "mesh")
    local = tmp_path / "meshes" / "bin.stl"
    local.write_bytes(open(mesh.params["file"], "rb").read())
    d2 = cell_to_dict(cell, tmp_path)
    assert next(o for o in d2["object"] if o["type"] == "mesh")["file"] == mesh.params["file"]
    next(o for o in d2["object"] if o["type"] == "mesh")["file"] = "meshes/bin.stl"
    cell2 = jaxplan.load_cell(write_cell(d2, tmp_path / "b.toml"))
    assert next(o for o in cell_to_dict(cell2, tmp_path)["object"] if o["type"] == "mesh")["file"] == "meshes/bin.stl"


def test_text_is_toml_with_quoted_keys_and_strings():
    text = dumps_cell({"name": 'a "cell" é', "robot": "ur10", "task": [{"name": "t", "restrictions": {"odd joint": [0.0, 1.0]},
                                                                       "region": [{"name": "r\n2"}]}]})
    data = tomllib.loads(text)
    assert data["name"] == 'a "cell" é'
    assert data["task"][0]["restrictions"] == {"odd joint": [0.0, 1.0]}
    assert data["task"][0]["region"][0]["name"] == "r\n2"


@pytest.mark.parametrize("value, what", [(math.inf, "finite numbers only"), (object(), "cannot be written")])
def test_unwritable_values_are_refused(value, what):
    with pytest.raises(CellError, match=what):
        dumps_cell({"name": "c", "robot": "ur10", "mount": {"yaw": value}})


def test_a_region_at_the_default_values_is_written_whole(tmp_path):
    """A file's region must give every field its shape needs (`jaxplan.workspace.SHAPE_FIELDS`): a cylinder
    centred at the origin was written without its centre and did not load back."""
    import dataclasses

    from jaxplan.workspace import Region

    cell = jaxplan.load_cell(CELLS[0])
    name, task = next(iter(cell.tasks.items()))
    cyl = Region(name="round", shape="cylinder", center=(0.0, 0.0, 0.0), radius=0.3, min=(0.0, 0.0, 0.1),
                 max=(0.0, 0.0, 0.3))
    ws = dataclasses.replace(task.workspace, regions=(cyl,))
    cell = dataclasses.replace(cell, tasks={**cell.tasks, name: dataclasses.replace(task, workspace=ws)})
    again = jaxplan.load_cell(write_cell(cell, tmp_path / "cell.toml"))
    assert again.tasks[name].workspace.region_list() == (cyl,)
