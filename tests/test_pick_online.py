"""Online picks beyond the grid's part: the direct chart motion, the gripper's symmetry, repair from the last clear
state, batches equal to single queries, scenes of changing size without recompiling, goal sets."""

import dataclasses
import re

import numpy as np

import jaxplan
from jaxplan.pick import PickParams, PickPlanner, dense_recheck
from jaxplan.pick import planner as planner_mod
from jaxplan.planning import checker
from jaxplan.planning.params import PlannerConfig
from jaxplan.scene import Scene
from jaxplan.timing import parameterize
from jaxplan.workspace import gripper_down

FAST = PickParams(full=PlannerConfig(time_limit=0.5, attempts=1, repeats=1),
                  repair=PlannerConfig(time_limit=0.5, attempts=1, repeats=1),
                  short=PlannerConfig(time_limit=0.1, attempts=1, repeats=1))
GRID_ONLY = dataclasses.replace(FAST, shortcut=False)
STORED = dataclasses.replace(GRID_ONLY, warp=False)  # stored + short motion (warped motions: test_pick_warp.py)


def _yaw(T):
    return float(np.arctan2(T[1, 0], T[0, 0]))


def test_direct_motion_is_taken_when_it_is_quicker_and_clear(ur10, small_grid):
    c = int(np.nonzero(small_grid.ok)[0][4])
    T = small_grid.poses[c].astype(float).copy()
    T[:3, 3] += [0.01, 0.02, 0.0]
    direct = PickPlanner(ur10, small_grid, params=FAST).plan_approach(T)
    grid = PickPlanner(ur10, small_grid, params=STORED).plan_approach(T)
    assert direct.success and direct.mode == "direct" and [lab for _, lab in direct.segments] == ["online"]
    assert grid.success and grid.mode == "grid"
    assert direct.predicted_s < grid.predicted_s  # ranked by predicted executed time
    assert direct.trajectory.time_from_start[-1] < grid.trajectory.time_from_start[-1]
    assert dense_recheck(ur10, Scene.build(), direct.path)
    np.testing.assert_allclose(np.asarray(jaxplan.tool_pose(ur10, direct.path[-1][None]))[0, :3, 3], T[:3, 3], atol=2e-3)


def test_parallel_gripper_never_turns_the_wrist_the_long_way(ur10, small_grid):
    """Symmetry 2: a target at the cell's yaw + 170° is grasped at yaw − 10°: the online segment turns wrist 3 by
    about 10°, not 170°."""
    assert ur10.grasp_symmetry == 2
    pp = PickPlanner(ur10, small_grid, params=STORED)
    for c in np.nonzero(small_grid.ok)[0][:6]:
        P = small_grid.poses[c].astype(float)
        T = gripper_down(P[:3, 3][None] + [0.0, 0.01, 0.0], np.array([_yaw(P) + np.radians(170.0)]))[0]
        res = pp.plan_approach(T)
        assert res.success and res.mode == "grid", res.reason
        start = res.segments[1][0]
        turn = np.degrees(np.abs(res.path[-1][5] - res.path[start][5]))
        assert turn <= 25.0, (c, turn)


def test_join_of_stored_and_online_motion_is_blended_and_rechecked(ur10, small_grid, monkeypatch):
    """The arm passes the join of the stored and the online segment without stopping (quicker than stopping
    there); a blend that fails the re-check (here: its samples tilted 29°) is dropped for the unblended motion."""
    from jaxplan import timing

    c = int(np.nonzero(small_grid.ok)[0][3])
    P = small_grid.poses[c].astype(float)
    T = gripper_down(P[:3, 3][None] + [0.03, -0.02, 0.0], np.array([_yaw(P) + np.radians(20.0)]))[0]
    blended = PickPlanner(ur10, small_grid, params=STORED).plan_approach(T)
    stop = PickPlanner(ur10, small_grid, params=dataclasses.replace(STORED, blend=0.0)).plan_approach(T)
    assert blended.success and stop.success and blended.mode == stop.mode == "grid"
    speed = lambda r: np.linalg.norm(r.trajectory.velocities, axis=1)[1:-1]  # noqa: E731
    assert speed(stop).min() == 0.0  # stops at the join
    assert speed(blended).min() > 0.0  # passes it
    assert blended.trajectory.duration < stop.trajectory.duration
    assert dense_recheck(ur10, Scene.build(), blended.path)
    np.testing.assert_allclose(blended.path[-1], stop.path[-1])

    def tilted(path, deviation, segments=None):
        b = timing.blend(path, deviation, segments)
        for i, j in b.windows:
            b.path[i + 1 : j, 4] += 0.5  # wrist 2 off the chart: the tool tilts
        return b

    monkeypatch.setattr(planner_mod, "blend", tilted)
    dropped = PickPlanner(ur10, small_grid, params=STORED).plan_approach(T)
    assert dropped.success
    np.testing.assert_array_equal(dropped.path, stop.path)


