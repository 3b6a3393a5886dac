"""What the commands write, and where: an output-file flag on a directory is one ``error:`` line before any work;
`jaxplan grid` closes its executor on every path, refuses region flags a ``[[region]]`` file would ignore, prints
the regions it computes, keeps a changed workspace off the robot's default grid and warns of a grid without an ok
cell; ``pick-demo`` draws targets from a grid's regions and writes its first successful approach to ``--json``; a
missing task grid's hint names the directory looked in. One test computes a grid (one pose), one plans on the
session's small grid."""

import dataclasses
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import tyro

import jaxplan
from jaxplan.cli import main as cli_main
from jaxplan.errors import GridFileError
from jaxplan.workspace import Region, WorkspaceSpec

ROOT = Path(__file__).resolve().parent.parent
CELL_FILE = ROOT / "robots" / "ur10" / "cells" / "thesis_cell.toml"
TINY = ["--min", "0.2", "-0.8", "0.1", "--max", "0.2", "-0.8", "0.1", "--yaw-samples", "1", "--workers", "1"]


class _Reached(Exception):
    pass


def _jaxplan(capsys, *argv: str) -> tuple[int, str]:
    """``jaxplan ARGV`` in this process: (exit code, stderr)."""
    with pytest.raises(SystemExit) as e:
        cli_main(list(map(str, argv)))
    return e.value.code, capsys.readouterr().err


@pytest.fixture
def no_work(monkeypatch, tmp_path):
    """The grid computations fail the test if reached; default outputs under ``tmp_path``; no compilation cache."""
    import jaxplan.grid
    import jaxplan.grid.cells
    import jaxplan.workdir

    def never(*a, **k):
        raise AssertionError("a grid was computed")

    monkeypatch.setattr(jaxplan.grid, "compute_grid", never)
    monkeypatch.setattr(jaxplan.grid.cells, "compute_task_grid", never)
    monkeypatch.setattr(jaxplan.workdir, "use_compilation_cache", lambda: None)
    monkeypatch.setattr(jaxplan.workdir, "workdir", lambda: tmp_path)
    return tmp_path


# ------------------------------------------------------------------------------------------ output file flags


@pytest.mark.parametrize("argv, flag", [
    (["grid", "--name", "tiny", *TINY, "--rrd", "{dir}"], "--rrd"),
    (["grid", "--name", "tiny", *TINY, "--out", "{file}"], "--out"),
    (["grid", "--name", "tiny", *TINY, "--rrd", "{file}/sub/x.rrd"], "--rrd"),
    (["grid", "--cell", CELL_FILE, "--task", "right_table", "--rrd", "{dir}"], "--rrd"),
    (["pick-demo", "--rrd", "{dir}"], "--rrd"),
    (["pick-demo", "--json", "{dir}"], "--json"),
    (["pick-demo", "--cell", CELL_FILE, "--json", "{dir}"], "--json"),
    (["view", "grids/nope", "--rrd", "{dir}"], "--rrd"),
    (["view", "--cell", CELL_FILE, "--rrd", "{dir}"], "--rrd"),
    (["bench", "kinematics", "--json", "{dir}"], "--json"),
])
def test_an_output_file_flag_on_a_directory_is_one_line_before_any_work(capsys, no_work, argv, flag):
    d, f = no_work / "existing_dir", no_work / "a_file"
    d.mkdir()
    f.write_text("")
    argv = [str(a).format(dir=d, file=f) for a in argv]
    code, err = _jaxplan(capsys, *argv)
    value = argv[argv.index(flag) + 1]
    assert code == 2 and err.count("\n") == 1 and err.startswith(f"error: {flag} {value!r}"), err
    assert ("is a directory" if value == str(d) else "is a file") in err, err


def test_check_output_accepts_new_paths_and_creates_nothing(tmp_path):
    from jaxplan.commands.common import check_output

    check_output(tmp_path / "new" / "deeper" / "x.rrd", "--rrd")
    check_output(tmp_path / "new" / "grid", "--out", directory=True)
    (tmp_path / "old.rrd").write_text("")
    check_output(tmp_path / "old.rrd", "--rrd")  # an existing file is replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == ["old.rrd"]


def test_grid_refuses_a_folder_of_other_files_before_computing(capsys, no_work):
    out = no_work / "photos"
    out.mkdir()
    (out / "cat.jpg").write_text("")
    code, err = _jaxplan(capsys, "grid", "--name", "tiny", *TINY, "--out", out)
    assert code == 2 and "is not a grid directory" in err and (out / "cat.jpg").exists(), err


