"""Work cells: the shipped example cells load; mesh obstacles are covered conservatively (coal on the real
meshes never finds contact where the batched checker says free); bad cell files fail with the file, the
field and the value; task grids are computed in the cell and refused when the cell changes; the cell
planner routes targets to their task."""

import re
import shutil
import warnings
from pathlib import Path

import numpy as np
import pytest

import jaxplan
from jaxplan.cell import CellWarning, load_cell
from jaxplan.description import robots_dir
from jaxplan.grid.cells import compute_task_grid, load_task_grid
from jaxplan.mesh_cover import cover_mesh
from jaxplan.workspace import gripper_down

CELLS = sorted(robots_dir().glob("*/cells/*.toml"))


def _copy_cell(tmp_path, robot="ur10"):
    """The example cell of ``robot`` (with its meshes) under tmp_path; returns the cell file."""
    src = robots_dir() / robot / "cells"
    dst = tmp_path / "cells"
    shutil.copytree(src, dst)
    f = dst / "thesis_cell.toml"
    f.write_text(f.read_text().replace(f'robot = "{robot}"', f'robot = "{robots_dir() / robot}"'))
    return f


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert text.count(old) == 1, old
    path.write_text(text.replace(old, new))


def _small_task(path: Path) -> None:
    """Shrink the right-table region to 2 x 2 x 1 positions (fast grids)."""
    _edit(path, "min = [-0.20, -1.05, 0.75]\nmax = [0.60, -0.51, 1.03]", "min = [0.30, -0.75, 0.75]\nmax = [0.37, -0.68, 0.75]")


def test_example_cells_load():
    assert len(CELLS) >= 2
    for f in CELLS:
        cell = load_cell(f)
        assert len(cell.tasks) == 2 and cell.robot.name in f.parts
        kinds = {o.kind for o in cell.environment}
        assert {"box", "cylinder", "capsule", "mesh", "plane"} <= kinds
        assert cell.scene.counts()["box"] > 5
        for t in cell.tasks.values():
            assert len(t.workspace.positions()) > 50


def test_mesh_cover_contains_the_surface():
    import trimesh

    m = trimesh.load(robots_dir() / "ur10" / "cells" / "meshes" / "open_bin.stl", force="mesh")
    c, h, grow = cover_mesh(np.asarray(m.vertices), np.asarray(m.faces), pitch=0.03)
    pts, _ = trimesh.sample.sample_surface(m, 20000, seed=5)
    inside = np.any(np.all(np.abs(pts[:, None] - c[None]) <= h[None] + 1e-9, axis=-1), axis=1)
    assert inside.all()
    assert len(c) <= 12  # a few boxes, not thousands of spheres
    vol = np.prod(2 * h, axis=1).sum()
    assert vol < 3 * m.area * (0.03 + 2 * grow)  # thin walls stay thin


def test_mesh_obstacles_are_conservative_against_coal():
    """No configuration near the bin that coal (robot meshes + gripper vs the bin mesh) finds within the
    robot's margin is called free by the batched checker; the false-hit share is reported."""
    from jaxplan.bench.cell import mesh_false_hits

    cell = load_cell(robots_dir() / "ur10" / "cells" / "thesis_cell.toml")
    (m,) = mesh_false_hits(cell, "left_bin", n_base=200, per=10)
    assert m["within_margin"] > 50 and m["configs"] - m["within_margin"] > 50  # the sample has both
    assert m["within_margin_called_free"] == 0, m
    assert m["false_hit_rate"] < 0.9


