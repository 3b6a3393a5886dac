"""Online pick planning: provenance, fallbacks, never a colliding or tilted trajectory (checked densely
and with coal's exact distances on the sphere model), compile-once query path, bad input."""

import dataclasses

import coal
import numpy as np
import pytest

import jaxplan
from jaxplan import collision as C
from jaxplan.clutter import random_box_scene
from jaxplan.paths import densify
from jaxplan.pick import PickParams, PickPlanner, dense_recheck
from jaxplan.planning import checker
from jaxplan.planning.params import PlannerConfig
from jaxplan.scene import voxel_spheres
from jaxplan.workspace import gripper_down

FAST = PickParams(full=PlannerConfig(time_limit=0.3, attempts=1, repeats=1), short=PlannerConfig(time_limit=0.1, attempts=1, repeats=1),
                  shortcut=False)  # most tests look at the grid's part; the shortcut has its own tests
STORED = dataclasses.replace(FAST, warp=False)  # stored + short motion (warped motions: test_pick_warp.py)


def _target(p, yaw=0.0):
    return gripper_down(np.asarray([p], float), np.asarray([yaw]))[0]


def _random_scene(rng, robot, target, k=4):
    """Boxes around the cell, clear of the start and of a column over the target."""
    return random_box_scene(robot, rng, k, target[:2, 3], low=(-1.0, -1.3, 0.0), high=(1.0, 0.6, 1.3), capacity=8)


def _coal_clear(robot, scene, path, attached=None, stride=3):
    """Exact sphere-vs-box distances with coal along the densified path."""
    q = densify(path, np.radians(1.0))[::stride].astype(np.float32)
    centers = np.asarray(C.sphere_centers(robot, q))
    radii = np.asarray(robot.sphere_radius)
    boxes = [(np.asarray(scene.box_center[i], float), np.asarray(scene.box_R[i], float), np.asarray(scene.box_half[i], float))
             for i in range(scene.box_mask.shape[0]) if bool(scene.box_mask[i])]
    geoms = [(coal.Box(*(2 * h)), coal.Transform3s(R, c)) for c, R, h in boxes]
    worst = np.inf
    for b in range(len(q)):
        for s in range(robot.num_spheres):
            o1 = coal.CollisionObject(coal.Sphere(float(radii[s])), coal.Transform3s(np.eye(3), centers[b, s].astype(float)))
            for g, T in geoms:
                d = coal.distance(o1, coal.CollisionObject(g, T), coal.DistanceRequest(), coal.DistanceResult())
                worst = min(worst, d)
    return worst


def test_plan_approach_uses_a_stored_cell(ur10, small_grid):
    pp = PickPlanner(ur10, small_grid, params=STORED)
    c = int(np.nonzero(small_grid.ok)[0][5])
    T = small_grid.poses[c].astype(float).copy()
    T[:3, 3] += [0.02, -0.015, 0.01]
    res = pp.plan_approach(T)
    assert res.success and res.mode == "grid" and res.cell >= 0
    assert [lab for _, lab in res.segments] == ["stored", "online"]
    q_end = res.path[-1]
    np.testing.assert_allclose(np.asarray(jaxplan.tool_pose(ur10, q_end[None]))[0, :3, 3], T[:3, 3], atol=2e-3)
    assert dense_recheck(ur10, pp.scene, res.path)
    tr = res.trajectory
    assert np.all(np.abs(tr.velocities) <= np.asarray(ur10.velocity) * (1 + 1e-6))
    assert tr.to_dict()["trajectory"]["joint_names"] == list(ur10.joint_names)


def test_blocked_stored_paths_fall_back_to_a_full_plan(ur10, small_grid):
    c = int(np.nonzero(small_grid.ok)[0][0])
    T = small_grid.poses[c].astype(float)
    # Block every stored approach by a box over the start's flange position: stored paths all start there.
    flange = ur10.link_names.index(ur10.tool_link)
    p0 = np.asarray(jaxplan.link_poses(ur10, np.asarray(ur10.q_initial)[None]))[0, flange, :3, 3]
    pp = PickPlanner(ur10, small_grid, C.Scene.build(boxes=[(p0 + [0.0, 0.0, 0.3], None, [0.02] * 3)]), params=FAST)
    assert pp.plan_approach(T).mode == "grid"
    pp.set_scene(C.Scene.build(boxes=[(p0 + [0.0, 0.0, 0.12], None, [0.03] * 3)]))
    res = pp.plan_approach(T)
    assert res.mode in ("repair", "full_plan", "failed") and "collide" in res.reason
    if res.success:
        assert dense_recheck(ur10, pp.scene, res.path)