def test_exact_fallback_serves_what_the_sphere_model_rejects(ur10, small_grid, monkeypatch):
    """Where the spheres find no clear goal (here: made to reject every state) and no option serves, the planner
    plans on the real meshes: the motion ends at the target, keeps the tool vertical and is clear by coal."""
    from jaxplan.exact import ExactChecker
    from jaxplan.planning.checker import path_tilt_deg

    c = int(np.nonzero(small_grid.ok)[0][2])
    T = small_grid.poses[c].astype(float).copy()
    T[:3, 3] += [0.02, 0.0, 0.0]
    scene = Scene.build(boxes=[(T[:3, 3] + [0.0, 0.35, -0.1], None, [0.05, 0.05, 0.05])])
    pp = PickPlanner(ur10, small_grid, scene, params=GRID_ONLY)
    monkeypatch.setattr(pp, "_serve", lambda options, attached: [None] * len(options))
    monkeypatch.setattr(pp, "_states", lambda q, attached=False: np.zeros(len(q), bool))
    res = pp.plan_approach(T)
    assert res.success and res.mode == "exact_plan", res.reason
    np.testing.assert_allclose(np.asarray(jaxplan.tool_pose(ur10, res.path[-1][None]))[0, :3, 3], T[:3, 3], atol=2e-3)
    assert path_tilt_deg(ur10, res.path[None], np.array([len(res.path)]))[0] <= 1.0
    assert not ExactChecker(ur10).path_collides(res.path, scene, resolution_deg=1.0)
    off = PickPlanner(ur10, small_grid, scene, params=dataclasses.replace(GRID_ONLY, exact=None))
    monkeypatch.setattr(off, "_serve", lambda options, attached: [None] * len(options))
    monkeypatch.setattr(off, "_states", lambda q, attached=False: np.zeros(len(q), bool))
    assert not off.plan_approach(T).success


def test_blocked_stored_approach_is_repaired_from_its_clear_part(ur10, small_grid):
    """A box on the late part of the cells' stored approaches: a repair keeps the stored prefix (which starts at the
    initial configuration) and plans only the rest; every result is clear of the box."""
    from jaxplan.paths import densify

    pp = PickPlanner(ur10, small_grid, params=GRID_ONLY)
    flange = ur10.link_names.index(ur10.tool_link)
    modes = []
    for c in np.nonzero(small_grid.ok)[0][::7][:5]:
        A = small_grid.approach[c, : small_grid.approach_len[c]].astype(float)
        dense = densify(A, np.radians(1.0))
        q = dense[int(0.7 * len(dense))]
        p = np.asarray(jaxplan.link_poses(ur10, q[None].astype(np.float32)))[0, flange, :3, 3]
        scene = Scene.build(boxes=[(p + [0.0, 0.0, 0.05], None, [0.03] * 3)])
        pp.set_scene(scene)
        res = pp.plan_approach(small_grid.poses[c].astype(float))
        modes.append(res.mode)
        if res.success:
            assert dense_recheck(ur10, scene, res.path)
        if res.mode == "repair":
            assert [lab for _, lab in res.segments] == ["stored", "online"]
            np.testing.assert_allclose(res.path[0], np.asarray(ur10.q_initial), atol=1e-5)
            assert "repaired" in res.reason
    assert "repair" in modes, modes


def test_batch_answers_equal_single_answers(ur10, small_grid):
    rng = np.random.default_rng(3)
    ok = np.nonzero(small_grid.ok)[0]
    P = small_grid.poses[rng.choice(ok, 6), :3, 3] + rng.uniform(-0.04, 0.04, (6, 3))
    Ts = gripper_down(P, rng.uniform(-np.pi, np.pi, 6))
    pp = PickPlanner(ur10, small_grid, Scene.build(boxes=[([0.9, 0.4, 0.3], None, [0.1] * 3)]), params=FAST)
    batch = pp.plan_approaches(Ts)
    for T, b in zip(Ts, batch):
        s = pp.plan_approach(T)
        assert (b.mode, b.cell, b.success) == (s.mode, s.cell, s.success)
        if b.success:
            np.testing.assert_allclose(b.path, s.path, atol=1e-6)


