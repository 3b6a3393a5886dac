"""A grid in workspace tiles (`jaxplan.grid.tiles`): compact blocks that partition the poses, the same grid on any
executor, every tile as computed alone, finished tiles kept across an interruption, clear errors."""

import dataclasses

import numpy as np
import pytest

from jaxplan.errors import InvalidInput, WorkspaceError
from jaxplan.grid import GridParams, compute_grid, verify
from jaxplan.grid.compute import compute_tile
from jaxplan.grid.tiles import tile_indices
from jaxplan.planning.params import PlannerConfig
from jaxplan.scene import Scene
from jaxplan.workspace import PoseGrid, WorkspaceSpec

SPEC = WorkspaceSpec(name="tiles", min=(0.35, -0.8, 0.0), max=(0.56, -0.66, 0.14), step_xy=0.07, step_z=0.14)
# A budget of planner iterations (time only a safety cap): runs on a loaded machine plan the same paths.
PARAMS = GridParams(planner=PlannerConfig(time_limit=10.0, attempts=2, iterations=1000), seed=3)
FIELDS = ("status", "q", "approach", "approach_len", "retract", "retract_len", "source", "aabb", "path_length")


@pytest.fixture(scope="module")
def tiled(ur10):
    return compute_grid(ur10, SPEC, PARAMS, tiles=3)


def test_tiles_partition_the_grid_into_compact_blocks():
    spec = WorkspaceSpec(name="b", min=(0.2, -1.0, 0.0), max=(0.9, -0.3, 0.6), step_xy=0.07, step_z=0.14, yaw_samples=3)
    grid = PoseGrid.from_spec(spec)
    step = np.array([0.07, 0.07, 0.14])
    for k in (1, 2, 5, 16):
        idx = tile_indices(grid, k)
        assert len(idx) == k
        np.testing.assert_array_equal(np.sort(np.concatenate(idx)), np.arange(len(grid)))  # every pose once
        sizes = [len(i) for i in idx]
        assert max(sizes) - min(sizes) <= 3  # at most one position (3 yaws) apart
        tile_of = np.empty(len(grid), int)
        for t, i in enumerate(idx):
            tile_of[i] = t
        _, pos = np.unique(np.round(grid.positions, 9), axis=0, return_inverse=True)
        for p in np.unique(pos):  # all yaws of a position in one tile
            assert len(set(tile_of[pos.reshape(-1) == p])) == 1
        # Compact: each tile holds at least half of the lattice positions of its bounding box.
        for i in idx:
            P = np.unique(np.round(grid.positions[i], 9), axis=0)
            assert len(P) >= 0.5 * np.prod(np.round((P.max(0) - P.min(0)) / step) + 1)
    with pytest.raises(ValueError, match="tiles must be >= 1"):
        tile_indices(grid, 0)
    with pytest.raises(ValueError, match="at most one tile per position"):
        tile_indices(grid, len(grid) + 1)


def test_tiled_grid_is_verified_and_the_same_on_a_process_pool(ur10, tiled):
    assert tiled.params["tiles"]["count"] == 3 and len(tiled.params["tiles"]["tasks"]) == 3
    assert tiled.counts()["ok"] >= 0.9 * tiled.params["reachable_on_chart"] > 0
    assert verify(ur10, tiled, Scene.build()).all()
    pooled = compute_grid(ur10, SPEC, PARAMS, tiles=3, workers=2)  # single-threaded worker processes
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(pooled, f), getattr(tiled, f), err_msg=f)


def test_every_tile_is_as_computed_alone(ur10, tiled):
    params = dataclasses.replace(PARAMS, geometry=PARAMS.geometry.resolve(ur10))
    idx = tile_indices(PoseGrid.from_spec(SPEC), 3)
    for i in (0, 2):
        part = compute_tile(ur10, SPEC, params, Scene.build(), idx[i], None)
        for f in ("status", "q", "approach_len", "retract_len", "source", "poses"):
            np.testing.assert_array_equal(getattr(tiled, f)[idx[i]], getattr(part, f), err_msg=f)
        for f, n in (("approach", "approach_len"), ("retract", "retract_len")):
            T = getattr(part, f).shape[1]
            np.testing.assert_array_equal(getattr(tiled, f)[idx[i], :T], getattr(part, f), err_msg=f)
            rest = getattr(tiled, f)[idx[i], T:]  # padding up to the longest tile: the last waypoint, zeros if none
            L = getattr(part, n)
            last = getattr(part, f)[np.arange(len(L)), np.maximum(L, 1) - 1] * (L > 0)[:, None]
            np.testing.assert_array_equal(rest, np.broadcast_to(last[:, None], rest.shape), err_msg=f)


