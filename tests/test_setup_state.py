"""The set-up app's GUI-free layer: the draft (`state`), the step checks and indicators (`validate`), the padded
preview (`preview`), the planner trials (`trial`) and the generation (`generate`), without a browser."""

import dataclasses
import sys
import time

import numpy as np
import pytest

import jaxplan
from jaxplan.cell_file import write_cell
from jaxplan.description import robots_dir
from jaxplan.errors import CellError, InvalidInput, JaxplanError, WorkspaceError
from jaxplan.scene import Scene
from jaxplan.setup_app.state import CellDraft, OutputDir, RegionDraft, TaskDraft, parse_numbers
from jaxplan.setup_app.validate import DRAFT, Workbench, draft_from_cell, indicators, new_draft
from jaxplan.workspace import Region

CELL = robots_dir() / "ur10" / "cells" / "thesis_cell.toml"
TASK = "right_table"
SMALL = RegionDraft("small", "box", [0.10, -0.80, 0.75], [0.17, -0.73, 0.75])


@pytest.fixture(scope="module")
def thesis():
    return draft_from_cell(CELL)


@pytest.fixture()
def draft(thesis):
    d = thesis.copy()
    d.task.regions = [RegionDraft.from_dict(SMALL.to_dict())]
    return d


@pytest.fixture()
def bench(tmp_path):
    return Workbench(OutputDir(tmp_path / "out"))


def _library_error(d: CellDraft, tmp_path) -> str:
    """What `jaxplan.load_cell` says about the same draft as a file of its own."""
    path = write_cell(d.to_dict(), tmp_path / "probe.toml")
    with pytest.raises(JaxplanError) as e:
        jaxplan.load_cell(path)
    return str(e.value).replace(str(path), "{path}")


# -- state -------------------------------------------------------------------------------------------


def test_draft_round_trips_the_cell(thesis, tmp_path, bench):
    assert thesis.task.name == TASK and [t["name"] for t in thesis.other_tasks] == ["left_bin"]
    assert CellDraft.from_dict(thesis.to_dict()).to_dict() == thesis.to_dict()
    cell = bench.load(thesis)
    shipped = jaxplan.load_cell(CELL)
    assert {n: t.digest() for n, t in cell.tasks.items()} == {n: t.digest() for n, t in shipped.tasks.items()}
    assert cell.environment_digest() == shipped.environment_digest()
    assert list(bench.out.root.rglob("*")) == [bench.out.root / ".setup", bench.out.root / DRAFT]
    other = CellDraft.from_dict(thesis.to_dict(), task="left_bin")
    assert other.task.name == "left_bin" and [t["name"] for t in other.other_tasks] == [TASK]
    with pytest.raises(InvalidInput, match="unknown task 'nope'"):
        CellDraft.from_dict(thesis.to_dict(), task="nope")


@pytest.mark.parametrize("shape", ["box", "cylinder", "sphere"])
def test_region_drafts_are_regions(shape):
    r = RegionDraft("r", shape, [0.1, -0.8, 0.7], [0.3, -0.6, 0.9], [0.2, -0.7, 0.8], 0.1)
    lo, hi = Region(**r.to_dict()).bounds()
    np.testing.assert_allclose(r.bounds(), (lo, hi))
    assert RegionDraft.from_dict(r.to_dict()).to_dict() == r.to_dict()


def test_parse_numbers():
    assert parse_numbers("[1, 2.5, -3]", 3, "q") == [1.0, 2.5, -3.0]
    assert parse_numbers("1 2 3", 3, "q") == [1.0, 2.0, 3.0]
    with pytest.raises(InvalidInput, match=r"q = '1, x, 3': expected 3 numbers"):
        parse_numbers("1, x, 3", 3, "q")
    with pytest.raises(InvalidInput, match="expected 3 finite numbers"):
        parse_numbers("1, 2", 3, "q")


def test_output_dir_refuses_paths_outside(tmp_path):
    out = OutputDir(tmp_path / "out")
    assert out.path("a/b.toml") == tmp_path / "out" / "a" / "b.toml"
    for bad in ("../x.toml", "/etc/x.toml", "a/../../x.toml", ".", ""):
        with pytest.raises(InvalidInput):
            out.path(bad)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "link").symlink_to(tmp_path)
    with pytest.raises(InvalidInput, match="outside the output directory"):
        out.path("link/x.toml")


# -- step checks: the library's own errors -----------------------------------------------------------


