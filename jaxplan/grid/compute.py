"""Computing a cell grid (thesis §4.2): reachability, batch candidates, OMPL fill-in, shortcuts, verification.

Pipeline, batch first: every grid pose is solved by the analytic IK at once; the branch on the initial
configuration's tool-vertical chart nearest the initial configuration is kept; cheap candidate paths
(straight, and via a lift waypoint above the cell) are checked for all cells in one batched call; only
the cells left over go to OMPL (`jaxplan.grid.fill`), planning in the chart's 4 coordinates in a process
pool, in waves: a spread-out subset first, and between waves the others try their served neighbours'
motions (`jaxplan.grid.neighbours`). Motions with corners are shortened on the chart in batched rounds
(`jaxplan.grid.shortcut`). Every stored trajectory is then verified densely (§4.2.5, `jaxplan.grid.verify`).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import time
from pathlib import Path
from typing import Callable

import jax.numpy as jnp
import numpy as np

from jaxplan._pytree import tree_fingerprint
from jaxplan.errors import GridFileError, InvalidInput, WorkspaceError
from jaxplan.grid.executors import LocalExecutor, check_not_bootstrapping
from jaxplan.grid.fill import Executor, ResumeStore, fill_in
from jaxplan.grid.neighbours import NeighbourReuse, spread
from jaxplan.grid.params import GridParams
from jaxplan.grid.shortcut import shortcut
from jaxplan.grid.store import APPROACH_FAILED, OK, RETRACT_FAILED, SOURCE, UNREACHABLE, VERIFY_FAILED, CellGrid
from jaxplan.grid.tiles import TileStore, merge_tiles, subset, tile_indices
from jaxplan.grid.verify import verify
from jaxplan.grid.worker import worker_inputs
from jaxplan.ik import check_poses
from jaxplan.paths import pad_paths, path_lengths
from jaxplan.planning.chart import VerticalChart, align_to_chart, chart_for, chart_ik, chart_ik_core, realize
from jaxplan.planning.checker import paths_valid, swept_aabbs
from jaxplan.robot import Robot
from jaxplan.scene import Scene
from jaxplan.workspace import PoseGrid, WorkspaceSpec, gripper_down

Progress = Callable[[str, int, int, dict], None]


def _log(progress: Progress | None, phase: str, done: int, total: int, **info) -> None:
    if progress is not None:
        progress(phase, done, total, info)


def reachability(robot: Robot, grid: PoseGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IK for every pose at once. Returns ``q (M, dof)`` on the initial configuration's chart nearest
    it, ``found (M,)`` and ``ik_reachable (M,)`` (any IK branch inside the joint limits at all)."""
    chart = chart_for(robot, robot.q_initial)
    T = jnp.asarray(check_poses(grid.poses))
    ref = jnp.broadcast_to(robot.q_initial, (len(grid), robot.dof))
    q, found, any_ik = chart_ik_core(robot, chart, T, ref)
    return np.asarray(q), np.asarray(found), np.asarray(any_ik)


def lift_configs(robot: Robot, grid: PoseGrid, q_cell: np.ndarray, lift: float) -> tuple[np.ndarray, np.ndarray]:
    """The chart configuration ``lift`` metres above each cell, nearest the cell's own."""
    T = gripper_down(grid.positions + np.array([0.0, 0.0, lift]), grid.yaws)
    return chart_ik(robot, chart_for(robot, robot.q_initial), T, q_cell)


@dataclasses.dataclass
class _Motions:
    """Work arrays of one motion kind (approach or retract) for all cells."""

    paths: list
    source: np.ndarray
    time: np.ndarray

    @staticmethod
    def empty(M: int) -> "_Motions":
        return _Motions([None] * M, np.zeros(M, np.int8), np.zeros(M, np.float32))


