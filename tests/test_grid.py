"""The cell grid end to end on a small UR10 workspace: statuses, dense re-check of every stored
trajectory (collisions and tilt), storage round trip, corrupt files, robot hash, resume."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jaxplan
from jaxplan.grid import OK, CellGrid, GridParams, compute_grid, verify
from jaxplan.planning.checker import path_tilt_deg
from jaxplan.workspace import WorkspaceSpec

ROOT = Path(__file__).resolve().parent.parent
from conftest import PARAMS  # noqa: E402


def test_small_grid_is_verified(ur10, small_grid):
    g = small_grid
    assert len(g) == 4 * 3 * 2 * 2
    assert g.counts()["ok"] >= len(g) - 4
    ok = np.nonzero(g.ok)[0]
    # Every stored state, densely: tool vertical within 1°, no collision, ends where they should.
    tilt = np.concatenate([path_tilt_deg(ur10, g.approach[ok], g.approach_len[ok], 0.5),
                           path_tilt_deg(ur10, g.retract[ok], g.retract_len[ok], 0.5)])
    assert tilt.max() <= 1.0
    # Independently of the checker that stored them: coal on the real meshes (self-collision pairs) for a sample.
    from jaxplan.exact import ExactChecker

    exact = ExactChecker(ur10)
    for c in ok[:: max(1, len(ok) // 4)]:
        assert not exact.path_collides(g.approach[c, : g.approach_len[c]], jaxplan.Scene.build(), resolution_deg=2.0), c
    T = np.asarray(jaxplan.tool_pose(ur10, g.q[ok]))
    np.testing.assert_allclose(T[:, :3, 3], g.poses[ok, :3, 3], atol=2e-3)


def test_obstacle_invalidates_stored_paths(ur10, small_grid):
    # A box right over the start pose: every stored approach must now fail the re-check.
    q0 = np.asarray(ur10.q_initial)[None]
    p = np.asarray(jaxplan.tool_pose(ur10, q0))[0, :3, 3]
    scene = jaxplan.Scene.build(boxes=[(p, None, [0.05, 0.05, 0.05])])
    still = verify(ur10, small_grid, scene)
    assert not still[small_grid.ok].any()


def test_save_load_round_trip(tmp_path, ur10, small_grid):
    import os
    import stat

    mask = os.umask(0o022)
    try:
        out = small_grid.save(tmp_path / "g")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(out.stat().st_mode) == 0o755  # a plain mkdir's, not mkdtemp's owner-only 0o700
    back = CellGrid.load(out, ur10)
    for f in ("poses", "q", "status", "approach", "approach_len", "retract", "retract_len"):
        np.testing.assert_array_equal(getattr(back, f), getattr(small_grid, f))
    assert back.spec == small_grid.spec and back.name == "small"
    man = json.loads((out / "manifest.json").read_text())
    assert man["counts"]["ok"] == small_grid.counts()["ok"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left behind


def test_load_refuses_other_robot(tmp_path, fanuc, small_grid):
    out = small_grid.save(tmp_path / "g")
    with pytest.raises(ValueError, match=r"computed for robot 'ur10'.*not for 'fanuc_m20ia20m'"):
        CellGrid.load(out, fanuc)


def test_corrupt_and_truncated_grids(tmp_path, small_grid):
    out = small_grid.save(tmp_path / "g")
    with pytest.raises(ValueError, match=r"not a jaxplan grid"):
        CellGrid.load(tmp_path)
    bad = tmp_path / "bad"
    shutil.copytree(out, bad)
    (bad / "manifest.json").write_text("{ not json")
    with pytest.raises(ValueError, match=r"corrupt grid manifest"):
        CellGrid.load(bad)
    trunc = tmp_path / "trunc"
    shutil.copytree(out, trunc)
    for f in (trunc / "arrays").rglob("*"):
        if f.is_file() and f.stat().st_size > 64:
            f.write_bytes(f.read_bytes()[: f.stat().st_size // 2])
    with pytest.raises(ValueError, match=r"corrupt"):
        CellGrid.load(trunc)


def test_bad_grid_parameters():
    with pytest.raises(jaxplan.JaxplanError, match=r"planner = 'RRTfast': unknown planner"):
        GridParams(planner=jaxplan.PlannerConfig(planner="RRTfast"))
    with pytest.raises(jaxplan.JaxplanError, match=r"time_limit = 0.0: must be"):
        GridParams(planner=jaxplan.PlannerConfig(time_limit=0.0))
    with pytest.raises(jaxplan.JaxplanError, match=r"GridParams.planner must be a PlannerConfig"):
        GridParams(planner="RRTConnect")
    with pytest.raises(jaxplan.JaxplanError, match=r"GridParams.lift = -1.0: must be >= 0"):
        GridParams(lift=-1.0)
    with pytest.raises(jaxplan.JaxplanError, match=r"GridParams.neighbours = -1: must be an integer >= 0"):
        GridParams(neighbours=-1)
    with pytest.raises(jaxplan.JaxplanError, match=r"GridParams.neighbour_reach = 0.0: must be > 0"):
        GridParams(neighbour_reach=0.0)
    with pytest.raises(jaxplan.JaxplanError, match=r"GridParams.fill_waves = \(0.5, -1.0\): must be a sequence"):
        GridParams(fill_waves=(0.5, -1.0))
    with pytest.raises(jaxplan.JaxplanError, match=r"GridParams.shortcut_rounds = 2.5: must be an integer >= 0"):
        GridParams(shortcut_rounds=2.5)
    p = GridParams(check=jaxplan.CheckParams(margin=0.02), seed=4, fill_waves=[0.5])
    assert p.fill_waves == (0.5,)
    assert GridParams.from_dict(json.loads(json.dumps(p.to_dict()))) == p  # as stored in a manifest


def test_unreachable_workspace_is_an_error(ur10):
    far = WorkspaceSpec(name="far", min=(3.0, 3.0, 0.0), max=(3.2, 3.2, 0.1))
    with pytest.raises(ValueError, match=r"no pose of workspace 'far' is reachable"):
        compute_grid(ur10, far, PARAMS)


def test_script_rejects_bad_input_before_work(tmp_path):
    spec = tmp_path / "w.toml"
    spec.write_text('name = "w"\nmin = [0.9, 0, 0]\nmax = [0.1, 1, 1]\n')
    r = subprocess.run([sys.executable, str(ROOT / "scripts/compute_grid.py"), "--robot", "ur10", "--spec", str(spec),
                        "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "min x = 0.9 > max x = 0.1" in r.stderr
    assert not (tmp_path / "g").exists()


def test_cli_flags_override_the_spec(tmp_path):
    r = subprocess.run([sys.executable, str(ROOT / "scripts/compute_grid.py"), "--robot", "ur10", "--step-xy", "0",
                        "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "step_xy must be > 0, got 0.0" in r.stderr
    r = subprocess.run([sys.executable, str(ROOT / "scripts/compute_grid.py"), "--robot", "ur10", "--iterations", "0",
                        "--out", str(tmp_path / "g")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "PlannerConfig.iterations = 0: must be an integer >= 1" in r.stderr
    assert not (tmp_path / "g").exists()
    r = subprocess.run([sys.executable, str(ROOT / "scripts/compute_grid.py"), "--robot", "ur10", "--name", "tiny",
                        "--min", "0.35", "-0.8", "0.0", "--max", "0.42", "-0.8", "0.0", "--out", str(tmp_path / "g"),
                        "--workers", "1"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    g = CellGrid.load(tmp_path / "g")
    assert g.name == "tiny" and len(g) == 2 * 1 * 1 * 2


def test_resume_after_kill_keeps_finished_cells(tmp_path, ur10):
    """Kill -9 the script mid-OMPL, rerun the same command: finished chunks are reused."""
    spec = tmp_path / "w.toml"
    # High cells near the robot: their retract needs OMPL (every batch candidate fails), so there is work to kill.
    spec.write_text('name = "r"\nmin = [0.35, -0.44, 0.56]\nmax = [0.49, -0.37, 0.56]\nstep_xy = 0.07\nstep_z = 0.14\n')
    out = tmp_path / "g"
    cmd = [sys.executable, str(ROOT / "scripts/compute_grid.py"), "--robot", "ur10", "--spec", str(spec), "--out",
           str(out), "--workers", "1", "--time-limit", "10", "--attempts", "2", "--iterations", "1000"]
    work = out.with_name("g.work")
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    import time

    t0 = time.time()
    while time.time() - t0 < 240 and not list(work.rglob("chunk-*.npz")) and p.poll() is None:
        time.sleep(0.2)
    finished_before = {f.name for f in work.rglob("chunk-*.npz")}
    assert finished_before, "the OMPL phase produced no checkpoint before the kill"
    if p.poll() is None:
        p.kill()
    p.wait()
    assert not out.exists() or (out / "manifest.json").exists()  # never a half-written grid
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    g = CellGrid.load(out, ur10)
    assert len(g) == 3 * 2 * 1 * 2
    assert g.params["timings"]["ompl_jobs"] > 0
    assert "ompl 0/0" not in r.stdout
    assert {f.name for f in work.rglob("chunk-*.npz")} >= finished_before
    assert (g.status == OK).sum() >= 1
    # The same command uninterrupted, from scratch, gives the same cells (OMPL is seeded per job and budgeted in
    # iterations, not seconds).
    out2 = tmp_path / "h"
    r2 = subprocess.run([*cmd[:cmd.index("--out") + 1], str(out2), *cmd[cmd.index("--out") + 2:]],
                        capture_output=True, text=True, timeout=600)
    assert r2.returncode == 0, r2.stdout + r2.stderr
    h = CellGrid.load(out2, ur10)
    for f in ("status", "q", "approach_len", "retract_len", "approach", "retract"):
        np.testing.assert_array_equal(getattr(g, f), getattr(h, f), err_msg=f)


def test_revalidate_broad_phase_agrees_with_full_check(ur10, small_grid):
    from jaxplan.clutter import random_box_scene
    from jaxplan.grid import revalidate

    rng = np.random.default_rng(11)
    ok = small_grid.ok
    lost = 0
    for _ in range(6):
        scene = random_box_scene(ur10, rng, 12, np.zeros((0, 2)), low=(-0.6, -1.2, 0.0), high=(1.0, 0.3, 1.2))
        fast = revalidate(ur10, small_grid, scene)
        full = verify(ur10, small_grid, scene)
        np.testing.assert_array_equal(fast[ok], full[ok])
        lost += int((~fast[ok]).sum())
    assert lost > 0  # the scenes do invalidate some stored motions


def test_corrupt_grid_error_is_the_last_thing_printed(tmp_path, small_grid):
    """A truncated grid: the script prints the one error line and nothing after it. (Orbax's restore left
    tensorstore reads in flight in an event loop it had closed; at exit they printed ``RuntimeError: Event loop
    is closed`` tracebacks, on ~9 of 10 loads in a loop.)"""
    bad = small_grid.save(tmp_path / "bad")
    for f in (bad / "arrays").rglob("*"):
        if f.is_file() and "METADATA" not in f.name:
            f.write_bytes(f.read_bytes()[:10])
    r = subprocess.run([sys.executable, str(ROOT / "scripts/view_grid.py"), str(bad)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1, r.stderr
    assert r.stderr.startswith(f"error: corrupt or truncated grid arrays in '{bad}': ") and "tensorstore_spec" not in r.stderr
    loop = ("import jaxplan\nfrom jaxplan.grid import CellGrid\nfor _ in range(30):\n    try:\n"
            f"        CellGrid.load({str(bad)!r})\n    except jaxplan.GridFileError:\n        pass\n")
    r = subprocess.run([sys.executable, "-c", loop], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "", r.stderr[-2000:]


def test_a_script_without_a_main_guard_fails_at_once(tmp_path):
    """Spawned workers import the user's script again; without `if __name__ == "__main__":` each would compute
    the grid before failing. They fail before any work instead, and the parent says why."""
    script = tmp_path / "no_guard.py"
    script.write_text(
        "import jaxplan\n"
        "from jaxplan.grid import GridParams, compute_grid\n"
        "from jaxplan.workspace import WorkspaceSpec\n"
        "spec = WorkspaceSpec(name='tiny', shape='box', min=(0.5, -0.3, 0.1), max=(0.7, -0.1, 0.2), step_xy=0.1,\n"
        "                     step_z=0.1, yaw_samples=1)\n"
        "compute_grid(jaxplan.load_robot('ur10'), spec, GridParams(), workers=2)\n"
    )
    r = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode != 0
    assert "a grid computation started while the worker was starting" in r.stderr  # the workers, before any work
    assert r.stderr.count("Traceback") == 1  # the parent's; each worker says why in one line
    assert r.stderr.strip().splitlines()[-1].startswith("RuntimeError: a fill-in worker process died")
    assert 'if __name__ == "__main__":' in r.stderr.strip().splitlines()[-1]