def test_region_min_above_max_is_the_loaders_error(draft, bench, tmp_path):
    draft.task.regions[0].min[0] = 0.5
    with pytest.raises(CellError) as e:
        bench.check("workspace", draft)
    assert "region 'small': min x = 0.5 > max x = 0.17" in str(e.value)
    assert str(e.value).replace(str(bench.out.path(DRAFT)), "{path}") == _library_error(draft, tmp_path)


def test_initial_in_the_platform_is_the_loaders_error(draft, bench, tmp_path):
    draft.task.initial[1] = -0.3
    with pytest.raises(CellError) as e:
        bench.check("configurations", draft)
    assert "collides with environment object 'platform'" in str(e.value)
    assert str(e.value).replace(str(bench.out.path(DRAFT)), "{path}") == _library_error(draft, tmp_path)


def test_restriction_excluding_the_initial_configuration(draft, bench):
    draft.task.restrictions["elbow_joint"] = [0.0, 1.0]  # the initial elbow is 1.82
    with pytest.raises(CellError, match=r"task 'right_table'.initial = .*elbow_joint = 1.82 is outside the task's "
                                         r"restriction \[0, 1\]"):
        bench.check("constraints", draft)


def test_chart_checks(draft, bench):
    bench.check("robot", draft)  # the earlier steps do not need a chart
    tilted = draft.copy()
    tilted.task.initial[4] += 0.2  # wrist 2 off -pi/2: the tool is not vertical
    bench.check("constraints", tilted)
    with pytest.raises(InvalidInput, match="task 'right_table': the initial configuration: reference configuration is "
                                           "not gripper-down"):
        bench.check("configurations", tilted)
    off = draft.copy()  # the final pose on another IK branch: wrist 2 = -3pi/2 (elbow down), the other chart
    off.task.final = [-2.8866, -1.6629, -2.1246, -0.9248, -4.7124, 0.255]
    off.task.restrictions.update(elbow_joint=[-3.2, 3.2], wrist_2_joint=[-6.3, 6.3])
    with pytest.raises(WorkspaceError, match="is not on the initial configuration's tool-vertical chart"):
        bench.check("configurations", off)


def test_workspace_reachability(draft, bench):
    _, notes = bench.check("workspace", draft)
    assert notes == []
    draft.task.regions.append(RegionDraft("far", "box", [2.5, 2.5, 0.8], [2.6, 2.6, 0.8]))
    _, notes = bench.check("workspace", draft)
    assert notes == ["cell 'ur10_thesis_cell', task 'right_table': 8 of 16 grid poses are reachable gripper-down"]
    draft.task.regions = draft.task.regions[1:]
    with pytest.raises(CellError, match="no grid pose of the task is reachable gripper-down"):
        bench.check("workspace", draft)
    draft.task.regions = [RegionDraft("thin", "box", [0.1, -0.8, 0.75], [0.12, -0.8, 0.75])]
    draft.task.step_xy = 0.0
    with pytest.raises(CellError, match="step_xy must be > 0"):
        bench.check("workspace", draft)


def test_new_draft_for_each_robot(bench):
    for name in jaxplan.available_robots():
        d = new_draft(name)
        cell, _ = bench.check("configurations", d)
        assert cell.robot.name == name and list(cell.tasks) == ["pick"]
    with pytest.raises(JaxplanError, match="unknown robot 'nope'"):
        new_draft("nope")


def test_a_robot_without_spheres_is_told_at_once_and_stopped_before_trials(bench, tmp_path):
    """A robot whose spheres are not fitted yet can be set up (a note from the first step on), but the Test and
    Generate steps refuse it: their picks and grid would not check its arm links."""
    import shutil

    from jaxplan.errors import RobotDescriptionError

    root = tmp_path / "robots"
    shutil.copytree(robots_dir() / "xarm6", root / "xarm6", ignore=shutil.ignore_patterns("cells", "spheres*"))
    shutil.copytree(robots_dir() / "end_effectors", root / "end_effectors")
    toml = root / "xarm6" / "robot.toml"
    toml.write_text("\n".join(ln for ln in toml.read_text().splitlines() if not ln.startswith("spheres =")) + "\n")
    d = new_draft(str(toml))
    _, notes = bench.check("robot", d)
    assert any("no collision spheres yet" in n and "link1" in n for n in notes)
    for step in ("test", "generate"):
        with pytest.raises(RobotDescriptionError, match=r"no collision sphere.*fit_spheres"):
            bench.check(step, d)
    from jaxplan.setup_app.generate import generate
    from jaxplan.setup_app.trial import plan_trials

    cell = bench.load(d)
    with pytest.raises(RobotDescriptionError, match="the trial picks would not check them"):
        plan_trials(cell, d.task.name, n=1)
    out = OutputDir(tmp_path / "gen")
    with pytest.raises(RobotDescriptionError, match="a grid computed for it would not check them"):
        generate(d, out, "cell.toml")
    assert not (tmp_path / "gen" / "cell.toml").exists()
    _, notes = bench.check("robot", new_draft("xarm6"))
    assert not any("collision spheres" in n for n in notes)