def test_bad_cell_files_name_file_field_value(tmp_path):
    f = _copy_cell(tmp_path)
    good = f.read_text()

    def fails(text, *parts):
        f.write_text(text)
        with pytest.raises(jaxplan.CellError, match=".*".join(re.escape(p) for p in parts)):
            load_cell(f)

    fails(good.replace('name = "platform"               # 1.5 x 0.8 x 0.575 m; the robot stands on it\ntype = "box"\n'
                       'center = [0.15, 0.0, 0.2875]',
                       'name = "platform"\ntype = "box"\ncenter = [0.15, 0.0, 0.60]'),
          str(f), "task 'right_table'.initial", "collides with environment object 'platform'")
    fails(good.replace('file = "meshes/open_bin.stl"', 'file = "meshes/missing.stl"'), str(f),
          "object 'storage_bin'.file", "'meshes/missing.stl'", "mesh file not found")
    (f.parent / "meshes" / "broken.stl").write_text("solid nothing\nendsolid\n")
    fails(good.replace('file = "meshes/open_bin.stl"', 'file = "meshes/broken.stl"'), str(f), "'meshes/broken.stl'")
    fails(good.replace('type = "cylinder"', 'type = "cone"', 1), str(f), ".type", "'cone'", "expected one of")
    fails(good.replace("size = [1.00, 0.70, 0.60]", "size = [1.00, -0.70, 0.60]"), "object 'storage_table'.size",
          "every side must be > 0")
    fails(good.replace('robot = "', 'robot = "no_such_robot_', 1), "robot", "no_such_robot_")
    fails(good.replace("[mount]", "[mount]\npitch = 0.1"), "mount", "expected {xyz")
    fails(good.replace("min = [0.17, 0.66, 0.42]", "min = [0.97, 0.66, 0.42]"), "task 'left_bin'.region[0]",
          "min x = 0.97 > max x = 0.73")
    fails(good.replace("step_xy = 0.07\nstep_z = 0.14\nyaw_samples = 2\n# initial", "step_xy = 0.0\nstep_z = 0.14\n"
                       "yaw_samples = 2\n# initial"), "task 'right_table'", "step_xy must be > 0")
    cell = load_cell(_copy_cell(tmp_path / "again"))
    with pytest.raises(jaxplan.CellError, match=r"unknown task 'middle'; tasks are \['left_bin', 'right_table'\]"):
        cell.task("middle")


def test_unreachable_region_is_an_error_partly_reachable_a_warning(tmp_path):
    f = _copy_cell(tmp_path)
    _small_task(f)
    _edit(f, "min = [0.30, -0.75, 0.75]\nmax = [0.37, -0.68, 0.75]", "min = [0.30, -2.75, 0.75]\nmax = [0.37, -2.68, 0.75]")
    cell = load_cell(f)
    with pytest.raises(jaxplan.CellError, match=r"task 'right_table'.region.*no grid pose of the task is reachable"):
        compute_task_grid(cell, "right_table")
    _edit(f, "min = [0.30, -2.75, 0.75]\nmax = [0.37, -2.68, 0.75]", "min = [0.30, -1.40, 0.75]\nmax = [0.37, -0.68, 0.75]")
    cell = load_cell(f)
    with pytest.warns(CellWarning, match=r"task 'right_table': \d+ of \d+ grid poses are reachable"):
        with warnings.catch_warnings():
            warnings.simplefilter("always")
            from jaxplan.grid.compute import reachability
            from jaxplan.cell import check_reachability
            from jaxplan.workspace import PoseGrid

            pg = PoseGrid.from_spec(cell.task("right_table").workspace)
            _, found, _ = reachability(cell.task_robot("right_table"), pg)
            check_reachability(cell, "right_table", found, len(pg))