def batch_candidates(
    robot: Robot,
    scene: Scene,
    params: GridParams,
    chart: VerticalChart,
    q_from: np.ndarray,
    q_to: np.ndarray,
    q_lift: np.ndarray,
    lift_ok: np.ndarray,
    cells: np.ndarray,
    boxes: np.ndarray,
    attached: np.ndarray | None = None,
    boxes_attached: np.ndarray | None = None,
) -> tuple[np.ndarray, list[np.ndarray | None]]:
    """Try the straight and the lift-waypoint candidate for ``cells`` in one batched check each.

    ``q_from``/``q_to`` are ``(dof,)`` (shared) or ``(M, dof)`` (per cell); ``q_lift (M, dof)``.
    Returns ``source (len(cells),)`` (0 none, 1 direct, 2 lift) and the chosen joint paths.
    """
    n = len(cells)
    src = np.zeros(n, np.int8)
    chosen: list[np.ndarray | None] = [None] * n
    res = math.radians(params.check.resolution_deg)
    per_cell = lambda q: np.asarray(q)[cells] if np.ndim(q) == 2 else np.broadcast_to(q, (n, robot.dof))  # noqa: E731
    qf, qt = per_cell(q_from), per_cell(q_to)
    todo = np.arange(n)
    for kind in (1, 2):
        if kind == 2:
            todo = todo[lift_ok[cells[todo]]]
        if len(todo) == 0:
            break
        if kind == 1:
            corners = np.stack([qf[todo], qt[todo]], 1)
        else:
            corners = np.stack([qf[todo], q_lift[cells[todo]], qt[todo]], 1)
        paths = realize(robot, chart, corners, res)
        lengths = np.full(len(todo), paths.shape[1])
        ok = paths_valid(
            robot, scene, paths, lengths, params.check, boxes[cells[todo]], attached,
            None if boxes_attached is None else boxes_attached[cells[todo]],
        )
        for i in np.nonzero(ok)[0]:
            src[todo[i]] = kind
            chosen[todo[i]] = paths[i]
        todo = todo[~ok]
    return src, chosen


def compute_grid(
    robot: Robot,
    spec: WorkspaceSpec,
    params: GridParams = GridParams(),
    scene: Scene | None = None,
    *,
    workers: int = 1,
    checkpoint_dir: str | os.PathLike | None = None,
    progress: Progress | None = None,
    executor: Executor | None = None,
    tiles: int = 1,
) -> CellGrid:
    """Compute the cell grid of ``spec`` for ``robot`` (see the module docstring for the pipeline).

    ``checkpoint_dir`` keeps the OMPL results of finished cells so that an interrupted run, started
    again with the same arguments, continues where it stopped. ``executor`` runs the OMPL fill-in
    shards (`jaxplan.grid.executors.Executor`; default: a local process pool of ``workers``).
    ``tiles > 1`` runs the whole pipeline per block of the workspace instead, the blocks in parallel on the
    executor (`jaxplan.grid.tiles`): the way to spread a dense grid over workers or machines.
    """
    from jaxplan.description import require_collision_spheres

    require_collision_spheres(robot, "a grid computed for it")  # an arm link without spheres is never checked
    if executor is None and workers > 1:
        check_not_bootstrapping()  # before any work: a script without a main guard re-runs in each worker
    if not isinstance(tiles, int) or tiles < 1:
        raise InvalidInput(f"tiles must be an integer >= 1, got {tiles!r}")
    scene = scene if scene is not None else Scene.build()
    params = dataclasses.replace(params, geometry=params.geometry.resolve(robot))  # stored resolved
    grid = PoseGrid.from_spec(spec)
    _, final_on = align_to_chart(robot, chart_for(robot, robot.q_initial), np.asarray(robot.q_final)[None])
    if not bool(np.asarray(final_on)[0]):
        raise WorkspaceError(f"{robot.name}: the final configuration {np.asarray(robot.q_final).tolist()} is not on "
                             "the initial configuration's tool-vertical chart")
    if tiles > 1:
        return _compute_tiled(robot, spec, params, scene, grid, tiles, workers, checkpoint_dir, progress, executor)
    return _compute(robot, spec, params, scene, grid, workers, checkpoint_dir, progress, executor)


def compute_tile(robot: Robot, spec: WorkspaceSpec, params: GridParams, scene: Scene, index: np.ndarray,
                 checkpoint_dir: str | None) -> CellGrid:
    """The tile of the grid of ``spec`` made of its poses ``index (K,)`` (one block of
    `jaxplan.grid.tiles.tile_indices`), the whole pipeline on them with the fill-in inline: the task a tile worker
    runs. ``params`` must be resolved."""
    return _compute(robot, spec, params, scene, subset(PoseGrid.from_spec(spec), np.asarray(index)), 1, checkpoint_dir,
                    None, None, tile=True)