# -- indicators -------------------------------------------------------------------------------------------


def test_indicators(draft, bench):
    cell = bench.load(draft)
    q0 = np.asarray(draft.task.initial)
    ok = indicators(cell, TASK, q0)
    assert ok.ok and ok.tilt_deg < 0.01 and not ok.bad_spheres.any()
    q = q0.copy()
    q[1] = -0.3
    hit = indicators(cell, TASK, q)
    assert hit.environment == "platform" and hit.bad_spheres.any() and not hit.ok
    q = q0.copy()
    q[2] = 3.0  # the elbow folded onto the upper arm
    folded = indicators(cell, TASK, q)
    assert folded.self_collision and folded.restrictions.startswith("elbow_joint = 3 is outside the task's restriction")
    q = q0.copy()
    q[0] = 7.0
    assert indicators(cell, TASK, q).limits == "shoulder_pan_joint = 7 is outside its limits [-6.283, 6.283]"


def test_fanuc_coupled_limit_indicator(bench):
    cell = bench.load(new_draft("fanuc_m20ia20m"))
    q = np.asarray(cell.task("pick").q_initial)
    q[1], q[2] = 0.5, -2.8  # joint_3 - joint_2 = -3.3 below -185 deg, each joint inside its own limits
    assert np.all((q >= np.asarray(cell.robot.lower)) & (q <= np.asarray(cell.robot.upper)))
    ind = indicators(cell, "pick", q)
    assert ind.limits.startswith("coupled limit #0 (joint_3 − joint_2) = -3.3")


# -- preview: batched, padded, compiled once -----------------------------------------------------------


def test_preview_matches_reachability_and_compiles_once(draft, bench):
    from jaxplan.grid.compute import reachability
    from jaxplan.planning.chart import chart_ik_core
    from jaxplan.setup_app.preview import ReachabilityPreview
    from jaxplan.workspace import PoseGrid

    d = draft.copy()
    d.task.regions = [RegionDraft("table", "box", [-0.2, -1.05, 0.75], [0.6, -0.51, 1.03])]
    cell = bench.load(d)
    pv = ReachabilityPreview(cell.task_robot(TASK))
    pv.warm_up()
    spec = cell.task(TASK).workspace
    res = pv.compute(spec)
    _, found, any_ik = reachability(cell.task_robot(TASK), PoseGrid.from_spec(spec))
    np.testing.assert_array_equal(res.found, found)
    np.testing.assert_array_equal(res.any_ik, any_ik)
    compiled = chart_ik_core._cache_size()
    # New region sizes, a new restriction and a new initial configuration: no new compilation, well under 1 s.
    for hi_x, lo_elbow in ((0.3, 0.0), (0.5, 0.2), (0.1, 0.1)):
        d.task.regions[0].max[0] = hi_x
        d.task.restrictions["elbow_joint"] = [lo_elbow, 2.9]
        d.task.initial[0] += 0.01
        d.task.initial[5] += 0.01
        cell = bench.load(d)
        pv.set_robot(cell.task_robot(TASK))
        t = time.perf_counter()
        res = pv.compute(cell.task(TASK).workspace)
        assert time.perf_counter() - t < 1.0
        assert 0 < res.found.sum() <= len(res.found)
    assert chart_ik_core._cache_size() == compiled
    with pytest.raises(WorkspaceError, match="contains no lattice point"):
        pv.compute(dataclasses.replace(spec, regions=(Region("e", "sphere", center=(0.1, -0.8, 0.8), radius=0.02),)))


# -- planner trials ------------------------------------------------------------------------------------


def test_sample_targets_start_at_the_corners():
    from jaxplan.setup_app.trial import sample_targets
    from jaxplan.workspace import WorkspaceSpec

    spec = WorkspaceSpec(name="t", regions=(Region("a", "box", (0.0, 0.0, 0.0), (0.2, 0.1, 0.0)),
                                            Region("b", "sphere", center=(1.0, 0.0, 0.5), radius=0.1)))
    P, Y = sample_targets(spec, 12, seed=1)
    assert P[:4].tolist() == [[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.2, 0.0, 0.0], [0.2, 0.1, 0.0]]
    assert all(any(r.contains(p)[0] for r in spec.regions) for p in P)
    assert np.all((Y >= 0) & (Y < np.pi))
    with pytest.raises(InvalidInput, match="must be an integer >= 1"):
        sample_targets(spec, 0)