def test_task_grid_in_the_cell_and_fingerprint(tmp_path):
    f = _copy_cell(tmp_path)
    _small_task(f)
    cell = load_cell(f)
    g = compute_task_grid(cell, "right_table")
    assert g.ok.sum() >= 4, g.counts()
    out = g.save(tmp_path / "grids" / cell.name / "right_table")
    back = load_task_grid(cell, "right_table", out)
    assert back.ok.sum() == g.ok.sum()
    # The stored motions are clear of the fixed environment on the real geometry.
    from jaxplan.exact import ExactChecker
    from jaxplan.paths import densify

    ex = ExactChecker(cell.task_robot("right_table"))
    for c in np.nonzero(back.ok)[0][:2]:
        P = densify(back.approach[c, : back.approach_len[c]], np.radians(1.0))
        assert not ex.collides(P[::4], cell.scene).any()
    # A moved environment object, an added one, a changed task: refused, naming what changed.
    _edit(f, "center = [0.20, -0.80, 0.30]", "center = [0.20, -0.85, 0.30]")
    with pytest.raises(jaxplan.GridFileError, match=r"environment objects changed: \['storage_table'\]"):
        load_task_grid(load_cell(f), "right_table", out)
    _edit(f, "center = [0.20, -0.85, 0.30]", "center = [0.20, -0.80, 0.30]")
    f.write_text(f.read_text() + '\n[[object]]\nname = "new_post"\ntype = "sphere"\ncenter = [-1.0, -1.0, 0.3]\n'
                 'radius = 0.05\n')
    with pytest.raises(jaxplan.GridFileError, match=r"environment objects added: \['new_post'\]"):
        load_task_grid(load_cell(f), "right_table", out)
    _edit(f, "step_xy = 0.07\nstep_z = 0.14\nyaw_samples = 2\n# initial", "step_xy = 0.06\nstep_z = 0.14\nyaw_samples = 2\n# initial")
    with pytest.raises(jaxplan.GridFileError, match=r"task 'right_table' changed"):
        load_task_grid(load_cell(f), "right_table", out)


def test_cell_planner_routes_targets_to_their_task(tmp_path):
    f = _copy_cell(tmp_path)
    _small_task(f)
    _edit(f, "min = [0.17, 0.66, 0.42]\nmax = [0.73, 1.04, 0.70]", "min = [0.38, 0.87, 0.56]\nmax = [0.45, 0.94, 0.56]")
    cell = load_cell(f)
    for t in cell.tasks:
        compute_task_grid(cell, t).save(tmp_path / "grids" / cell.name / t)
    fast = jaxplan.PickParams(full=jaxplan.PlannerConfig(time_limit=0.3, attempts=1, repeats=1),
                              short=jaxplan.PlannerConfig(time_limit=0.1, attempts=1, repeats=1))
    cp = jaxplan.CellPlanner.load(cell, tmp_path / "grids", fast)
    T = gripper_down(np.array([[0.33, -0.71, 0.75]]), np.zeros(1))[0]
    res = cp.plan_approach(T)
    assert res.task == "right_table" and res.work_cell == cell.name and res.mode in ("grid", "direct"), res.reason
    back = cp.plan_retract(res.path[-1], res.task)
    assert back.success and back.task == "right_table"
    T = gripper_down(np.array([[0.41, 0.90, 0.56]]), np.zeros(1))[0]
    assert cp.task_for(T) == "left_bin"
    T = gripper_down(np.array([[0.5, 0.0, 1.3]]), np.zeros(1))[0]  # over the robot: in no region
    res = cp.plan_approach(T)
    assert "outside every pick region" in res.reason


