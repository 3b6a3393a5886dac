"""Serving grid cells from their neighbours' motions (`jaxplan.grid.neighbours`): the subset OMPL plans first
is spread out, a neighbour's motion plus a chart segment ends where the cell needs it, nothing invalid is
accepted, and a pair is checked once."""

import math

import numpy as np
import pytest

import jaxplan
from jaxplan.grid import GridParams
from jaxplan.grid.compute import reachability
from jaxplan.grid.neighbours import NeighbourReuse, spread
from jaxplan.paths import pad_paths
from jaxplan.planning.chart import chart_for, realize
from jaxplan.planning.checker import paths_valid
from jaxplan.workspace import PoseGrid

from conftest import SMALL


def test_spread_keeps_points_apart_and_covers_the_rest():
    rng = np.random.default_rng(0)
    q = rng.uniform(-1, 1, (200, 6))
    keep = spread(q, 0.8)
    assert 1 < len(keep) < 200 and keep[0] == 0
    d = np.linalg.norm(q[keep][:, None] - q[keep][None], axis=-1) + np.eye(len(keep)) * 9
    assert d.min() >= 0.8
    rest = np.setdiff1d(np.arange(200), keep)
    assert (np.linalg.norm(q[rest][:, None] - q[keep][None], axis=-1).min(1) < 0.8).all()  # every dropped one is near
    np.testing.assert_array_equal(spread(q, 0.0), np.arange(200))
    assert len(spread(q[:0], 1.0)) == 0


@pytest.fixture(scope="module")
def small(ur10):
    """The small UR10 workspace's poses, chart configurations, reachable cells, chart and virtual boxes."""
    grid = PoseGrid.from_spec(SMALL)
    q, found, _ = reachability(ur10, grid)
    params = GridParams()
    return (grid, q, np.nonzero(found)[0], params, chart_for(ur10, ur10.q_initial),
            params.geometry.virtual_boxes(grid.positions))


def test_neighbour_motions_end_at_the_cell_and_are_valid(ur10, small):
    grid, q, cells, params, chart, boxes = small
    res = math.radians(params.check.resolution_deg)
    # A box on one cell's pose: nothing may serve that cell; every other cell is served from cell 0's approach.
    blocked = int(cells[-1])
    p = grid.positions[blocked]
    scene = jaxplan.Scene.build(boxes=[((p[0], p[1], p[2] + 0.05), None, (0.06, 0.06, 0.06))])
    paths = [None] * len(grid)
    seed = int(cells[0])
    paths[seed] = realize(ur10, chart, np.stack([ur10.q_initial, q[seed]])[None], res)[0]
    reuse = NeighbourReuse(ur10, scene, params.check, chart, q, boxes["storage"], "approach", reach=10.0)
    out = reuse.serve(paths, cells)
    assert seed not in out and blocked not in out
    assert len(out) >= 8  # (a neighbour below a cell cannot serve it: the path would cross its storage surface)
    for c, path in out.items():
        np.testing.assert_allclose(path[0], ur10.q_initial, atol=1e-6)
        np.testing.assert_allclose(path[-1], q[c], atol=1e-6)
        assert np.abs(np.diff(path, axis=0)).max() <= res + 1e-5 or chart.linear
    P, L = pad_paths(list(out.values()), ur10.dof)
    assert paths_valid(ur10, scene, P, L, params.check, boxes["storage"][list(out)]).all()
    # The pairs tried are not tried again: a second call finds nothing new to check.
    n = len(reuse.tried)
    assert reuse.serve(paths, np.array([blocked])) == {} and len(reuse.tried) == n
    # Retracts: the segment to the neighbour, then the neighbour's retract (object attached).
    rpaths = [None] * len(grid)
    rpaths[seed] = realize(ur10, chart, np.stack([q[seed], ur10.q_final])[None], res)[0]
    rr = NeighbourReuse(ur10, jaxplan.Scene.build(), params.check, chart, q, boxes["storage"], "retract",
                        params.geometry.object_spheres(), boxes["storage_attached"], reach=10.0)
    rout = rr.serve(rpaths, cells[1:4])
    assert rout and all(np.allclose(v[0], q[c]) and np.allclose(v[-1], ur10.q_final) for c, v in rout.items())


def test_reach_and_k_bound_the_candidates(ur10, small):
    grid, q, cells, params, chart, boxes = small
    paths = [None] * len(grid)
    paths[int(cells[0])] = realize(ur10, chart, np.stack([ur10.q_initial, q[cells[0]]])[None], 0.02)[0]
    far = NeighbourReuse(ur10, jaxplan.Scene.build(), params.check, chart, q, boxes["storage"], "approach", reach=1e-3)
    assert far.serve(paths, cells[1:]) == {} and not far.tried
    off = NeighbourReuse(ur10, jaxplan.Scene.build(), params.check, chart, q, boxes["storage"], "approach", k=0)
    assert off.serve(paths, cells[1:]) == {}


def test_grid_serves_cells_from_neighbours_and_verifies_them(ur10):
    """High cells on the far side whose retracts need OMPL: with reuse, OMPL plans fewer of them, the others are
    served by a neighbour's retract; every one verified and clear of the real meshes (coal)."""
    from jaxplan.exact import ExactChecker, object_geometry
    from jaxplan.grid import SOURCE, compute_grid, verify
    from jaxplan.planning.params import PlannerConfig
    from jaxplan.workspace import WorkspaceSpec

    spec = WorkspaceSpec(name="far", min=(0.35, -0.44, 0.56), max=(0.56, -0.44, 0.56), step_xy=0.07, step_z=0.14)
    planner = PlannerConfig(time_limit=0.5, attempts=2)
    off = compute_grid(ur10, spec, GridParams(planner=planner, seed=3, neighbours=0))
    on = compute_grid(ur10, spec, GridParams(planner=planner, seed=3))
    assert on.params["timings"]["ompl_jobs"] < off.params["timings"]["ompl_jobs"]
    assert on.counts()["ok"] >= off.counts()["ok"] - 1
    nb = np.nonzero(on.ok & (on.source == SOURCE.index("neighbour")).any(1))[0]
    assert len(nb) > 0 and on.params["timings"]["neighbour_reused"] >= len(nb)
    assert verify(ur10, on, jaxplan.Scene.build()).all()
    exact = ExactChecker(ur10)
    obj = object_geometry(on.grid_params.geometry)
    for c in nb:
        assert not exact.path_collides(on.approach[c, : on.approach_len[c]], jaxplan.Scene.build(), resolution_deg=1.0)
        assert not exact.path_collides(on.retract[c, : on.retract_len[c]], jaxplan.Scene.build(), resolution_deg=1.0,
                                       attached=obj)
