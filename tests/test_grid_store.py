"""Saving a grid replaces only what is a grid (or nothing): a folder of other files given as the output is
refused and left as it was."""

import numpy as np
import pytest

from jaxplan.errors import GridFileError
from jaxplan.grid import CellGrid, GridParams

from conftest import SMALL


def tiny_grid(name: str = "tiny") -> CellGrid:
    """A two-cell grid of zeros (storage only: nothing was planned)."""
    m, dof, t = 2, 6, 3
    z = np.zeros
    return CellGrid(name=name, spec=SMALL, robot_name="ur10", robot_hash="0" * 64,
                    params={"grid": GridParams().to_dict()}, poses=np.tile(np.eye(4, dtype=np.float32), (m, 1, 1)),
                    q=z((m, dof), np.float32),
                    status=z(m, np.int8), approach=z((m, t, dof), np.float32), approach_len=z(m, np.int32),
                    retract=z((m, t, dof), np.float32), retract_len=z(m, np.int32), plan_time=z((m, 2), np.float32),
                    path_length=z((m, 2), np.float32), source=z((m, 2), np.int8), aabb=z((m, 2, 8, 6), np.float32))


def listing(d):
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


def test_saving_over_a_folder_of_other_files_is_refused_and_leaves_it_untouched(tmp_path):
    """``jaxplan grid --out DIR`` with DIR an existing folder of other grids and files used to delete them all."""
    folder = tmp_path / "grids"
    tiny_grid("a").save(folder / "a")  # another grid inside the folder
    (folder / "notes.txt").write_text("keep me")
    before = listing(tmp_path)
    with pytest.raises(GridFileError, match=r"'.*grids' is not a grid directory .*left untouched"):
        tiny_grid("b").save(folder)
    assert listing(tmp_path) == before  # nothing deleted, nothing written (no temporary left beside it)
    assert (folder / "notes.txt").read_text() == "keep me"
    assert CellGrid.load(folder / "a").name == "a"


def test_saving_over_a_file_is_refused(tmp_path):
    f = tmp_path / "g"
    f.write_text("not a grid")
    with pytest.raises(GridFileError, match=r"is not a grid directory"):
        tiny_grid().save(f)
    assert f.read_text() == "not a grid" and listing(tmp_path) == ["g"]


def test_saving_replaces_a_stored_grid_or_an_empty_directory(tmp_path):
    out = tiny_grid("old").save(tmp_path / "g")
    assert tiny_grid("new").save(out) == out
    assert CellGrid.load(out).name == "new"
    empty = tmp_path / "empty"
    empty.mkdir()
    tiny_grid("e").save(empty)
    assert CellGrid.load(empty).name == "e"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
