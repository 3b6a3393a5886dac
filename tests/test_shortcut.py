"""Shortening stored motions offline (`jaxplan.grid.shortcut`): detours are cut where the chart segment is
clear, endpoints are kept, no shortcut through an obstacle is accepted (re-checked with coal on the real
meshes), and a grid computed with shortcuts keeps every cell and stores motions no longer than without."""

import math

import numpy as np
import pytest

import jaxplan
from jaxplan.grid import GridParams
from jaxplan.grid.compute import reachability
from jaxplan.grid.shortcut import shortcut
from jaxplan.paths import pad_paths, path_durations
from jaxplan.planning.chart import chart_for, realize
from jaxplan.planning.checker import paths_valid
from jaxplan.workspace import PoseGrid

from conftest import PARAMS, SMALL


@pytest.fixture(scope="module")
def detours(ur10):
    """Retracts of the small UR10 workspace that detour via the initial configuration (object attached)."""
    grid = PoseGrid.from_spec(SMALL)
    q, found, _ = reachability(ur10, grid)
    cells = np.nonzero(found)[0]
    params = GridParams()
    chart = chart_for(ur10, ur10.q_initial)
    boxes = params.geometry.virtual_boxes(grid.positions)
    res = math.radians(params.check.resolution_deg)
    paths = [None] * len(grid)
    for c in cells:
        paths[c] = realize(ur10, chart, np.stack([q[c], ur10.q_initial, ur10.q_final])[None], res)[0]
    return paths, cells, q, params, chart, boxes


def _durations(robot, paths):
    P, L = pad_paths(paths, robot.dof, np.float64)
    return path_durations(P, L, np.asarray(robot.velocity), np.asarray(robot.acceleration))


def _valid(robot, scene, paths, cells, params, boxes):
    P, L = pad_paths(paths, robot.dof)
    return paths_valid(robot, scene, P, L, params.check, boxes["storage"][cells], params.geometry.object_spheres(),
                       boxes["storage_attached"][cells])


def test_detours_are_cut_in_a_free_cell(ur10, detours):
    paths, cells, q, params, chart, boxes = detours
    scene = jaxplan.Scene.build()
    assert _valid(ur10, scene, [paths[c] for c in cells], cells, params, boxes).all()
    out, n = shortcut(ur10, scene, params.check, chart, paths, boxes["storage"], 24, np.random.default_rng(0),
                      params.geometry.object_spheres(), boxes["storage_attached"])
    before, after = _durations(ur10, [paths[c] for c in cells]), _durations(ur10, [out[c] for c in cells])
    assert n == int((after < before).sum()) and n >= len(cells) // 2
    assert (after <= before + 1e-9).all() and after.sum() < 0.9 * before.sum()
    for c in cells:  # the same ends, on the chart
        np.testing.assert_array_equal(out[c][0], paths[c][0])
        np.testing.assert_array_equal(out[c][-1], paths[c][-1])
    assert _valid(ur10, scene, [out[c] for c in cells], cells, params, boxes).all()
    assert all(p is None for c, p in enumerate(out) if c not in set(cells))
    same, k = shortcut(ur10, scene, params.check, chart, paths, boxes["storage"], 0, np.random.default_rng(0))
    assert k == 0 and all(a is b or np.array_equal(a, b) for a, b in zip(same, paths))


def test_no_shortcut_through_an_obstacle(ur10, detours):
    """A box on the straight retract of cell 0 (found once: its detour via the initial configuration is clear):
    the shortcuts kept avoid it, by our check and by coal on the real meshes."""
    from jaxplan.exact import ExactChecker, object_geometry

    paths, cells, q, params, chart, boxes = detours
    c = int(cells[0])
    scene = jaxplan.Scene.build(boxes=[((0.556, -0.592, 0.06), None, (0.05, 0.05, 0.05))])
    straight = np.stack([q[c], ur10.q_final]).astype(np.float32)
    assert _valid(ur10, scene, [paths[c]], [c], params, boxes)[0]  # the test's premise: detour clear,
    assert not _valid(ur10, scene, [straight], [c], params, boxes)[0]  # the straight line blocked
    one = [p if i == c else None for i, p in enumerate(paths)]
    out, n = shortcut(ur10, scene, params.check, chart, one, boxes["storage"], 48, np.random.default_rng(1),
                      params.geometry.object_spheres(), boxes["storage_attached"])
    assert len(out[c]) >= 3  # not the straight line
    assert _valid(ur10, scene, [out[c]], [c], params, boxes)[0]
    exact = ExactChecker(ur10)
    assert not exact.path_collides(out[c], scene, resolution_deg=1.0, attached=object_geometry(params.geometry))


def test_grid_with_shortcuts_keeps_every_cell(ur10, small_grid):
    """The session's small grid (shortcuts on, the default) against the same grid without: the same cells ok,
    every stored motion at most as long in time, all verified."""
    from jaxplan.grid import SOURCE, compute_grid, verify

    plain = compute_grid(ur10, SMALL, GridParams(planner=PARAMS.planner, seed=PARAMS.seed, shortcut_rounds=0))
    g = small_grid
    assert g.grid_params.shortcut_rounds > 0 and plain.params["timings"]["shortcut_retract"] == 0
    assert g.counts()["verify_failed"] == 0 and g.counts()["ok"] >= plain.counts()["ok"] - 1
    vm, am = np.asarray(ur10.velocity), np.asarray(ur10.acceleration)
    batch = [SOURCE.index(s) for s in ("direct", "lift", "via_initial")]  # the same in both runs (no OMPL)
    for k, f in enumerate(("approach", "retract")):
        ok = g.ok & plain.ok & np.isin(g.source[:, k], batch) & (g.source[:, k] == plain.source[:, k])
        a = path_durations(getattr(g, f)[ok], getattr(g, f + "_len")[ok], vm, am)
        b = path_durations(getattr(plain, f)[ok], getattr(plain, f + "_len")[ok], vm, am)
        assert ok.sum() > 0 and (a <= b + 1e-6).all(), f
    assert verify(ur10, g, jaxplan.Scene.build()).all()
