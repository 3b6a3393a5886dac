"""The command line as a new user meets it: every integer and float flag is checked while parsing (one line
``error: --flag value: …``, exit 2, no traceback); ``pick-demo`` takes its robot from the stored grid as
``view`` does and names the grid's robot on a mismatch; ``--task`` narrows a cell to its computed tasks;
jaxplan's warnings are one line; ``bench --help`` says which benchmarks use each flag; the table and mesh scripts
have a real ``--help`` and refuse unknown arguments. Nothing here computes a grid (fakes stand in for them)."""

import ast
import dataclasses
import re
import subprocess
import sys
import types
import typing
import warnings
from pathlib import Path
from types import SimpleNamespace

import pytest
import tyro

import jaxplan
from jaxplan.cli import main as cli_main
from jaxplan.commands import COMMANDS
from jaxplan.errors import CellError, GridFileError

ROOT = Path(__file__).resolve().parent.parent
CELL_FILE = ROOT / "robots" / "ur10" / "cells" / "thesis_cell.toml"


def _jaxplan(capsys, *argv: str) -> tuple[int, str]:
    """``jaxplan ARGV`` in this process: (exit code, stderr)."""
    with pytest.raises(SystemExit) as e:
        cli_main(list(argv))
    return e.value.code, capsys.readouterr().err


# ------------------------------------------------------------------------------------------ problem 1


@pytest.mark.parametrize("argv, flag, value", [
    (["pick-demo", "--picks", "0"], "--picks", "0"),
    (["pick-demo", "--picks", "-1"], "--picks", "-1"),
    (["pick-demo", "--boxes", "-3"], "--boxes", "-3"),
    (["pick-demo", "--seed", "-1"], "--seed", "-1"),
    (["pick-demo", "--picks", "two"], "--picks", "two"),
    (["view", "grids/ur10_default", "--trajectories", "-1"], "--trajectories", "-1"),
    (["bench", "grid", "--workers", "0"], "--workers", "0"),
    (["bench", "thesis", "--trials", "0"], "--trials", "0"),
    (["bench", "online", "--targets", "-5"], "--targets", "-5"),
    (["bench", "timing", "--deviation", "nan"], "--deviation", "nan"),
    (["grid", "--tiles", "0"], "--tiles", "0"),
    (["grid", "--time-limit", "-1"], "--time-limit", "-1"),
    (["grid", "--attempts", "0"], "--attempts", "0"),
    (["grid", "--radius", "-0.5"], "--radius", "-0.5"),
    (["setup", "--port", "70000"], "--port", "70000"),
])
def test_a_bad_count_is_one_usage_line(capsys, argv, flag, value):
    code, err = _jaxplan(capsys, *argv)
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert err.startswith(f"error: {flag} {value}: must be "), err


def _numeric(tp) -> bool:
    """``int``, ``float`` or either ``| None`` (not bool)."""
    union = typing.get_origin(tp) in (typing.Union, types.UnionType)
    args = [a for a in typing.get_args(tp) if a is not type(None)] if union else [tp]
    return bool(args) and all(a in (int, float) for a in args)


LIBRARY_CHECKED = {("grid", "step_xy"), ("grid", "step_z"), ("grid", "yaw_samples"), ("grid", "iterations"),
                   ("grid", "trapped_ratio")}
"""Numeric flags whose range the library checks before any work (`WorkspaceSpec`, `PlannerConfig`), each with a
one-line error that names the field (tests/test_grid.py)."""


def test_every_numeric_flag_is_checked_while_parsing(capsys):
    """Each int / float flag of every command: an absurd value is the parse-time one-liner naming that flag."""
    import importlib

    unchecked = []
    for job, module in COMMANDS.items():
        Args = importlib.import_module(module).Args
        hints = typing.get_type_hints(Args, include_extras=True)
        for f in dataclasses.fields(Args):
            tp = hints[f.name]
            base = typing.get_args(tp)[0] if typing.get_origin(tp) is typing.Annotated else tp
            if not _numeric(base) or (job, f.name) in LIBRARY_CHECKED:
                continue
            if typing.get_origin(tp) is not typing.Annotated:
                unchecked.append(f"{job} --{f.name}")
                continue
            flag = "--" + f.name.replace("_", "-")
            required = ["grid"] if job == "bench" else []
            code, err = _jaxplan(capsys, job, *required, flag, "-999999")
            assert code == 2 and err.startswith(f"error: {flag} -999999: must be ") and err.count("\n") == 1, (job, err)
    assert not unchecked, f"numeric flags without a parse-time check: {unchecked}"