def test_an_interrupted_tiled_run_keeps_its_finished_tiles(tmp_path, ur10, tiled):
    class Stop(Exception):
        pass

    def stop_after_one(phase, done, total, info):
        if phase == "tiles" and "ok" in info:
            raise Stop

    with pytest.raises(Stop):
        compute_grid(ur10, SPEC, PARAMS, tiles=3, checkpoint_dir=tmp_path, progress=stop_after_one)
    assert len(list(tmp_path.glob("tiles-*/tile-*/manifest.json"))) == 1
    g = compute_grid(ur10, SPEC, PARAMS, tiles=3, checkpoint_dir=tmp_path)
    assert len(g.params["tiles"]["tasks"]) == 2  # the finished tile was not computed again
    for f in FIELDS:
        np.testing.assert_array_equal(getattr(g, f), getattr(tiled, f), err_msg=f)


def test_a_tile_out_of_reach_is_unreachable_not_an_error(ur10):
    spec = WorkspaceSpec(name="far", min=(0.5, -0.7, 0.1), max=(2.6, -0.7, 0.1), step_xy=0.7, step_z=0.14)
    g = compute_grid(ur10, spec, PARAMS, tiles=2)
    far = g.poses[:, 0, 3] > 1.5
    assert far.any() and (g.status[far] == 1).all()  # unreachable
    assert (g.status[~far] != 1).any()


def test_bad_tile_counts_are_clear_errors(ur10):
    with pytest.raises(InvalidInput, match="tiles must be an integer >= 1, got 0"):
        compute_grid(ur10, SPEC, PARAMS, tiles=0)
    with pytest.raises(WorkspaceError, match="workspace 'tiles': 1000 tiles for a grid of 24 positions: at most one tile per position"):
        compute_grid(ur10, SPEC, PARAMS, tiles=1000)


def test_tiles_are_submitted_heaviest_first(ur10, monkeypatch):
    """`tile_order`: the tiles whose probed cells no straight motion serves go first (longest processing time
    first), tiles of equal estimate in the seeded shuffled order; with a real check it is a permutation."""
    import jaxplan.grid.compute as compute

    grid = PoseGrid.from_spec(SPEC)
    index = tile_indices(grid, 3)
    q_cell, found, _ = compute.reachability(ur10, grid)
    order = compute.tile_order(ur10, Scene.build(), PARAMS, grid, index, q_cell, found)
    assert sorted(order.tolist()) == [0, 1, 2]
    heavy = {1: 2.0, 2: 1.0}  # tile -> blocked straight motions per probed cell (approach and retract)
    tile_of = np.empty(len(grid), int)
    for t, ix in enumerate(index):
        tile_of[ix] = t
    calls = []

    def probe(robot, scene, params, chart, q_from, q_to, q_lift, lift_ok, cells, boxes, attached=None, *rest):
        assert not lift_ok.any()  # the straight candidate only
        calls.append(len(cells))
        blocked = np.array([heavy.get(tile_of[c], 0.0) > (1.0 if attached is None else 0.0) for c in cells])
        return np.where(blocked, 0, 1).astype(np.int8), [None] * len(cells)

    monkeypatch.setattr(compute, "batch_candidates", probe)
    order = compute.tile_order(ur10, Scene.build(), PARAMS, grid, index, q_cell, found)
    assert order.tolist() == [1, 2, 0] and len(calls) == 2  # one batched check per kind for every tile
    assert calls[0] == sum(min(compute.TILE_PROBE, int(found[ix].sum())) for ix in index)
    heavy = {}
    shuffled = np.random.default_rng(abs(int(PARAMS.seed))).permutation(3)
    assert compute.tile_order(ur10, Scene.build(), PARAMS, grid, index, q_cell, found).tolist() == shuffled.tolist()