TILE_PROBE = 16
"""Cells per tile whose straight approach and retract `tile_order` checks to estimate the tile's cost."""


def tile_order(robot: Robot, scene: Scene, params: GridParams, grid: PoseGrid, index: list[np.ndarray],
               q_cell: np.ndarray, found: np.ndarray) -> np.ndarray:
    """The order the tiles ``index`` are submitted in: the heaviest first (longest-processing-time-first list
    scheduling), so that no costly tile starts last and bounds the wall time while the other workers idle.

    A tile's cost is mostly its motions that no straight chart line serves (lift points, neighbours, OMPL,
    shortcuts; dense UR10 grid: 2 s for a tile of straight motions, 20–30 s for one half blocked). It is estimated
    from the straight approach and retract of `TILE_PROBE` evenly spread reachable cells of each tile (``q_cell
    (M, dof)``, ``found (M,)`` from `reachability`), one batched check of each kind for all tiles. Equal estimates
    keep a seeded shuffled order (heavy tiles cluster in space, and the bisection numbers neighbours one after
    another). Returns tile indices ``(len(index),)``."""
    shuffled = np.random.default_rng(abs(int(params.seed))).permutation(len(index))
    rank = np.empty(len(index), np.int64)
    rank[shuffled] = np.arange(len(index))
    picks = [ix[found[ix]] for ix in index]
    picks = [r[np.unique(np.linspace(0, len(r) - 1, TILE_PROBE).astype(int))] if len(r) else r for r in picks]
    cells = np.concatenate(picks).astype(np.int64)
    owner = np.repeat(np.arange(len(index)), [len(r) for r in picks])
    if len(cells) == 0:
        return shuffled
    chart = chart_for(robot, robot.q_initial)
    boxes = params.geometry.virtual_boxes(grid.positions)
    no_lift = np.zeros(len(grid), bool)  # the straight candidate only
    src_a, _ = batch_candidates(robot, scene, params, chart, np.asarray(robot.q_initial), q_cell, q_cell, no_lift, cells,
                                boxes["storage"])
    src_r, _ = batch_candidates(robot, scene, params, chart, q_cell, np.asarray(robot.q_final), q_cell, no_lift, cells,
                                boxes["storage"], params.geometry.object_spheres(), boxes["storage_attached"])
    blocked = (src_a != 1).astype(np.float64) + (src_r != 1)
    share = np.bincount(owner, blocked, len(index)) / np.maximum(np.bincount(owner, minlength=len(index)), 1)
    return np.lexsort((rank, -share))


def _compute_tiled(robot, spec, params, scene, grid, tiles, workers, checkpoint_dir, progress, executor) -> CellGrid:
    """`compute_grid` in ``tiles`` blocks run as tasks on ``executor``; finished tiles are kept in ``checkpoint_dir``."""
    t0 = time.perf_counter()
    try:
        index = tile_indices(grid, tiles)
    except ValueError as e:
        raise WorkspaceError(f"workspace {spec.name!r}: {e}") from None
    q_cell, found, ik_any = reachability(robot, grid)  # here too (a fraction of a second): the clear error comes first
    _log(progress, "ik", len(grid), len(grid), reachable=int(found.sum()), ik_reachable=int(ik_any.sum()))
    if not found.any():
        raise _unreachable(robot, spec, int(ik_any.sum()), len(grid))
    store = TileStore(checkpoint_dir, fingerprint(robot, spec, params, scene), tiles) if checkpoint_dir else None
    parts: list[CellGrid | None] = [store.load(i, robot, len(ix)) if store else None for i, ix in enumerate(index)]
    todo = ([int(i) for i in tile_order(robot, scene, params, grid, index, q_cell, found) if parts[i] is None]
            if any(p is None for p in parts) else [])  # a fully resumed run has nothing to order
    if executor is not None and not hasattr(executor, "map_tasks"):
        raise TypeError(f"executor {type(executor).__name__} cannot run grid tiles: it has no map_tasks "
                        "(jaxplan.grid.executors.Executor)")
    own = executor is None
    executor = executor if executor is not None else LocalExecutor(workers)
    local = bool(getattr(executor, "local_files", False))  # a task on another machine keeps no files here
    stats: list[dict] = []
    tasks = [(robot, spec, params, scene, index[i], str(store.work(i)) if store and local else None) for i in todo]
    done = tiles - len(todo)
    _log(progress, "tiles", done, tiles, resumed=done)
    try:
        for j, part, st in executor.map_tasks(compute_tile, tasks):
            i = todo[j]
            parts[i] = part
            if store is not None:
                store.add(i, part)
            stats.append({"tile": i, "poses": len(index[i]), **st})
            done += 1
            ok = sum(int(p.ok.sum()) for p in parts if p is not None)
            rate = len(stats) / (time.perf_counter() - t0)
            _log(progress, "tiles", done, tiles, ok=ok, eta_s=(tiles - done) / rate)
    finally:
        if own:
            executor.close()
    g = merge_tiles(spec, grid, index, parts)
    g.params["timings"]["total_s"] = time.perf_counter() - t0  # the wall time (the phases are worker seconds)
    g.params["tiles"] = {"count": tiles, "tasks": stats}
    _log(progress, "verify", len(g), len(g), **g.counts())
    return g