def test_good_counts_parse_as_before():
    from jaxplan.commands import bench, grid, pick_demo, view

    a = tyro.cli(pick_demo.Args, args=["--picks", "1", "--boxes", "0", "--seed", "7"])
    assert (a.picks, a.boxes, a.seed) == (1, 0, 7) and type(a.picks) is int
    assert tyro.cli(pick_demo.Args, args=[]).picks == 3
    assert tyro.cli(view.Args, args=["g", "--trajectories", "0"]).trajectories == 0
    b = tyro.cli(bench.Args, args=["timing", "--deviation", "0", "--runs", "0"])
    assert (b.deviation, b.runs) == (0.0, 0)
    g = tyro.cli(grid.Args, args=["--radius", "0.4", "--time-limit", "0.5"])
    assert (g.radius, g.time_limit, tyro.cli(grid.Args, args=[]).radius) == (0.4, 0.5, None)


# ------------------------------------------------------------------------------------------ problem 2


@pytest.fixture
def fake_grid(tmp_path, monkeypatch):
    """A directory with a manifest, and `CellGrid.load` returning a stand-in grid of robot ``state.robot``
    (hash ``state.hash``) with a small workspace."""
    from jaxplan.grid import CellGrid

    path = tmp_path / "g"
    path.mkdir()
    (path / "manifest.json").write_text("{}")
    state = SimpleNamespace(robot="xarm6", hash=jaxplan.load_robot("xarm6").model_hash)
    spec = jaxplan.WorkspaceSpec(name="fake", min=(0.3, -0.3, 0.2), max=(0.4, -0.2, 0.3))

    def load(p, robot=None):
        assert Path(p) == path
        if robot is not None:  # as the real one: refuse another robot model
            from jaxplan.grid.store import require_robot

            require_robot(robot, state.robot, state.hash, f"grid {str(p)!r}")
        return SimpleNamespace(robot_name=state.robot, robot_hash=state.hash, spec=spec, name="fake", counts=dict)

    monkeypatch.setattr(CellGrid, "load", staticmethod(load))
    return path, state


class _Reached(Exception):
    pass


def _stop_at_scene(monkeypatch):
    """`random_box_scene` (the pick demo's first step after loading) raises `_Reached` with the robot."""
    import jaxplan.clutter

    def stop(robot, *a, **k):
        raise _Reached(robot)

    monkeypatch.setattr(jaxplan.clutter, "random_box_scene", stop)


def test_pick_demo_takes_the_robot_from_the_grid(fake_grid, monkeypatch):
    from jaxplan.commands import pick_demo

    path, _ = fake_grid
    _stop_at_scene(monkeypatch)
    with pytest.raises(_Reached) as e:
        pick_demo.main(tyro.cli(pick_demo.Args, args=["--grid", str(path)]))
    assert e.value.args[0].name == "xarm6"


def test_a_mismatching_robot_flag_names_the_grids_robot(fake_grid, monkeypatch):
    from jaxplan.commands import pick_demo, view

    path, state = fake_grid
    _stop_at_scene(monkeypatch)
    for mod, argv in ((pick_demo, ["--grid", str(path)]), (view, [str(path)])):
        with pytest.raises(GridFileError, match=r"computed for robot 'xarm6', not for 'ur10'.*pass --robot xarm6"):
            mod.main(tyro.cli(mod.Args, args=argv + ["--robot", "ur10"]))
    state.robot, state.hash = "ur10", "0" * 64  # the same robot, another model: recompute (store.require_robot)
    with pytest.raises(GridFileError, match=r"recompute it"):
        pick_demo.main(tyro.cli(pick_demo.Args, args=["--grid", str(path), "--robot", "ur10"]))


def test_view_takes_the_robot_from_the_grid(fake_grid, monkeypatch):
    import jaxplan.viz
    from jaxplan.commands import view

    path, _ = fake_grid
    seen = []
    monkeypatch.setattr(jaxplan.viz, "record_grid", lambda robot, grid, out, **k: seen.append(robot.name))
    assert view.main(tyro.cli(view.Args, args=[str(path), "--rrd", str(path.parent / "g.rrd")])) == 0
    assert seen == ["xarm6"]


# ------------------------------------------------------------------------------------------ problem 4


@pytest.fixture(scope="module")
def cell():
    return jaxplan.load_cell(CELL_FILE)


@pytest.fixture
def one_task_grids(tmp_path, monkeypatch, cell):
    """A grids directory where only task right_table has a grid (a manifest), and `load_cell` returning the
    module's cell (loaded once)."""
    from jaxplan.grid.cells import task_grid_path

    d = tmp_path / "grids"
    p = task_grid_path(d, cell, "right_table")
    p.mkdir(parents=True)
    (p / "manifest.json").write_text("{}")
    monkeypatch.setattr(jaxplan, "load_cell", lambda path: cell)
    return d