def test_no_cell_near_is_a_documented_fallback(ur10, small_grid):
    pp = PickPlanner(ur10, small_grid, params=FAST)
    res = pp.plan_approach(_target([0.2, -0.5, 0.3]))
    assert res.mode in ("full_plan", "failed") and "no ok cell within 10 cm" in res.reason


_EXACT = {}


def _exact(robot):
    from jaxplan.exact import ExactChecker

    return _EXACT.setdefault(robot.model_hash, ExactChecker(robot))


def test_reliability_200_random_scenes(ur10, small_grid):
    """Never a colliding or tilted trajectory: dense re-check of every result, coal on a subset."""
    rng = np.random.default_rng(7)
    pp = PickPlanner(ur10, small_grid, params=FAST)
    ok_cells = np.nonzero(small_grid.ok)[0]
    modes = {}
    coal_checked = 0
    for i in range(200):
        c = ok_cells[rng.integers(len(ok_cells))]
        T = gripper_down(small_grid.poses[c, :3, 3][None] + rng.uniform(-0.05, 0.05, (1, 3)), rng.uniform(-np.pi, np.pi, 1))[0]
        pp.set_scene(_random_scene(rng, ur10, T))
        res = pp.plan_approach(T)
        modes[res.mode] = modes.get(res.mode, 0) + 1
        if not res.success:
            continue
        if res.mode == "exact_plan":  # planned and checked on the real meshes (the spheres rejected it): coal
            assert not _exact(ur10).path_collides(res.path, pp.scene, resolution_deg=1.0), f"query {i} collides"
        else:
            assert dense_recheck(ur10, pp.scene, res.path), f"query {i} returned a colliding/tilted path"
        np.testing.assert_allclose(np.asarray(jaxplan.tool_pose(ur10, res.path[-1][None]))[0, :3, 3], T[:3, 3], atol=2e-3)
        tilt = np.degrees(np.asarray(jaxplan.tool_tilt(ur10, densify(res.path, np.radians(0.5)).astype(np.float32))))
        assert tilt.max() <= 1.0
        if i % 20 == 0:
            assert _coal_clear(ur10, pp.scene, res.path, stride=5) > 0.0
            coal_checked += 1
    assert modes.get("grid", 0) >= 150, modes
    assert coal_checked >= 8


def test_plan_retract_with_object(ur10, small_grid):
    pp = PickPlanner(ur10, small_grid, params=STORED)
    c = int(np.nonzero(small_grid.ok)[0][3])
    grasp = small_grid.q[c].astype(float).copy()
    grasp[0] += 0.02  # a grasp configuration near the cell, still on the chart
    res = pp.plan_retract(grasp)
    assert res.success and [lab for _, lab in res.segments] == ["online", "stored"]
    assert dense_recheck(ur10, pp.scene, res.path, attached=pp.gparams.geometry.object_spheres())
    np.testing.assert_allclose(res.path[-1], np.asarray(ur10.q_final), atol=1e-4)


def test_second_query_with_other_scene_does_not_recompile(ur10, small_grid):
    pp = PickPlanner(ur10, small_grid, C.Scene.build(boxes=[([1.5, 1.5, 0.2], None, [0.1] * 3)]), params=FAST)
    c = int(np.nonzero(small_grid.ok)[0][2])
    T = small_grid.poses[c].astype(float)
    pp.plan_approach(T)
    before = [f._cache_size() for f in (checker._valid_core, checker._near_valid_core, checker._near_groups_core)]
    pp.set_scene(C.Scene.build(boxes=[([1.4, 1.2, 0.3], None, [0.05] * 3), ([-1.2, 1.0, 0.5], None, [0.1] * 3)]))
    res = pp.plan_approach(T)
    assert res.mode == "grid"
    assert [f._cache_size() for f in (checker._valid_core, checker._near_valid_core, checker._near_groups_core)] == before


def test_point_cloud_becomes_spheres(ur10, small_grid):
    pts = np.random.default_rng(0).uniform([0.9, 0.3, 0.0], [1.1, 0.5, 0.2], (5000, 3))
    sph = voxel_spheres(pts, 0.05)
    assert 20 <= len(sph) <= 100 and all(abs(r - 0.05 * np.sqrt(3) / 2) < 1e-12 for _, r in sph)
    pp = PickPlanner(ur10, small_grid, params=FAST)
    scene = pp.set_point_cloud(pts, 0.05)
    assert scene.counts()["sphere"] == len(sph)