# ------------------------------------------------------------------------------------------ the executor


class _Executor:
    closed = 0

    def close(self):
        _Executor.closed += 1


@pytest.mark.parametrize("cell", [False, True])
@pytest.mark.parametrize("error", [KeyboardInterrupt, RuntimeError])
def test_grid_closes_its_executor_when_the_computation_stops(monkeypatch, capsys, no_work, cell, error):
    """An error or Ctrl-C in the computation: the executor (its pool, its inputs file) is closed all the same."""
    import jaxplan.grid
    import jaxplan.grid.cells
    import jaxplan.grid.executors

    def stop(*a, **k):
        raise error("stopped")

    _Executor.closed = 0
    monkeypatch.setattr(jaxplan.grid.executors, "make_executor", lambda *a: _Executor())
    monkeypatch.setattr(jaxplan.grid.cells if cell else jaxplan.grid, "compute_task_grid" if cell else "compute_grid",
                        stop)
    argv = ["grid", "--cell", CELL_FILE, "--task", "right_table"] if cell else ["grid", "--name", "tiny", *TINY]
    if error is KeyboardInterrupt:
        code, err = _jaxplan(capsys, *argv)
        assert code == 130 and "interrupted" in err
    else:
        with pytest.raises(RuntimeError, match="stopped"):
            cli_main([str(a) for a in argv])
    assert _Executor.closed == 1


def test_a_grid_without_ok_cells_warns_and_closes_its_executor(monkeypatch, capsys, tmp_path):
    """One pose the arm reaches but cannot approach (beside its base): stored, exit 0, and a warning line that
    says why; the executor is closed after a finished computation too."""
    import jaxplan.grid.executors
    import jaxplan.workdir

    made = []
    real = jaxplan.grid.executors.make_executor

    def make(*a):
        ex = real(*a)
        close = ex.close

        def recorded():
            made.append("closed")
            close()

        ex.close = recorded
        return ex

    monkeypatch.setattr(jaxplan.grid.executors, "make_executor", make)
    monkeypatch.setattr(jaxplan.workdir, "use_compilation_cache", lambda: None)
    out = tmp_path / "none_ok"
    code, err = _jaxplan(capsys, "grid", "--name", "none_ok", "--min", "0.3", "0", "0", "--max", "0.3", "0", "0",
                         "--yaw-samples", "1", "--workers", "1", "--attempts", "1", "--iterations", "200",
                         "--out", out)
    assert code == 0 and (out / "manifest.json").is_file(), err
    warning = [line for line in err.splitlines() if line.startswith("warning: ")]
    assert warning == ["warning: grid 'none_ok' has no ok cell (1 approach_failed of 1): no stored motion serves a "
                       "pick; check the region's position and height (clear of the robot's own links, reached from "
                       "above), or give OMPL more time (--time-limit, --attempts)"], err
    assert made == ["closed"]


def test_no_warning_for_a_grid_with_an_ok_cell():
    from jaxplan.commands.grid import no_ok_warning

    grid = SimpleNamespace(counts=lambda: {"ok": 1, "unreachable": 3}, __len__=lambda: 4)
    assert no_ok_warning(grid, "grid 'g'", obstacles=False) is None


# ------------------------------------------------------------------------------------------ workspaces


def _two_regions(tmp_path: Path) -> Path:
    f = tmp_path / "two.toml"
    f.write_text('name = "two"\nyaw_samples = 2\n'
                 '[[region]]\nname = "a"\nmin = [0.2, -0.8, 0.1]\nmax = [0.3, -0.7, 0.1]\n'
                 '[[region]]\nname = "b"\nshape = "cylinder"\ncenter = [0.4, -0.6, 0.0]\nradius = 0.05\n'
                 'min = [0.0, 0.0, 0.2]\nmax = [0.0, 0.0, 0.3]\n')
    return f


def test_region_flags_on_a_file_of_regions_are_refused(capsys, no_work):
    spec = _two_regions(no_work)
    code, err = _jaxplan(capsys, "grid", "--spec", spec, "--min", "0", "0", "0", "--radius", "0.2", "--out",
                         no_work / "g")
    assert code == 2 and err.count("\n") == 1, err
    assert err.startswith(f"error: --spec {str(spec)!r} defines its regions in [[region]] tables (a, b), which --min, "
                          "--radius cannot change"), err