def test_batch_with_blocked_targets_equals_single_answers(ur10, small_grid):
    """Picks the grid serves and picks whose every IK branch collides (a box at the gripper), in one batch: the
    batched fallback (goal sets in one call, their mesh check in one call) answers each as a single query does."""
    ok = np.nonzero(small_grid.ok)[0]
    P = small_grid.poses[ok, :3, 3]
    far = np.argsort(-np.linalg.norm(P[:, :2] - P[0, :2], axis=1))  # the cells farthest from cell 0 first
    Ts = small_grid.poses[ok[[far[0], far[1], 0]]].astype(float)  # two served, the last one blocked
    flange = ur10.link_names.index(ur10.tool_link)
    pp = PickPlanner(ur10, small_grid, params=FAST)
    goals = pp.goal_configs(Ts[2], clear=False)
    tips = np.asarray(jaxplan.link_poses(ur10, goals.astype(np.float32)))[:, flange, :3, 3]
    pp.set_scene(Scene.build(boxes=[(p, None, [0.02] * 3) for p in tips]))
    assert len(pp.goal_configs(Ts[2])) == 0
    batch = pp.plan_approaches(Ts)
    assert [b.success for b in batch[:2]] == [True, True] and batch[2].mode in ("failed", "exact_plan"), batch
    for T, b in zip(Ts, batch):
        s = pp.plan_approach(T)
        assert (b.mode, b.cell, b.success, b.reason) == (s.mode, s.cell, s.success, s.reason)


def test_options_ending_in_collision_skip_their_path_checks(ur10, small_grid, monkeypatch):
    """After the first round, an option whose target configuration collides fails on that one state: with every
    IK branch of the target blocked, nothing but the first round's paths is checked (no line, no warp, and no
    stored approach: with no clear goal there is no repair to need its verdict)."""
    pp = PickPlanner(ur10, small_grid, params=dataclasses.replace(FAST, exact=None))
    c = int(np.nonzero(small_grid.ok)[0][3])
    T = small_grid.poses[c].astype(float)
    all_ = pp.goal_configs(T, clear=False)
    flange = ur10.link_names.index(ur10.tool_link)
    tips = np.asarray(jaxplan.link_poses(ur10, all_.astype(np.float32)))[:, flange, :3, 3]
    pp.set_scene(Scene.build(boxes=[(p, None, [0.03] * 3) for p in tips]))
    checked, ends = [], []
    check, end_states = pp._check_ranked, pp._end_states
    monkeypatch.setattr(pp, "_check_ranked", lambda paths, attached, ranked: checked.append(list(paths)) or
                        check(paths, attached, ranked))
    monkeypatch.setattr(pp, "_end_states", lambda o, attached: ends.append(len(o)) or end_states(o, attached))
    res = pp.plan_approach(T)
    assert not res.success and "IK branches of the target collide or come within the" in res.reason
    assert re.search(r"[1-9][0-9]* end in collision at the target", res.reason), res.reason
    assert len(checked[0]) >= 1 and not any(checked[1:]) and len(ends) == 1 and ends[0] >= 1


def test_scenes_of_any_size_up_to_the_capacity_reuse_the_compiled_code(ur10, small_grid):
    """The bug this guards: every new obstacle-count bucket (1, 9, 17, 33, 65 boxes; point clouds) compiled anew."""
    pp = PickPlanner(ur10, small_grid, params=GRID_ONLY)
    c = int(np.nonzero(small_grid.ok)[0][2])
    T = small_grid.poses[c].astype(float)
    far = lambda k: [([3.0 + 0.3 * i, 2.0, 0.2], None, [0.05] * 3) for i in range(k)]  # noqa: E731
    pp.set_scene(Scene.build(boxes=far(1)))
    assert pp.plan_approach(T).mode == "grid"
    cores = (checker._valid_core, checker._near_valid_core, checker._near_groups_core, planner_mod._branches_packed)
    before = [f._cache_size() for f in cores]
    rng = np.random.default_rng(0)
    for k in (9, 17, 33, 64):
        pp.set_scene(Scene.build(boxes=far(k)))
        assert pp.plan_approach(T).mode == "grid"
    for n in (10, 1000, 5000):
        pp.set_point_cloud(rng.uniform([-4.0, 3.0, 0.0], [4.0, 3.5, 2.0], (n, 3)), 0.05)
        assert pp.plan_approach(T).mode == "grid"
    assert [f._cache_size() for f in cores] == before