def test_trials_succeed_and_say_where_they_fail(draft, bench):
    from jaxplan.setup_app.trial import plan_trials

    d = draft.copy()
    d.task.regions.append(RegionDraft("far", "box", [1.5, -0.8, 0.75], [1.6, -0.8, 0.75]))  # out of reach
    cell = bench.load(d)
    rep = plan_trials(cell, TASK, n=6, seed=0, time_limit=0.3)
    assert rep.blocked is None and len(rep.trials) == 6
    near = [t for t in rep.trials if t.position[0] < 1.0]
    far = [t for t in rep.trials if t.position[0] > 1.0]
    assert near and far and all(t.success for t in near) and not any(t.success for t in far)
    assert all(t.reason == "out of reach: no IK solution inside the joint limits" for t in far)
    for t in near:
        assert t.approach in ("straight", "lift", "ompl") and t.approach_path is not None and t.seconds > 0
        np.testing.assert_allclose(t.approach_path[0], cell.task(TASK).q_initial, atol=1e-5)
        np.testing.assert_allclose(t.retract_path[-1], cell.task(TASK).q_final, atol=1e-5)
    assert rep.summary().startswith("4 of 6 targets planned")
    # A new obstacle around the initial configuration's tool (not in the file): every target says so.
    T = np.asarray(jaxplan.tool_pose(cell.task_robot(TASK), np.asarray(cell.task(TASK).q_initial, np.float32)[None]))[0]
    box = jaxplan.cell.EnvObject("crate", "box", {"center": T[:3, 3].tolist(), "size": [0.3, 0.3, 0.3]})
    env = cell.environment + (box,)
    kw: dict = {}
    for o in env:
        for k, v in o.primitives().items():
            kw.setdefault(k, []).extend(v)
    blocked = dataclasses.replace(cell, environment=env, scene=Scene.build(**kw))
    rep = plan_trials(blocked, TASK, n=2, seed=0, time_limit=0.1)
    assert rep.blocked == "initial configuration blocked: it collides with environment object 'crate'"
    assert not any(t.success for t in rep.trials) and rep.trials[0].reason == rep.blocked


# -- generate ------------------------------------------------------------------------------------------


def test_generate_writes_only_into_the_output_directory(draft, tmp_path):
    from jaxplan.grid.cells import load_task_grid
    from jaxplan.setup_app.generate import generate, grid_params

    out = OutputDir(tmp_path / "out")
    draft.name = "small_cell"
    seen = []
    res = generate(draft, out, "small.toml", params=grid_params(0.5, 1), progress=lambda *a: seen.append(a[0]))
    assert res.cell_file == out.root / "small.toml" and res.reused == []
    assert {"ik", "batch", "verify", "recording"} <= set(seen)
    cell = jaxplan.load_cell(res.cell_file)
    grid = load_task_grid(cell, TASK, res.grids[TASK])
    assert res.grids[TASK] == out.root / "grids" / "small_cell" / TASK and len(grid) == 8
    assert res.recording == out.root / "small_cell.rrd" and res.recording.is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    again = generate(draft, out, "small.toml", params=grid_params(0.5, 1), record=False)
    assert again.reused == [TASK] and again.grids == res.grids  # unchanged: not computed again
    for bad, what in (("../x.toml", "outside the output directory"), ("x.txt", "must end in .toml")):
        with pytest.raises(InvalidInput, match=what):
            generate(draft, out, bad)


def test_gui_free_modules_import_no_viser():
    import subprocess

    code = ("import sys, jaxplan.setup_app.validate, jaxplan.setup_app.trial, jaxplan.setup_app.generate, "
            "jaxplan.commands.setup\nassert 'viser' not in sys.modules, 'viser loaded'\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr


def test_task_draft_defaults_are_the_task_defaults():
    t = TaskDraft()
    from jaxplan.task import TaskGeometry
    from jaxplan.workspace import WorkspaceSpec

    g, w = TaskGeometry(), WorkspaceSpec()
    assert (t.object_diameter, t.object_height, t.approach_gap, t.storage_half) == \
        (g.object_diameter, g.object_height, g.approach_gap, g.storage_half)
    assert (t.step_xy, t.step_z, t.yaw_samples) == (w.step_xy, w.step_z, w.yaw_samples)