def _unreachable(robot: Robot, spec: WorkspaceSpec, ik_reachable: int, M: int) -> WorkspaceError:
    return WorkspaceError(f"no pose of workspace {spec.name!r} is reachable by {robot.name} within its joint "
                          f"restrictions ({ik_reachable} of {M} have any IK solution)")


def _compute(robot, spec, params, scene, grid, workers, checkpoint_dir, progress, executor, tile=False) -> CellGrid:
    """The pipeline of `compute_grid` on the poses of ``grid`` (all of the spec's, or one ``tile``'s: none of its
    poses reachable is then no error)."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    M = len(grid)
    chart = chart_for(robot, robot.q_initial)

    # 1. Reachability.
    q_cell, found, ik_any = reachability(robot, grid)
    q_lift, lift_ok = lift_configs(robot, grid, q_cell, params.lift)
    timings["ik_s"] = time.perf_counter() - t0
    _log(progress, "ik", M, M, reachable=int(found.sum()), ik_reachable=int(ik_any.sum()))
    if not found.any() and not tile:
        raise _unreachable(robot, spec, int(ik_any.sum()), M)

    # 2. Batch candidates for every reachable cell; the fill-in workers start loading meanwhile.
    t1 = time.perf_counter()
    boxes = params.geometry.virtual_boxes(grid.positions)
    obj = params.geometry.object_spheres()
    own = executor is None
    executor = executor if executor is not None else LocalExecutor(workers)
    with contextlib.ExitStack() as stack:
        if own:
            stack.callback(executor.close)  # the pool's processes end with stage 3, also on an error
        if hasattr(executor, "prepare"):
            executor.prepare(worker_inputs(robot, scene, params, chart, q_cell, boxes))
        cells = np.nonzero(found)[0]
        app, ret = _Motions.empty(M), _Motions.empty(M)
        via: set = set()  # cells whose via-initial retracts were tried
        src, paths = batch_candidates(
            robot, scene, params, chart, np.asarray(robot.q_initial), q_cell, q_lift, lift_ok, cells, boxes["storage"]
        )
        for c, s, p in zip(cells, src, paths):
            app.source[c], app.paths[c] = s, p
        src, paths = batch_candidates(
            robot, scene, params, chart, q_cell, np.asarray(robot.q_final), q_lift, lift_ok, cells, boxes["storage"],
            obj, boxes["storage_attached"],
        )
        for c, s, p in zip(cells, src, paths):
            ret.source[c], ret.paths[c] = s, p
        _retract_via_initial(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok, via)
        timings["batch_s"] = time.perf_counter() - t1
        n_batch = int(sum(1 for c in cells if app.paths[c] is not None and ret.paths[c] is not None))
        _log(progress, "batch", len(cells), len(cells), both=n_batch)

        # 3. OMPL fill-in for the motions the batch could not serve, in waves, neighbours reused in between.
        t2 = time.perf_counter()
        store = ResumeStore(checkpoint_dir, fingerprint(robot, spec, params, scene)) if checkpoint_dir else None
        n_jobs, n_reused = _fill_waves(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok,
                                       via, executor, store, progress)
    timings["ompl_s"] = time.perf_counter() - t2
    timings["ompl_jobs"] = n_jobs
    timings["neighbour_reused"] = n_reused

    # 3b. Shorten the stored motions that have corners (random chart shortcuts, checked in batches).
    t = time.perf_counter()
    rng = np.random.default_rng(params.seed)
    both = {c for c in cells if app.paths[c] is not None and ret.paths[c] is not None}
    for m, att, vba in ((app, None, None), (ret, obj, boxes["storage_attached"])):
        short, n = shortcut(robot, scene, params.check, chart, [m.paths[c] if c in both else None for c in range(M)],
                            boxes["storage"], params.shortcut_rounds, rng, att, vba)
        for c in both:
            m.paths[c] = short[c]
        timings["shortcut_" + ("approach" if m is app else "retract")] = n
    timings["shortcut_s"] = time.perf_counter() - t

    # 4. Assemble and verify (§4.2.5).
    t3 = time.perf_counter()
    status = np.full(M, UNREACHABLE, np.int8)
    for c in cells:
        status[c] = OK if (app.paths[c] is not None and ret.paths[c] is not None) else (
            APPROACH_FAILED if app.paths[c] is None else RETRACT_FAILED)
    A, A_len = pad_paths([app.paths[c] if status[c] == OK else None for c in range(M)], robot.dof)
    R, R_len = pad_paths([ret.paths[c] if status[c] == OK else None for c in range(M)], robot.dof)
    g = CellGrid(
        name=spec.name, spec=spec, robot_name=robot.name, robot_hash=robot.model_hash,
        params={"grid": params.to_dict()},
        poses=grid.poses.astype(np.float32), q=np.where(found[:, None], q_cell, 0.0).astype(np.float32),
        status=status, approach=A, approach_len=A_len, retract=R, retract_len=R_len,
        plan_time=np.stack([app.time, ret.time], -1),
        path_length=np.stack([path_lengths(A, A_len), path_lengths(R, R_len)], -1).astype(np.float32),
        source=np.stack([app.source, ret.source], -1) * (status == OK)[:, None],
        aabb=np.stack([swept_aabbs(robot, A, A_len, params.check.resolution_deg),
                       swept_aabbs(robot, R, R_len, params.check.resolution_deg, obj)], 1),
    )
    bad = ~verify(robot, g, scene, params)
    g = dataclasses.replace(g, status=np.where(bad, VERIFY_FAILED, g.status).astype(np.int8))
    timings["verify_s"] = time.perf_counter() - t3
    timings["total_s"] = time.perf_counter() - t0
    g.params["timings"] = timings
    g.params["ik_reachable"] = int(ik_any.sum())
    g.params["reachable_on_chart"] = int(found.sum())
    _log(progress, "verify", M, M, **g.counts())
    return g


def _fill_waves(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok, via, executor,
                store, progress) -> tuple[int, int]:
    """Stage 3 of `compute_grid`: before each OMPL wave, every cell still lacking a motion tries its served
    neighbours' (`NeighbourReuse`) and, for retracts, the batch's via-initial candidates; then OMPL plans a
    spread-out subset of the rest (``params.fill_waves``; the last wave all of them). A job OMPL failed is not
    planned again. Returns the OMPL job count and the motions served by neighbours."""
    reuse = {
        "approach": NeighbourReuse(robot, scene, params.check, chart, q_cell, boxes["storage"], "approach",
                                   k=params.neighbours, reach=params.neighbour_reach),
        "retract": NeighbourReuse(robot, scene, params.check, chart, q_cell, boxes["storage"], "retract", obj,
                                  boxes["storage_attached"], k=params.neighbours, reach=params.neighbour_reach),
    }
    planned: set = set()
    n_jobs = n_reused = 0
    wave = 0
    while True:
        for kind, m in (("approach", app), ("retract", ret)):
            if kind == "retract":  # the cell's own candidates first, for cells whose approach is new
                _retract_via_initial(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok, via)
            need = [c for c in cells if m.paths[c] is None and (kind == "approach" or app.paths[c] is not None)]
            for c, p in reuse[kind].serve(m.paths, np.asarray(need, int)).items():
                m.paths[c], m.source[c] = p, SOURCE.index("neighbour")
                n_reused += 1
        jobs = []
        for kind, m in (("approach", app), ("retract", ret)):
            need = np.asarray([c for c in cells if m.paths[c] is None and (int(c), kind) not in planned
                               and (kind == "approach" or app.paths[c] is not None)], int)
            spacing = params.fill_waves[wave] if wave < len(params.fill_waves) else 0.0
            jobs += [(int(c), kind) for c in need[spread(q_cell[need], spacing)]]
        if not jobs:
            return n_jobs, n_reused
        planned.update(jobs)
        n_jobs += len(jobs)
        results = fill_in(robot, scene, params, chart, q_cell, boxes, jobs, store=store, progress=progress,
                          executor=executor)
        for (c, kind), (path, dt) in results.items():
            m = app if kind == "approach" else ret
            m.time[c] += dt
            if path is not None:
                m.paths[c], m.source[c] = path, SOURCE.index("ompl")
        wave += 1


def _retract_via_initial(robot, scene, params, chart, cells, app, ret, boxes, obj, q_cell, q_lift, lift_ok, tried) -> None:
    """More batch candidates for retracts, each one batched call for all cells still lacking one,
    checked with the object attached: (a) the cell's own approach reversed, then initial → final;
    (b) straight up to the lift waypoint, then to the initial and the final configuration. A cell is tried
    once (``tried``, the set of cells tried so far, is updated)."""
    res = math.radians(params.check.resolution_deg)
    ends = np.stack([np.asarray(robot.q_initial), np.asarray(robot.q_final)])[None]
    tail = realize(robot, chart, ends, res)[0]
    todo = [c for c in cells if ret.paths[c] is None and app.paths[c] is not None and c not in tried]
    tried.update(todo)
    for variant in ("reverse", "lift"):
        need = [c for c in todo if ret.paths[c] is None]
        if variant == "lift":
            need = [c for c in need if lift_ok[c]]
        need = np.asarray(need, int)
        if len(need) == 0:
            continue
        if variant == "reverse":
            heads = [app.paths[c][::-1] for c in need]
        else:
            corners = np.stack([q_cell[need], q_lift[need], np.broadcast_to(ends[0, 0], (len(need), robot.dof))], 1)
            heads = list(realize(robot, chart, corners, res))
        P, L = pad_paths([np.concatenate([h, tail[1:]]) for h in heads], robot.dof)
        ok = paths_valid(robot, scene, P, L, params.check, boxes["storage"][need], obj, boxes["storage_attached"][need])
        for i in np.nonzero(ok)[0]:
            c = need[i]
            ret.paths[c], ret.source[c] = P[i, : L[i]], SOURCE.index("via_initial")


def fingerprint(robot: Robot, spec: WorkspaceSpec, params: GridParams, scene: Scene) -> str:
    """What a grid's motions depend on (robot model, workspace, parameters, fixed scene): the key of its
    resume checkpoints."""
    h = hashlib.sha256()
    h.update(robot.model_hash.encode())  # guard: resume fingerprint (robot)
    h.update(json.dumps(spec.to_dict(), sort_keys=True).encode())  # guard: resume fingerprint (workspace)
    h.update(json.dumps(params.to_dict(), sort_keys=True).encode())  # guard: resume fingerprint (parameters)
    h.update(tree_fingerprint(scene).encode())  # guard: resume fingerprint (scene)
    return h.hexdigest()[:16]




def load_or_compute(robot: Robot, spec: WorkspaceSpec, path: str | os.PathLike, params: GridParams = GridParams(),
                    *, workers: int = 1, progress: Progress | None = None) -> CellGrid:
    """The grid stored at ``path`` if it is one for ``robot`` with these ``spec`` and ``params``; otherwise
    it is computed (resumable from ``<path>.work``) and saved there."""
    path = Path(path)
    try:
        g = CellGrid.load(path, robot)
        resolved = dataclasses.replace(params, geometry=params.geometry.resolve(robot))
        if g.spec == spec and g.params.get("grid") == resolved.to_dict():
            return g
    except GridFileError:
        pass
    g = compute_grid(robot, spec, params, workers=workers, checkpoint_dir=path.with_name(path.name + ".work"),
                     progress=progress)
    g.save(path)
    return g


__all__ = ["batch_candidates", "compute_grid", "compute_tile", "fingerprint", "lift_configs", "load_or_compute", "reachability"]