def test_goal_set_holds_every_clear_branch(ur10, small_grid):
    pp = PickPlanner(ur10, small_grid, params=dataclasses.replace(FAST, exact=None))  # the spheres' goal set alone
    c = int(np.nonzero(small_grid.ok)[0][0])
    T = small_grid.poses[c].astype(float)
    all_ = pp.goal_configs(T, clear=False)
    assert len(all_) >= 2  # both symmetric yaws
    for q in all_:
        np.testing.assert_allclose(np.asarray(jaxplan.tool_pose(ur10, q[None]))[0, :3, 3], T[:3, 3], atol=2e-3)
    # a box at the forearm of the branches (the symmetric ones differ in wrist 3 only): none is left, and the
    # fallback says so instead of planning to a colliding goal
    p = np.asarray(jaxplan.link_poses(ur10, all_[:1].astype(np.float32)))[0, 3, :3, 3]
    pp.set_scene(Scene.build(boxes=[(p, None, [0.02] * 3)]))
    assert len(pp.goal_configs(T)) == 0
    res = pp.plan_approach(T)
    assert not res.success and f"all {len(all_)} IK branches of the target collide or come within" in res.reason


def test_readme_example_runs_and_nothing_compiles_after_warm_up(ur10, small_grid, tmp_path, monkeypatch):
    """The README's online example, verbatim but for the grid's path and the cache; after its `warm_up` no query
    compiles, whatever the scene's size (the benchmark's `compiles_after_warmup`)."""
    import re
    from pathlib import Path

    import jax.monitoring as mon

    text = (Path(__file__).resolve().parent.parent / "README.md").read_text()
    code = re.search(r"## Online pick planning.*?```python\n(.*?)```", text, re.S).group(1)
    small_grid.save(tmp_path / "grid")
    assert '"grids/ur10_default"' in code
    code = code.replace('"grids/ur10_default"', repr(str(tmp_path / "grid")))
    code = code.replace("int(np.nonzero(grid.ok)[0][100])", "int(np.nonzero(grid.ok)[0][10])")
    assert "jaxplan.enable_compilation_cache()" in code  # (a library user's start-up; the tests keep the cache off)
    code = code.replace("jaxplan.enable_compilation_cache()", "pass")
    monkeypatch.chdir(tmp_path)
    ns: dict = {}
    exec(compile(code, "<the README example>", "exec"), ns)
    res, planner = ns["res"], ns["planner"]
    assert res.success and ns["back"].success and len(ns["many"]) == 2 and (tmp_path / "approach.json").is_file()
    compiles = []
    mon.register_event_duration_secs_listener(
        lambda e, d, **k: compiles.append(e) if e == "/jax/core/compile/backend_compile_duration" else None)
    rng = np.random.default_rng(1)
    ok = np.nonzero(small_grid.ok)[0]
    for k, n in ((0, 0), (7, 0), (30, 200), (64, 3000)):
        boxes = [([2.5 + 0.2 * i, -2.0, 0.3], None, [0.05] * 3) for i in range(k)]
        base = Scene.build(boxes=boxes)
        if n:
            planner.set_point_cloud(rng.uniform([-3.0, 2.5, 0.0], [3.0, 3.0, 1.5], (n, 3)), 0.05, base)
        else:
            planner.set_scene(base)
        T = small_grid.poses[rng.choice(ok)].astype(float)
        T[:3, 3] += rng.uniform(-0.03, 0.03, 3)
        r = planner.plan_approach(T)
        assert r.success, r.reason
        planner.plan_retract(r.path[-1])
        planner.plan_approaches(np.stack([T] * 3))
    q = np.asarray(ur10.q_initial, np.float64)
    for edges, length in ((2, 0.01), (2, 3.0), (5, 0.5), (40, 6.0), (200, 20.0)):  # what a pick's path may be
        W = q + np.cumsum(rng.normal(0.0, length / edges / 2.5, (edges + 1, ur10.dof)), 0)
        parameterize(W, planner._vmax, planner._amax, ur10.joint_names, **planner_mod.TIMING)
    assert compiles == [], len(compiles)


def test_options_with_equal_predicted_times_are_told_apart():
    """Options are compared by identity: two with the same predicted time (e.g. symmetric direct variants) once made
    the check rounds fail with numpy's ambiguous truth value."""
    from jaxplan.pick.planner import _Option

    a, b, c = (_Option(1.0, "direct", np.zeros(6)), _Option(1.0, "direct", np.zeros(6)), _Option(2.0, "grid", np.ones(6)))
    opts = [a, b, c]
    opts.remove(c)
    opts.insert(1, c)
    assert opts == [a, c, b] and a != b
