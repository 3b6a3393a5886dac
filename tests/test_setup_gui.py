"""The set-up app (`jaxplan setup`) in a real browser: headless Debian chromium driven by Playwright.

The app runs as its own process (``scripts/setup_cell.py --port 0``) on the UR10 thesis cell; the test walks
all six steps on a 2 × 2 × 1 region (8 poses), screenshots every step into ``tests/artifacts/`` (step 4 before
the region is made small: the cell's table region coloured by reachability), enters a bad
value in three steps (an initial configuration inside the platform, a region with min > max, a cell file
outside the output directory) and checks that the page shows the library's own error and does not advance,
then checks that the written cell file loads and that its grid was computed. Chromium must be Debian's
(``apt-get install chromium``, the Makefile's install step does it as root): Playwright downloads no browser.
"""

from __future__ import annotations

import os
import queue
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
ARTIFACTS = ROOT / "tests" / "artifacts"
CHROMIUM = shutil.which("chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]
CELL = ROOT / "robots" / "ur10" / "cells" / "thesis_cell.toml"
TASK = "right_table"
REGION_MIN = (0.10, -0.80, 0.75)
REGION_MAX = (0.17, -0.73, 0.75)
COLLIDING = [-2.149, -0.3, 1.82, -1.1408, -1.5708, -2.149]
"""The UR10's initial configuration with the shoulder lowered into the platform the robot stands on."""

needs_chromium = pytest.mark.skipif(CHROMIUM is None, reason="Debian's chromium is not installed (apt-get install "
                                                             "chromium; `make install` does it when run as root)")


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    """The app's process on a free localhost port: ``(url, output directory)``."""
    out = tmp_path_factory.mktemp("setup") / "out"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep),
               PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, str(ROOT / "scripts" / "setup_cell.py"), "--cell", str(CELL), "--out",
                             str(out), "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=env, cwd=out.parent)
    lines: queue.Queue = queue.Queue()
    log: list[str] = []

    def pump():
        for line in proc.stdout:
            log.append(line)
            lines.put(line)

    threading.Thread(target=pump, daemon=True).start()
    url, t0 = None, time.monotonic()
    while url is None and time.monotonic() - t0 < 120:
        try:
            line = lines.get(timeout=1)
        except queue.Empty:
            if proc.poll() is not None:
                break
            continue
        if line.startswith("jaxplan setup: "):
            url = line.split()[2]
    if url is None:
        proc.kill()
        pytest.fail("the set-up app did not start:\n" + "".join(log))
    assert url.startswith("http://127.0.0.1:"), url  # localhost by default
    yield url, out
    proc.terminate()
    try:
        proc.wait(20)
    except subprocess.TimeoutExpired:
        proc.kill()


def _input(page, label: str):
    """The input(s) of the control labelled ``label`` (viser puts a label beside each control)."""
    return page.locator(f"xpath=//label[normalize-space(.)='{label}']"
                        "/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input")


def _set(page, label: str, *values) -> None:
    inputs = _input(page, label)
    for k, v in enumerate(values):
        inputs.nth(k).fill(str(v))
        inputs.nth(k).press("Enter")


def _step(page, k: int, timeout: float = 30_000) -> None:
    page.get_by_text(f"Step {k} of 6", exact=False).first.wait_for(timeout=timeout)


def _next(page, k: int) -> None:
    page.get_by_role("button", name="Next", exact=True).click()
    _step(page, k)


def _status(page, kind: str, timeout: float = 30_000) -> str:
    loc = page.locator(f'[data-status="{kind}"]')
    loc.wait_for(timeout=timeout)
    return loc.inner_text()


TIMES: dict[str, float] = {}
_T0 = [time.monotonic()]


def _shot(page, n: int) -> None:
    page.wait_for_timeout(1000)  # the WebGL canvas renders the last scene update
    page.screenshot(path=str(ARTIFACTS / f"setup_step_{n}.png"))
    TIMES[f"step {n}"] = round(time.monotonic() - _T0[0], 1)