def test_named_motions_round_trip_and_recheck(tmp_path, ur10, small_grid):
    pp = PickPlanner(ur10, small_grid, params=FAST)
    path = np.stack([np.asarray(ur10.q_final), np.asarray(ur10.q_initial)])
    pp.save_named("final_to_initial", path, tmp_path)
    pp2 = PickPlanner(ur10, small_grid, params=FAST)
    assert pp2.load_named(tmp_path) == ["final_to_initial"]
    assert pp2.named("final_to_initial").success
    p0 = np.asarray(jaxplan.tool_pose(ur10, np.asarray(ur10.q_initial)[None]))[0, :3, 3]
    pp2.set_scene(C.Scene.build(boxes=[(p0, None, [0.05] * 3)]))
    assert not pp2.named("final_to_initial").success


def test_bad_queries_are_clear(ur10, fanuc, small_grid):
    pp = PickPlanner(ur10, small_grid, params=FAST)
    T = np.eye(4)
    T[0, 3] = np.nan
    with pytest.raises(ValueError, match=r"non-finite"):
        pp.plan_approach(T)
    with pytest.raises(ValueError, match=r"not gripper-down"):
        pp.plan_approach(np.eye(4))
    with pytest.raises(ValueError, match=r"computed for robot 'ur10'"):
        PickPlanner(fanuc, small_grid)
    res = pp.plan_approach(_target([3.0, 3.0, 0.2]))
    assert not res.success and res.mode == "failed" and "unreachable" in res.reason
    with pytest.raises(ValueError, match=r"target pose #1 is not gripper-down"):
        pp.plan_approaches(np.stack([_target([0.5, -0.7, 0.1]), np.eye(4)]))
    with pytest.raises(jaxplan.errors.SceneError, match=r"65 boxes exceed the live-scene capacity of 64"):
        pp.set_scene(C.Scene.build(boxes=[([2.0 + i, 2.0, 0.0], None, [0.01] * 3) for i in range(65)]))


def test_pick_recording_colours_segments(tmp_path, ur10, small_grid):
    from rerun.chunk import RrdReader

    from jaxplan.viz import record_pick

    pp = PickPlanner(ur10, small_grid, C.Scene.build(boxes=[([1.5, 1.5, 0.2], None, [0.1] * 3)]), params=STORED)
    c = int(np.nonzero(small_grid.ok)[0][4])
    T = small_grid.poses[c].astype(float).copy()
    T[:3, 3] += [0.01, 0.01, 0.02]
    res = pp.plan_approach(T)
    out = record_pick(ur10, pp.scene, [res], tmp_path / "p.rrd", [T])
    ents = {ch.entity_path for ch in RrdReader(str(out)).store().stream()}
    assert "/world/motions/0/0_stored" in ents and "/world/motions/0/1_online" in ents
    assert "/world/scene/boxes" in ents and "/world/robot/forearm_link" in ents


def _tilted(T, deg, axis=0):
    """``T`` turned by ``deg`` about its own x (axis 0) or y (axis 1) axis."""
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    R = np.eye(3)
    i, j = (1, 2) if axis == 0 else (2, 0)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    out = T.copy()
    out[:3, :3] = T[:3, :3] @ R
    return out


def test_a_target_within_the_tilt_tolerance_is_planned_gripper_down(ur10, small_grid):
    """A camera's target a fraction of a degree off vertical is accepted (tolerance 1°) and planned for the
    gripper-down pose at its position and yaw (the chart holds vertical poses only: it failed as unreachable)."""
    pp = PickPlanner(ur10, small_grid, params=FAST)
    T = small_grid.poses[int(np.nonzero(small_grid.ok)[0][5])].astype(float)
    for deg, axis in ((0.3, 0), (0.9, 1)):
        res = pp.plan_approach(_tilted(T, deg, axis))
        assert res.success, res.reason
        end = np.asarray(jaxplan.tool_pose(ur10, res.path[-1][None]))[0]
        np.testing.assert_allclose(end[:3, 3], T[:3, 3], atol=1e-3)
        assert np.degrees(np.arccos(min(1.0, -end[2, 2]))) < 0.05 and abs(end[0, 1] - T[0, 1]) < 2e-2