def test_the_header_names_every_region_computed(monkeypatch, capsys, no_work):
    """The fields the flags may change (steps, yaws) still apply to a file of regions; the header says them."""
    import jaxplan.grid

    seen = []

    def compute(robot, spec, *a, **k):
        seen.append(spec)
        raise _Reached

    monkeypatch.setattr(jaxplan.grid, "compute_grid", compute)
    from jaxplan.commands import grid

    with pytest.raises(_Reached):
        grid.main(tyro.cli(grid.Args, args=["--spec", str(_two_regions(no_work)), "--yaw-samples", "1", "--step-z",
                                            "0.05", "--workers", "1", "--out", str(no_work / "g")]))
    assert seen[0].yaw_samples == 1 and [r.name for r in seen[0].regions] == ["a", "b"]
    header = capsys.readouterr().out.splitlines()[0]
    assert header == ("robot ur10 (64 spheres), workspace two: 2 regions: a box (0.2, -0.8, 0.1)..(0.3, -0.7, 0.1); "
                      "b cylinder centre (0.4, -0.6) radius 0.05, z 0.2..0.3; step xy 0.07 m, z 0.05 m, 1 yaw"), header


@pytest.mark.parametrize("argv, changed", [
    (TINY, "--min, --max, --yaw-samples"),
    (["--step-xy", "0.05"], "--step-xy"),
    (["--spec", "{moved}"], "--spec {moved}"),
])
def test_a_changed_workspace_does_not_overwrite_the_default_grid(capsys, no_work, argv, changed):
    moved = no_work / "moved.toml"
    moved.write_text((ROOT / "robots" / "ur10" / "workspace.toml").read_text().replace("max = [0.84", "max = [0.5"))
    argv = [a.format(moved=moved) for a in argv]
    code, err = _jaxplan(capsys, "grid", *argv)
    default = no_work / "grids" / "ur10_default"
    assert code == 2 and err.count("\n") == 1, err
    assert err == (f"error: {changed.format(moved=moved)} change the default workspace of robot 'ur10' but keep its "
                   f"name 'ur10_default': give --name NAME (grid grids/NAME) or --out DIR, so that the default grid "
                   f"{str(default)!r}, which pick-demo uses, is not overwritten\n"), err
    assert not default.exists()


def test_another_robots_default_workspace_needs_a_name(capsys, no_work):
    """``--robot ur10 --spec robots/xarm6/workspace.toml`` stored a UR10 grid as grids/xarm6_default, over the
    xArm6's default grid."""
    spec = ROOT / "robots" / "xarm6" / "workspace.toml"
    code, err = _jaxplan(capsys, "grid", "--robot", "ur10", "--spec", str(spec))
    target = no_work / "grids" / "xarm6_default"
    assert code == 2 and err == (f"error: workspace 'xarm6_default' is the default of robot 'xarm6': a grid of robot "
                                 f"'ur10' under that name would replace the default grid of 'xarm6', {str(target)!r} (pick-demo "
                                 "--robot xarm6 uses it): give --name NAME or --out DIR\n"), err
    assert not target.exists()


@pytest.mark.parametrize("argv", [
    ["--name", "tiny", *TINY],  # its own grid
    ["--out", "{tmp}/mine", *TINY],
    ["--name", "ur10_default", *TINY],  # asked for by name
    ["--spec", "{copy}"],  # the default workspace itself
])
def test_the_default_grid_is_written_when_asked_for(monkeypatch, no_work, argv):
    import jaxplan.grid
    from jaxplan.commands import grid

    copy = no_work / "copy.toml"
    copy.write_text((ROOT / "robots" / "ur10" / "workspace.toml").read_text())
    def compute(*a, **k):
        raise _Reached(k)

    monkeypatch.setattr(jaxplan.grid, "compute_grid", compute)
    with pytest.raises(_Reached) as e:
        grid.main(tyro.cli(grid.Args, args=["--workers", "1"] + [a.format(tmp=no_work, copy=copy) for a in argv]))
    name = "mine" if "--out" in argv else "tiny" if "tiny" in argv else "ur10_default"
    assert e.value.args[0]["checkpoint_dir"].name == f"{name}.work"


# ------------------------------------------------------------------------------------------ pick-demo targets