@needs_chromium
def test_walk_all_six_steps(app):
    from playwright.sync_api import sync_playwright

    url, out = app
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    t0 = _T0[0] = time.monotonic()
    errors = {}
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(url)
        _step(page, 1, timeout=90_000)  # connected: the server sent the GUI
        TIMES["connected"] = round(time.monotonic() - t0, 1)
        close = page.locator(".mantine-Notification-closeButton")  # "software WebGL" notice
        if close.count():
            close.first.click()

        # 1 Robot: the shipped UR10 and its collision spheres.
        page.get_by_text("64 collision spheres").wait_for()
        _set(page, "Cell name", "gui_cell")
        _shot(page, 1)
        _next(page, 2)

        # 2 Constraints: the restrictions as range sliders, the chart.
        page.get_by_text("Tool-vertical chart").wait_for()
        assert page.get_by_text("shoulder_lift_joint + elbow_joint + wrist_1_joint").count()
        _shot(page, 2)
        _next(page, 3)

        # 3 Configurations: live indicators; an initial configuration in the platform is refused.
        page.locator('[data-indicator="environment"][data-ok="true"]').wait_for()
        good = _input(page, "Joint values [rad]").input_value()
        _set(page, "Joint values [rad]", ", ".join(map(str, COLLIDING)))
        page.locator('[data-indicator="environment"][data-ok="false"]').wait_for()
        page.get_by_role("button", name="Next", exact=True).click()
        errors["initial"] = _status(page, "error")
        assert "collides with environment object 'platform'" in errors["initial"]
        assert page.get_by_text("Step 3 of 6").count()  # not advanced
        _set(page, "Joint values [rad]", good)
        page.locator('[data-indicator="environment"][data-ok="true"]').wait_for()
        _shot(page, 3)
        _next(page, 4)

        # 4 Workspace: the cell's table region previewed (the screenshot), then a 2 x 2 x 1 region; min > max is refused.
        page.locator('[data-preview="ok"]').wait_for()
        _shot(page, 4)
        _set(page, "Min [m]", *REGION_MIN)
        _set(page, "Max [m]", *REGION_MAX)
        page.get_by_text("preview: 8 of 8 poses reachable").wait_for()
        _set(page, "Min [m]", 0.5)
        page.locator('[data-preview="error"]').wait_for()
        page.get_by_role("button", name="Next", exact=True).click()
        errors["region"] = _status(page, "error")
        assert "min x = 0.5 > max x = 0.17" in errors["region"]
        assert page.get_by_text("Step 4 of 6").count()
        _set(page, "Min [m]", REGION_MIN[0])
        page.get_by_text("preview: 8 of 8 poses reachable").wait_for()
        _next(page, 5)

        # 5 Test the planner: 4 sample targets (the region's corners) with the grid's method.
        _set(page, "Sample targets", 4)
        page.get_by_role("button", name="Plan samples").click()
        TIMES["plan"] = round(time.monotonic() - t0, 1)
        page.locator('[data-trials="done"]').wait_for(timeout=120_000)
        TIMES["planned"] = round(time.monotonic() - t0, 1)
        summary = page.locator('[data-summary="trials"]').inner_text()
        assert "of 4 targets planned" in summary, summary
        _shot(page, 5)
        _next(page, 6)

        # 6 Generate: a file outside the output directory is refused; then the cell and its grid.
        _set(page, "Cell file", "../outside.toml")
        page.get_by_role("button", name="Generate").click()
        errors["outside"] = _status(page, "error")
        assert "outside the output directory" in errors["outside"]
        _set(page, "Cell file", "gui_cell.toml")
        page.get_by_role("button", name="Generate").click()
        TIMES["generate"] = round(time.monotonic() - t0, 1)
        page.locator('[data-generated="done"]').wait_for(timeout=150_000)
        TIMES["generated"] = round(time.monotonic() - t0, 1)
        result = page.locator('[data-generated="done"]').inner_text()
        _shot(page, 6)
        browser.close()
    print("seconds after the page was opened:", TIMES)  # (a figure, not a bound: timed tests fail on slow machines)

    # What the app wrote: only inside the output directory; the cell loads, its grid is the task's.
    import jaxplan
    from jaxplan.cell_file import cell_to_dict, write_cell
    from jaxplan.grid.cells import load_task_grid

    assert not (out.parent / "outside.toml").exists()
    assert sorted(p.name for p in out.parent.iterdir()) == ["out"]
    cell_file = out / "gui_cell.toml"
    assert str(cell_file) in result
    cell = jaxplan.load_cell(cell_file)
    assert cell.name == "gui_cell" and list(cell.tasks) == [TASK, "left_bin"]
    region = cell.task(TASK).workspace.regions[0]
    assert region.min == pytest.approx(REGION_MIN) and region.max == pytest.approx(REGION_MAX)
    grid_dir = out / "grids" / "gui_cell" / TASK
    grid = load_task_grid(cell, TASK, grid_dir)
    assert len(grid) == 8 and grid.counts()["ok"] >= 1
    assert str(grid_dir) in result
    assert (out / "gui_cell.rrd").is_file() and str(out / "gui_cell.rrd") in result

    # The page showed the library's own messages (the draft's path in place of the file's).
    draft = out / ".setup" / "draft.toml"
    for key, edit in (("initial", lambda t: t.update(initial=COLLIDING)),
                      ("region", lambda t: t["region"][0].update(min=[0.5, *REGION_MIN[1:]]))):
        d = cell_to_dict(cell, out)
        edit(d["task"][0])
        probe = write_cell(d, out.parent / f"probe_{key}.toml")
        with pytest.raises(jaxplan.CellError) as e:
            jaxplan.load_cell(probe)
        assert errors[key] == str(e.value).replace(str(probe), str(draft)), (errors[key], str(e.value))
        probe.unlink()