def test_grid_command_for_a_cell(tmp_path):
    """`jaxplan grid --cell FILE --task NAME` stores the task grid and the cell's recording; bad flags are named."""
    import subprocess
    import sys

    f = _copy_cell(tmp_path)
    _small_task(f)
    cmd = [sys.executable, "-m", "jaxplan", "grid", "--cell", str(f), "--task", "right_table", "--out", str(tmp_path / "g"),
           "--rrd", str(tmp_path / "cell.rrd"), "--workers", "1"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    cell = load_cell(f)
    g = load_task_grid(cell, "right_table", tmp_path / "g" / cell.name / "right_table")
    assert g.ok.sum() >= 4 and (tmp_path / "cell.rrd").stat().st_size > 10_000
    r = subprocess.run([*cmd[:6], "--task", "middle"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "unknown task 'middle'" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([*cmd[:6], "--robot", "ur10"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "drop ['--robot']" in r.stderr


def test_shipped_cells_load_by_name_from_anywhere(tmp_path, monkeypatch):
    """``<robot>/<cell>`` names a shipped cell (an installed package has no checkout paths); a path still wins; an
    unknown name is a `CellError` listing the shipped cells."""
    from jaxplan.cell import available_cells, cell_file
    from jaxplan.errors import CellError

    assert available_cells() == ["fanuc_m20ia20m/thesis_cell", "ur10/thesis_cell"]
    monkeypatch.chdir(tmp_path)
    want = (robots_dir() / "ur10" / "cells" / "thesis_cell.toml").resolve()
    assert cell_file("ur10/thesis_cell") == want and cell_file("ur10/thesis_cell.toml") == want
    assert jaxplan.load_cell("ur10/thesis_cell").path == want
    mine = tmp_path / "ur10" / "thesis_cell.toml"
    mine.parent.mkdir()
    mine.write_text("x")
    assert cell_file("ur10/thesis_cell.toml") == mine.resolve()
    with pytest.raises(CellError, match=r"cell file not found: 'ur10/nope'.*'ur10/thesis_cell'"):
        jaxplan.load_cell("ur10/nope")


MINI = 'name = "c"\nrobot = "ur10"\n\n[[task]]\nname = "t"\n\n[[task.region]]\n'


@pytest.mark.parametrize(
    "region, message",
    [
        ('shape = "box"\nmin = [0.2, -0.8, 0.0]\n', "task 't'.region[0].max: missing (a box region needs min and max)"),
        ('shape = "cylinder"\ncenter = [0.4, -0.6, 0.0]\nradius = 0.1\nmax = [0.0, 0.0, 0.2]\n',
         "task 't'.region[0].min: missing (a cylinder region needs center, radius, and min and max for its z range)"),
        ('shape = "cylinder"\nmin = [0.0, 0.0, 0.0]\nmax = [0.0, 0.0, 0.2]\n',
         "task 't'.region[0].center: missing (a cylinder region needs center"),
        ('shape = "sphere"\ncenter = [0.4, -0.6, 0.2]\n', "task 't'.region[0].radius: missing (a sphere region needs"),
        ('min = [0.2, -0.8, 0.0]\nmax = [0.5, -0.5, 0.3]\nradius = 0.1\n',
         "task 't'.region[0].radius = 0.1: unused (a box region uses only min and max; shape defaults to box)"),
        ('shape = "sphere"\ncenter = [0.4, -0.6, 0.2]\nradius = 0.1\nmax = [0.5, -0.5, 0.3]\n',
         "task 't'.region[0].max = [0.5, -0.5, 0.3]: unused (a sphere region uses only center and radius)"),
        ('shape = "box"\nmin = [230, -870, 400]\nmax = [440, -730, 400]\n',
         "task 't'.region[0]: region 'region0': min = (230.0, -870.0, 400.0): beyond 20 m, too far for a robot cell "
         "(coordinates are in metres, not millimetres)"),
    ],
)
def test_cell_regions_must_be_complete_and_in_metres(tmp_path, region, message):
    """A ``[[task.region]]`` gives every field its shape uses (no silent `Region` defaults) and no other (a box with a
    radius is a cylinder whose shape was forgotten), in metres."""
    f = tmp_path / "cell.toml"
    f.write_text(MINI + region)
    with pytest.raises(jaxplan.CellError) as e:
        load_cell(f)
    assert str(e.value).startswith(f"'{f}': {message}"), str(e.value)


def test_cell_region_with_too_many_poses_is_refused_before_its_lattice(tmp_path):
    f = tmp_path / "cell.toml"
    f.write_text(MINI.replace('name = "t"\n', 'name = "t"\nstep_xy = 0.0005\n')
                 + 'name = "table"\nshape = "box"\nmin = [0.2, -0.8, 0.0]\nmax = [0.5, -0.5, 0.3]\n')
    with pytest.raises(jaxplan.CellError, match=re.escape(f"'{f}': task 't': workspace 't': region 'table' spans ")
                       + r".*with step_xy = 0.0005, step_z = 0.14 and 2 yaws: .* poses, more than MAX_POSES"):
        load_cell(f)