def test_pick_demo_draws_targets_from_the_grids_regions(tmp_path, monkeypatch):
    """A grid of several regions (a cell task's): every target lies in one of them, not in the single-region
    fields' default box (0.2..0.9, -1.0..-0.3, 0.0..0.6), and both regions are drawn."""
    import jaxplan.clutter
    from jaxplan.commands import pick_demo
    from jaxplan.grid import CellGrid

    a = Region("a", min=(-0.6, 0.4, 0.1), max=(-0.5, 0.5, 0.2))
    b = Region("b", "sphere", center=(0.5, 0.6, 0.3), radius=0.05)
    spec = WorkspaceSpec(name="cellws", regions=(a, b))
    path = tmp_path / "g"
    path.mkdir()
    (path / "manifest.json").write_text("{}")
    robot = jaxplan.load_robot("ur10")
    grid = SimpleNamespace(robot_name="ur10", robot_hash=robot.model_hash, spec=spec, name="cellws")
    monkeypatch.setattr(CellGrid, "load", staticmethod(lambda p, robot=None: grid))

    def stop(robot, rng, boxes, xy, *rest, **k):
        raise _Reached(xy)

    monkeypatch.setattr(jaxplan.clutter, "random_box_scene", stop)
    with pytest.raises(_Reached) as e:
        pick_demo.main(tyro.cli(pick_demo.Args, args=["--grid", str(path), "--picks", "12", "--rrd",
                                                      str(tmp_path / "p.rrd")]))
    xy = e.value.args[0]
    inside = [[bool(np.all((p >= r.bounds()[0][:2]) & (p <= r.bounds()[1][:2]))) for r in (a, b)] for p in xy]
    assert len(xy) == 12 and all(any(i) for i in inside), xy
    assert {i.index(True) for i in inside} == {0, 1}


# ------------------------------------------------------------------------------------------ missing task grids


@pytest.fixture(scope="module")
def cell():
    return jaxplan.load_cell(CELL_FILE)


def test_a_missing_task_grids_hint_names_the_directory(monkeypatch, tmp_path, cell):
    import jaxplan.workdir
    from jaxplan.commands.common import select_tasks
    from jaxplan.grid.cells import load_cell_grids, task_grid_path

    monkeypatch.setattr(jaxplan.workdir, "workdir", lambda: tmp_path)
    elsewhere = tmp_path / "my grids"
    with pytest.raises(GridFileError, match=rf"compute it with `jaxplan grid --cell {CELL_FILE} --out '{elsewhere}'`$"):
        load_cell_grids(cell, elsewhere)
    with pytest.raises(GridFileError, match=rf"compute it with `jaxplan grid --cell {CELL_FILE}`$"):
        load_cell_grids(cell, tmp_path / "grids")  # the directory `jaxplan grid --cell` writes to by default
    p = task_grid_path(elsewhere, cell, "right_table")
    p.mkdir(parents=True)
    (p / "manifest.json").write_text("{}")
    with pytest.raises(GridFileError, match=rf"`jaxplan grid --cell {CELL_FILE} --task left_bin --out '{elsewhere}'`"):
        select_tasks(cell, (), elsewhere)


def test_pick_demo_writes_the_first_successful_approach(small_grid, tmp_path, capsys, monkeypatch):
    """``--json`` gets the first approach that succeeded (it was pick 0's or nothing, silently); when none did, a
    warning says so."""
    from jaxplan.commands import pick_demo
    from jaxplan.pick import PickPlanner

    small_grid.save(tmp_path / "g")
    argv = ["--grid", str(tmp_path / "g"), "--picks", "2", "--boxes", "0", "--rrd", str(tmp_path / "p.rrd"),
            "--json", str(tmp_path / "a.json")]
    real = PickPlanner.plan_approach
    calls = []

    def first_fails(self, T, *a):
        calls.append(T)
        res = real(self, T, *a)
        return dataclasses.replace(res, success=False, mode="failed") if len(calls) == 1 else res

    monkeypatch.setattr(PickPlanner, "plan_approach", first_fails)
    assert pick_demo.main(tyro.cli(pick_demo.Args, args=argv)) == 0
    out = capsys.readouterr().out
    assert f"pick 1: approach trajectory -> {tmp_path / 'a.json'}" in out
    assert json.loads((tmp_path / "a.json").read_text())["trajectory"]["points"]
    (tmp_path / "a.json").unlink()
    monkeypatch.setattr(PickPlanner, "plan_approach",
                        lambda self, T, *a: dataclasses.replace(real(self, T, *a), success=False, mode="failed"))
    assert pick_demo.main(tyro.cli(pick_demo.Args, args=argv)) == 0
    assert "warning: no approach succeeded: nothing written to --json" in capsys.readouterr().err
    assert not (tmp_path / "a.json").exists()