def test_target_config_and_goal_configs_take_poses_as_plan_approach_does(ur10, small_grid):
    """A pose within the tilt tolerance has the IK branches of its gripper-down pose (they were none: the chart
    holds vertical poses only); a tilted one beyond it, or not one matrix, is named."""
    pp = PickPlanner(ur10, small_grid, params=FAST)
    c = int(np.nonzero(small_grid.ok)[0][5])
    T, q_ref = small_grid.poses[c].astype(float), small_grid.q[c].astype(float)
    ref = pp.target_config(T, q_ref)
    assert ref is not None
    np.testing.assert_allclose(pp.target_config(_tilted(T, 0.5, 0), q_ref), ref, atol=2e-3)
    goals = pp.goal_configs(T, clear=False)
    assert len(goals) and len(pp.goal_configs(_tilted(T, 0.8, 1), clear=False)) == len(goals)
    with pytest.raises(jaxplan.InvalidInput, match="is not gripper-down"):
        pp.target_config(_tilted(T, 5.0, 0), q_ref)
    with pytest.raises(jaxplan.InvalidInput, match=r"one \(4, 4\) matrix"):
        pp.goal_configs(np.eye(3))
    with pytest.raises(jaxplan.InvalidInput, match="q_ref must be 6 finite numbers"):
        pp.target_config(T, q_ref[:3])


def test_inputs_a_user_gets_wrong_are_named(ur10, small_grid, tmp_path):
    pp = PickPlanner(ur10, small_grid, params=FAST)
    T = small_grid.poses[int(np.nonzero(small_grid.ok)[0][5])].astype(float)
    q0 = np.asarray(ur10.q_initial, float)
    far = q0.copy()
    far[0] = 20.0
    with pytest.raises(jaxplan.InvalidInput, match=r"current_q: joint 'shoulder_pan_joint' = 20 rad is outside its"):
        pp.plan_approach(T, far)
    with pytest.raises(jaxplan.InvalidInput, match=r"grasp_q: joint 'shoulder_pan_joint' = 20 rad"):
        pp.plan_retract(far)
    off = q0.copy()
    off[4] += 0.3  # the wrist tilted: not on the tool-vertical chart
    res = pp.plan_approach(T, off)
    assert not res.success and "not on the grid's tool-vertical chart" in res.reason
    with pytest.raises(jaxplan.InvalidInput, match=r"set_scene takes a jaxplan.Scene"):
        pp.set_scene(None)
    bad = T.copy()
    bad[3] = [1.0, 2.0, 3.0, 4.0]
    with pytest.raises(jaxplan.InvalidInput, match=r"last row is \[1.0, 2.0, 3.0, 4.0\], not \[0, 0, 0, 1\]"):
        pp.plan_approach(bad)
    path = np.stack([q0, np.asarray(ur10.q_final, float)])
    pp.save_named("a", path)
    path[1] = np.nan  # the caller's array changes later: the stored motion does not
    assert pp.named("a").success


def test_a_point_cloud_keeps_the_fixed_environment(ur10, small_grid):
    fixed = C.Scene.build(boxes=[([1.5, 1.5, 0.2], None, [0.1] * 3)], planes=[([0.0, 0.0, 1.0], -0.2)])
    pp = PickPlanner(ur10, small_grid, fixed, params=FAST)
    scene = pp.set_point_cloud(np.random.default_rng(0).uniform([0.9, 0.3, 0.0], [1.1, 0.5, 0.2], (500, 3)), 0.05)
    counts = scene.counts()
    assert counts["box"] == 1 and counts["plane"] == 1 and counts["sphere"] > 0


def test_the_exact_fallback_takes_the_planners_seed(ur10, small_grid, monkeypatch):
    from jaxplan.pick import exact as pick_exact

    seen = []
    monkeypatch.setattr(pick_exact.ExactFallback, "plan", lambda self, *a: seen.append(a[4].seed))
    pp = PickPlanner(ur10, small_grid, params=dataclasses.replace(FAST, seed=7))
    pp._exact_plan(np.asarray(ur10.q_initial, float), np.asarray(ur10.q_initial, float)[None], False, "r", {}, 0.0)
    assert seen == [7]


def test_a_pick_recording_draws_every_obstacle_kind(tmp_path, ur10):
    from rerun.chunk import RrdReader

    from jaxplan.viz import record_pick

    scene = C.Scene.build(planes=[([0, 0, 1], -0.05)], boxes=[([0.3, -0.6, 0.0], None, [0.05] * 3)],
                          spheres=[([0.6, 0.2, 0.3], 0.05)], capsules=[([0.0, -0.9, 0.0], [0.2, -0.9, 0.0], 0.03)],
                          cylinders=[([0.5, -0.5, -0.2], [0.5, -0.5, 0.3], 0.05)])
    out = record_pick(ur10, scene, [], tmp_path / "s.rrd")
    ents = {ch.entity_path for ch in RrdReader(str(out)).store().stream()}
    assert {f"/world/scene/{k}" for k in ("boxes", "spheres", "capsules", "cylinders", "planes")} <= ents