def test_controls_without_a_browser(tmp_path):
    """The controls the walk above does not touch, driven on the server side: the tool gizmo's IK (nearest and a
    chosen branch), the region gizmos and shapes, adding and removing regions, changing the robot."""
    import numpy as np
    import viser

    import jaxplan
    from jaxplan.setup_app.app import SetupApp
    from jaxplan.setup_app.state import OutputDir
    from jaxplan.setup_app.validate import draft_from_cell

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = None
    try:
        app = SetupApp(server, draft_from_cell(CELL), OutputDir(tmp_path / "out"))
        app.advance()
        app.advance()
        cfg = app.steps[app.index]
        assert cfg.name == "configurations" and cfg.gizmo.visible
        robot = app.cell.task_robot(TASK)
        q0 = np.asarray(app.draft.task.initial)
        T0 = np.asarray(jaxplan.tool_pose(robot, q0[None].astype(np.float32)))[0]
        np.testing.assert_allclose(cfg.gizmo.position, T0[:3, 3], atol=1e-5)
        cfg.solve(T0[:3, 3] + [0.05, 0.0, -0.05], cfg.gizmo.wxyz)  # drag the tool 5 cm forward and down
        q1 = np.asarray(app.draft.task.initial)
        T1 = np.asarray(jaxplan.tool_pose(robot, q1[None].astype(np.float32)))[0]
        np.testing.assert_allclose(T1[:3, 3], T0[:3, 3] + [0.05, 0.0, -0.05], atol=1e-4)
        assert np.abs(q1 - q0).max() < 0.3 and T1[2, 2] < -0.9999  # the nearest branch, still gripper-down
        assert 'data-indicator="environment" data-ok="true"' in cfg.ind.content
        cfg.branch.value = "1"  # another branch: a different configuration of the same tool pose, or a clear error
        q2 = np.asarray(app.draft.task.initial)
        if app._status_kind == "error":
            assert "no IK solution inside the joint limits on branch '1'" in app.status.content
        else:
            T2 = np.asarray(jaxplan.tool_pose(robot, q2[None].astype(np.float32)))[0]
            np.testing.assert_allclose(T2[:3, 3], T1[:3, 3], atol=1e-4)
        cfg.branch.value = "nearest"
        cfg.set_q(q0)
        cfg.values.value = "1, 2"  # a bad joint-values field: the parser's message
        assert "initial joint values = &#x27;1, 2&#x27;: expected 6 finite numbers" in app.status.content
        cfg.values.value = ", ".join(map(str, q0))
        assert app._status_kind == ""  # the error went with the value
        app.advance()
        ws = app.steps[app.index]
        assert ws.name == "workspace"
        r = app.draft.task.regions[0]
        size = np.subtract(r.max, r.min)
        ws.on_move([0.3, -0.8, 0.9])
        np.testing.assert_allclose(np.add(r.min, r.max) / 2, [0.3, -0.8, 0.9])
        np.testing.assert_allclose(np.subtract(r.max, r.min), size)
        ws.on_corner([0.4, -0.7, 1.0])
        np.testing.assert_allclose(r.max, [0.4, -0.7, 1.0])
        assert tuple(ws.max.value) == pytest.approx((0.4, -0.7, 1.0))
        ws.shape.value = "cylinder"
        assert r.shape == "cylinder" and r.radius > 0 and ws.radius.visible and ws.center.visible
        ws.on_move([0.2, -0.8, 0.9])
        assert r.center[:2] == pytest.approx([0.2, -0.8])
        ws.shape.value = "sphere"
        assert r.shape == "sphere" and not ws.min.visible
        ws.add.value = None  # viser buttons: assigning fires the click callbacks
        assert [x.name for x in app.draft.task.regions] == [r.name, "region1"] and ws.sel == 1
        ws.remove.value = None
        ws.remove.value = None  # the last region cannot go
        assert len(app.draft.task.regions) == 1 and "a task needs at least one region" in app.status.content
        app.goto(0)
        app.steps[0].robot.value = "fanuc_m20ia20m"  # another robot: its own task, the environment kept
        assert app.cell.robot.name == "fanuc_m20ia20m" and len(app.cell.environment) == 13
        assert "were for the previous robot and are dropped" in app.status.content
        app.advance()
        assert "joint_3 − joint_2 ∈ [-3.2289, 4.8101] rad" in app.steps[1].coupling.content  # the J2/J3 coupling
    finally:
        if app is not None:
            app.close()
        else:
            server.stop()