def test_task_flag_demos_and_views_the_computed_tasks(one_task_grids, monkeypatch, cell):
    import jaxplan.grid.cells
    from jaxplan.commands import pick_demo, view

    assert set(cell.tasks) == {"left_bin", "right_table"}
    common = ["--cell", str(CELL_FILE), "--grids", str(one_task_grids)]
    for mod in (pick_demo, view):
        with pytest.raises(GridFileError, match=r"no grid for task 'left_bin'.*--task right_table"):
            mod.main(tyro.cli(mod.Args, args=common))
        with pytest.raises(CellError, match=r"unknown task 'nope'; tasks are \['left_bin', 'right_table'\]"):
            mod.main(tyro.cli(mod.Args, args=common + ["--task", "nope"]))
    seen = []

    def planner(c, directory):
        seen.append(list(c.tasks))
        raise _Reached

    monkeypatch.setattr(jaxplan.CellPlanner, "load", staticmethod(planner))
    with pytest.raises(_Reached):
        pick_demo.main(tyro.cli(pick_demo.Args, args=common + ["--task", "right_table"]))

    def grids(c, directory):
        seen.append(list(c.tasks))
        raise _Reached

    monkeypatch.setattr(jaxplan.grid.cells, "load_cell_grids", grids)
    with pytest.raises(_Reached):
        view.main(tyro.cli(view.Args, args=common + ["--task", "right_table"]))
    assert seen == [["right_table"], ["right_table"]]
    a = tyro.cli(view.Args, args=common + ["--task", "right_table", "--task", "left_bin"])
    assert a.task == ("right_table", "left_bin")


def test_task_without_cell_is_an_error(capsys):
    for job in ("pick-demo", "view"):
        code, err = _jaxplan(capsys, job, "--task", "right_table")
        assert code == 2 and err.strip() == "error: --task needs --cell", err


def test_grid_prints_a_cell_warning_as_one_line(monkeypatch, capsys, cell, tmp_path):
    """`grid --cell`: a region only partly reachable is ``warning: …`` on one line, no source line; the warning
    display is restored afterwards."""
    import jaxplan.grid.cells
    import jaxplan.workdir
    from jaxplan.cell import CellWarning, check_reachability
    from jaxplan.commands import grid

    def compute(c, name, *a, **k):
        check_reachability(c, name, [1, 1, 0], 3)  # the real warning, from jaxplan/cell.py
        raise _Reached

    monkeypatch.setattr(jaxplan, "load_cell", lambda path: cell)
    monkeypatch.setattr(jaxplan.grid.cells, "compute_task_grid", compute)
    monkeypatch.setattr(jaxplan.workdir, "use_compilation_cache", lambda: None)  # (off in tests)
    before = warnings.showwarning
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        with pytest.raises(_Reached):
            grid.main(tyro.cli(grid.Args, args=["--cell", str(CELL_FILE), "--task", "right_table", "--workers", "1",
                                                "--out", str(tmp_path / "g")]))
        err = capsys.readouterr().err
        assert err == "warning: cell 'ur10_thesis_cell', task 'right_table': 2 of 3 grid poses are reachable gripper-down\n"
        assert warnings.showwarning is before
    assert issubclass(CellWarning, UserWarning)


def test_other_warnings_are_shown_as_before(monkeypatch):
    from jaxplan.commands.common import plain_warnings

    seen = []
    monkeypatch.setattr(warnings, "showwarning", lambda m, c, f, n, file=None, line=None: seen.append((str(m), c)))
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        with plain_warnings():
            warnings.warn("not ours", UserWarning)
    assert seen == [("not ours", UserWarning)]


# ------------------------------------------------------------------------------------------ problem 5


def _bench_users() -> dict[str, set[str]]:
    """Flag → the benchmarks whose code reads it (``args.X``, ``getattr(args, "X"``, timing's `_Defaults`)."""
    from jaxplan.commands import bench

    names = typing.get_args(typing.get_args(typing.get_type_hints(bench.Args, include_extras=True)["which"])[0])
    users: dict[str, set[str]] = {}
    for name in names:
        p = ROOT / "jaxplan" / "bench" / name
        src = "\n".join(f.read_text() for f in sorted(p.rglob("*.py"))) if p.is_dir() else p.with_suffix(".py").read_text()
        read = set(re.findall(r"\bargs\.(\w+)", src)) | set(re.findall(r"getattr\(args, \"(\w+)\"", src))
        if "_Defaults.fill(args)" in src:
            cls = next(n for n in ast.walk(ast.parse(src)) if isinstance(n, ast.ClassDef) and n.name == "_Defaults")
            read |= {s.target.id for s in cls.body if isinstance(s, ast.AnnAssign)}
        for flag in read:
            users.setdefault(flag, set()).add(name)
    return users


def _bench_help() -> dict[str, str]:
    """Flag → its help text (the docstring under the field in `jaxplan.commands.bench.Args`)."""
    tree = ast.parse((ROOT / "jaxplan" / "commands" / "bench.py").read_text())
    body = next(n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == "Args").body
    return {a.target.id: " ".join(b.value.value.split()) for a, b in zip(body, body[1:])
            if isinstance(a, ast.AnnAssign) and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)}


def test_bench_help_names_the_benchmarks_that_use_each_flag():
    from jaxplan.commands import bench

    names = set(typing.get_args(typing.get_args(typing.get_type_hints(bench.Args, include_extras=True)["which"])[0]))
    users, helps = _bench_users(), _bench_help()
    said = lambda text: {n for n in names if re.search(rf"\b{n}\b", text)}  # noqa: E731
    used, not_used = helps["robot"].split("not used by")
    assert said(used) == users["robot"], helps["robot"]
    assert said(not_used) == names - users["robot"], helps["robot"]
    for flag in ("workers", "runs", "trials", "seed", "targets", "obstacles", "clutter", "cell", "deviation", "tiles"):
        assert users[flag] <= said(helps[flag]), (flag, users[flag] - said(helps[flag]), helps[flag])


# ------------------------------------------------------------------------------------------ problem 3


def _script(*argv: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *map(str, argv)], cwd=ROOT, capture_output=True, text=True, timeout=120)


def test_mesh_script_help_writes_nothing():
    meshes = sorted(ROOT.glob("robots/*/cells/meshes/open_bin.stl"))
    assert meshes
    before = [(p.stat().st_mtime_ns, p.read_bytes()) for p in meshes]
    r = _script(ROOT / "scripts" / "make_cell_meshes.py", "--help")
    assert r.returncode == 0 and r.stdout.startswith("usage: make_cell_meshes.py"), r.stdout + r.stderr
    r = _script(ROOT / "scripts" / "make_cell_meshes.py", "--bogus")
    assert r.returncode == 2 and "unrecognized arguments: --bogus" in r.stderr
    assert [(p.stat().st_mtime_ns, p.read_bytes()) for p in meshes] == before
    r = _script(ROOT / "scripts" / "make_cell_meshes.py", "--check")  # the shipped meshes are what it makes
    assert r.returncode == 0, r.stdout + r.stderr
    assert [(p.stat().st_mtime_ns, p.read_bytes()) for p in meshes] == before


@pytest.mark.parametrize("script", ["readme_tables.py", "sphere_tables.py"])
def test_table_scripts_have_help_and_refuse_unknown_arguments(script):
    r = _script(ROOT / "scripts" / script, "--help")
    assert r.returncode == 0 and r.stdout.startswith(f"usage: {script}") and "|---|" not in r.stdout, r.stdout
    r = _script(ROOT / "scripts" / script, "--bogus")
    assert r.returncode == 2 and "unrecognized arguments: --bogus" in r.stderr and not r.stdout, r.stdout + r.stderr


def test_table_scripts_keep_their_invocations(tmp_path):
    """The forms the README, the robots' READMEs and tests/test_readme_tables.py use."""
    r = _script(ROOT / "scripts" / "readme_tables.py")
    assert r.returncode == 0 and "<!-- kinematics -->" in r.stdout
    r = _script(ROOT / "scripts" / "sphere_tables.py")
    assert r.returncode == 0 and r.stdout.startswith("## ")
    readme = tmp_path / "README.md"
    readme.write_text("<!-- table:grid -->\nold\n<!-- /table -->\n")
    r = _script(ROOT / "scripts" / "readme_tables.py", "--check", readme)
    assert r.returncode == 1 and "tables stale ['grid']" in r.stdout, r.stdout + r.stderr
    r = _script(ROOT / "scripts" / "readme_tables.py", "--update", readme)
    assert r.returncode == 0 and "old" not in readme.read_text() and "| cells ok |" in readme.read_text()
    r = _script(ROOT / "scripts" / "readme_tables.py", "--check", readme)
    assert r.returncode == 1 and "tables stale []" in r.stdout  # only blocks of the other tables are missing
    r = _script(ROOT / "scripts" / "readme_tables.py", "--check", tmp_path / "missing.md")
    assert r.returncode == 2 and "no such file" in r.stderr
