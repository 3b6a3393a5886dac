"""One direct test per safety guard (tests/README.md lists them): each feeds the guard a violating input
and asserts the rejection. `scripts/mutation_check.py` deletes or weakens every ``# guard:`` line of the
package in turn and requires this file to fail."""

import dataclasses
import json
import shutil

import jax.numpy as jnp
import numpy as np
import pytest

import jaxplan
from jaxplan.grid import CellGrid, GridParams, compute_grid, revalidate, verify
from jaxplan.grid.compute import fingerprint
from jaxplan.paths import densify, densify_batch
from jaxplan.planning import checker
from jaxplan.planning.chart import chart_for, from_joints, to_joints
from jaxplan.planning.checker import path_tilt_deg, paths_valid, states_valid
from jaxplan.planning.params import CheckParams, PlannerConfig
from jaxplan.robot import replace
from jaxplan.workspace import WorkspaceSpec, gripper_down

EMPTY = jaxplan.Scene.build()
FREE = CheckParams(restricted=False)
TINY = WorkspaceSpec(name="tiny", min=(0.42, -0.8, 0.14), max=(0.49, -0.8, 0.14), step_xy=0.07, step_z=0.14,
                     yaw_samples=1)


@pytest.fixture(scope="module")
def tiny(ur10):
    """A 2-cell UR10 grid (both cells ok)."""
    g = compute_grid(ur10, TINY, GridParams(planner=PlannerConfig(time_limit=0.5, attempts=1), seed=3))
    assert g.ok.all(), g.counts()
    return g


def _valid(robot, q, check=FREE, **kw):
    return states_valid(robot, EMPTY if "scene" not in kw else kw.pop("scene"), np.atleast_2d(q), check, **kw)


# ---------------------------------------------------------------- the state checker


def test_tool_tilt_rejects_an_off_chart_state(ur10):
    q = np.asarray(ur10.q_initial, np.float64).copy()
    assert _valid(ur10, q).all()
    q[4] += np.radians(2.0)  # wrist 2 off the gripper-down value: the tool tilts by 2°
    assert not _valid(ur10, q).any()
    assert _valid(ur10, q, dataclasses.replace(FREE, tilt_tol_deg=3.0)).all()


def test_scene_clearance_includes_the_margin(ur10):
    q = np.asarray(ur10.q_initial)
    T = np.asarray(jaxplan.tool_pose(ur10, q[None]))[0]
    # A box 6 mm beside the wrist's spheres: free without a margin, a hit with the robot's 1 cm margin.
    from jaxplan.collision import sphere_centers

    c = np.asarray(sphere_centers(ur10, q[None]))[0]
    r = np.asarray(ur10.sphere_radius)
    top = (c[:, 2] + r).max()
    box = jaxplan.Scene.build(boxes=[(np.array([T[0, 3], T[1, 3], top + 0.006 + 0.05]), None, [0.3, 0.3, 0.05])])
    assert _valid(ur10, q, dataclasses.replace(FREE, margin=0.0), scene=box).all()
    assert not _valid(ur10, q, dataclasses.replace(FREE, margin=0.01), scene=box).any()
    assert not _valid(ur10, q, FREE, scene=box).any()  # the default: the robot's own margin (1 cm)


def test_dense_check_finds_a_box_between_two_samples():
    """Both ends free, the straight motion between them passes through a thin box (bare flange: the cube must
    be missed by the coarse samples, so the tool must be small)."""
    ur10 = jaxplan.load_robot("ur10", end_effector=False)
    chart = chart_for(ur10, ur10.q_initial)
    u0 = np.asarray(from_joints(ur10, chart, np.asarray(ur10.q_final)), np.float64)  # the arm reaching out
    u1 = u0 + np.array([1.0, 0.0, 0.0, 0.0])  # the shoulder turns 57°
    q0, q1 = (np.asarray(to_joints(ur10, chart, u[None].astype(np.float32)))[0] for u in (u0, u1))
    mid = np.asarray(to_joints(ur10, chart, ((u0 + u1) / 2)[None].astype(np.float32)))[0]
    p = np.asarray(jaxplan.tool_pose(ur10, mid[None]))[0, :3, 3]
    wall = jaxplan.Scene.build(boxes=[(p, None, [0.01, 0.01, 0.01])])  # a 2 cm cube where the wrist is halfway
    assert _valid(ur10, np.stack([q0, q1]), scene=wall).all()
    path = np.stack([q0, q1])[None].astype(np.float32)
    coarse = densify(path[0], np.radians(20.0))  # samples 20° apart step over the cube
    assert _valid(ur10, coarse, scene=wall).all()
    assert not paths_valid(ur10, wall, path, np.array([2]), FREE)[0]
    assert paths_valid(ur10, EMPTY, path, np.array([2]), FREE)[0]


def _pan(ur10):
    """The bare-flange arm reaching out and turning its shoulder by 1 rad: the path ``(1, 2, 6)`` and its dense
    samples in path order."""
    chart = chart_for(ur10, ur10.q_initial)
    u0 = np.asarray(from_joints(ur10, chart, np.asarray(ur10.q_final)), np.float64)
    u1 = u0 + np.array([1.0, 0.0, 0.0, 0.0])
    path = np.stack([np.asarray(to_joints(ur10, chart, u[None].astype(np.float32)))[0] for u in (u0, u1)])[None]
    return path.astype(np.float32), densify_batch(path, np.array([2]), *checker.sampling(ur10, FREE))[0]


def test_coarse_samples_cover_the_motion_between_them(monkeypatch):
    """A cube where the wrist is halfway between two coarse samples (64 dense samples apart), clear of both: the
    coarse samples' swept clearance must fail that interval so that its dense samples are checked."""
    ur10 = jaxplan.load_robot("ur10", end_effector=False)
    monkeypatch.setattr(checker, "COARSE_STRIDES_SMALL", (64,))
    path, samples = _pan(ur10)
    assert len(samples) > 128
    p = np.asarray(jaxplan.tool_pose(ur10, samples[32][None].astype(np.float32)))[0, :3, 3]
    cube = jaxplan.Scene.build(boxes=[(p, None, [0.01, 0.01, 0.01])])
    assert _valid(ur10, samples[[0, 64]], scene=cube).all()  # both ends of the interval are clear
    assert not _valid(ur10, samples[32][None], scene=cube).any()
    assert not paths_valid(ur10, cube, path, np.array([2]), FREE)[0]
    assert paths_valid(ur10, EMPTY, path, np.array([2]), FREE)[0]


def test_coarse_samples_cover_the_held_object_between_them(monkeypatch):
    """The same for a held object 24 cm below the flange: a cube at its centre halfway between two coarse
    samples (32 apart) that the arm itself never touches."""
    ur10 = jaxplan.load_robot("ur10", end_effector=False)
    monkeypatch.setattr(checker, "COARSE_STRIDES_SMALL", (32,))
    path, samples = _pan(ur10)
    obj = np.array([[0.0, 0.0, 0.24, 0.02]], np.float32)
    T = np.asarray(jaxplan.tool_pose(ur10, samples[16][None].astype(np.float32)))[0]
    cube = jaxplan.Scene.build(boxes=[(T[:3, :3] @ obj[0, :3] + T[:3, 3], None, [0.01, 0.01, 0.01])])
    assert paths_valid(ur10, cube, path, np.array([2]), FREE)[0]  # the arm alone clears it
    assert _valid(ur10, samples[[0, 32]], scene=cube, attached=obj).all()
    assert not _valid(ur10, samples[16][None], scene=cube, attached=obj).any()
    assert not paths_valid(ur10, cube, path, np.array([2]), FREE, attached=obj)[0]


def test_dense_check_finds_a_tilt_between_coarse_samples(ur10):
    """The shoulder lifts 1.2° and back within a few dense samples, off the tool-vertical chart, so only samples
    between two coarse ones tilt past the 1° tolerance (clear of the scene and itself everywhere, so the coarse
    check passes): the path is invalid, with the near check and without it."""
    a = np.asarray(ur10.q_initial, np.float64)
    m, b = a.copy(), a.copy()
    m[1] += np.radians(1.2)
    b[0] += 0.3
    path, lengths = np.stack([a, m, a, b]).astype(np.float32)[None], np.array([4])
    params = CheckParams()
    samples, _ = densify_batch(path, lengths, *checker.sampling(ur10, params))
    tilt = np.degrees(np.arccos(np.clip(-np.asarray(jaxplan.tool_pose(ur10, samples))[:, 2, 2], -1.0, 1.0)))
    bad = np.flatnonzero(tilt > params.tilt_tol_deg)
    assert len(bad) and np.all(bad % checker.COARSE_STRIDES_SMALL[0] != 0) and bad.max() < len(samples) - 1
    scene = jaxplan.Scene.build(boxes=[([2.0, 2.0, 0.2], None, [0.1, 0.1, 0.1])])
    near = ((2, 2, 2, 1, 1), (8, 16, 64, 8, 8))
    assert not paths_valid(ur10, scene, path, lengths, params, near=near)[0]
    assert not paths_valid(ur10, scene, path, lengths, params)[0]
    straight = np.stack([a, b]).astype(np.float32)[None]
    assert paths_valid(ur10, scene, straight, np.array([2]), params, near=near)[0]


def test_coarse_samples_cover_self_collision_between_them(ur10, monkeypatch):
    """The elbow folding onto the upper arm and back within one coarse interval: both ends are clear, the
    folded middle is not (sphere pairs' clearance grows with the joints between their links)."""
    monkeypatch.setattr(checker, "COARSE_STRIDES_SMALL", (1024,))
    free = dataclasses.replace(FREE, tilt_tol_deg=180.0)
    q0 = np.asarray(ur10.q_initial, np.float32)
    q1 = q0.copy()
    q1[2] = 3.0
    path = np.stack([q0, q1, q0])[None]
    samples, _ = densify_batch(path, np.array([3]), *checker.sampling(ur10, free))
    assert len(samples) <= 1024 and _valid(ur10, q0, free).all() and not _valid(ur10, q1, free).any()
    assert not paths_valid(ur10, EMPTY, path, np.array([3]), free)[0]


def test_self_collision_rejects_a_folded_arm(ur10):
    q = np.asarray(ur10.q_initial, np.float64).copy()
    q[2] = 3.0  # elbow folded back onto the upper arm (inside the joint limit of ±π)
    assert not _valid(ur10, q, dataclasses.replace(FREE, tilt_tol_deg=180.0)).any()
    from jaxplan.collision import self_distances

    assert np.asarray(self_distances(ur10, q[None])).min() < 0  # the spheres do overlap


def test_joint_limits_and_restrictions(ur10):
    free = dataclasses.replace(FREE, tilt_tol_deg=180.0)
    q = np.asarray(ur10.q_initial, np.float64).copy()
    q[1] = float(ur10.upper[1]) + 0.05  # past the shoulder's limit
    assert not _valid(ur10, q, free).any()
    q = np.asarray(ur10.q_initial, np.float64).copy()
    q[1] = float(ur10.restrict_upper[1]) + 0.05  # inside the limit, outside the task restriction
    assert float(ur10.upper[1]) > q[1]
    assert _valid(ur10, q, free).all()
    assert not _valid(ur10, q, dataclasses.replace(free, restricted=True)).any()
    q = np.asarray(ur10.q_initial, np.float64).copy()
    q[1] = float(ur10.restrict_lower[1]) - 0.05  # below the restriction
    assert not _valid(ur10, q, dataclasses.replace(free, restricted=True)).any()


def test_fanuc_j2_j3_coupling(fanuc):
    q = np.asarray(fanuc.q_initial, np.float64).copy()
    free = dataclasses.replace(FREE, tilt_tol_deg=180.0)
    assert _valid(fanuc, q, free).all()
    q[1], q[2] = 0.85, -2.89  # q3 - q2 = -3.74 rad < -185°, although both are inside their own limits
    assert float(fanuc.lower[2]) < q[2] and float(fanuc.lower[1]) < q[1] < float(fanuc.upper[1])
    assert not _valid(fanuc, q, free).any()
    loose = replace(fanuc, coupled_lower=jnp.asarray([-9.0], jnp.float32))
    assert _valid(loose, q, free).all()  # the coupling, nothing else, rejects it


def test_virtual_boxes_and_the_attached_object(ur10, tiny):
    """Storage surface and pick object (approach), the attached object vs the scene and the surface (retract)."""
    geo = tiny.grid_params.geometry
    c = int(np.nonzero(tiny.ok)[0][0])
    q = tiny.q[c].astype(np.float64)
    boxes = geo.virtual_boxes(tiny.poses[:, :3, 3])
    check = CheckParams()
    assert _valid(ur10, q, check, vboxes=boxes["storage"][c]).all()
    low = np.asarray(jaxplan.tool_pose(ur10, q[None]))[0, 2, 3]
    raised = boxes["storage"][c].copy()
    raised[:, 5] = low + 0.02  # the storage surface up through the tool
    assert not _valid(ur10, q, check, vboxes=raised).any()
    obj = geo.object_spheres()
    assert _valid(ur10, q, check, attached=obj).all()
    p = np.asarray(jaxplan.tool_pose(ur10, q[None]))[0, :3, 3]
    # A plate 5 mm under the grasped object's bottom (which hangs object_height - grasp_depth below the TCP).
    bottom = p[2] - (geo.object_height - geo.grasp_depth)
    under = jaxplan.Scene.build(boxes=[(np.array([p[0], p[1], bottom - 0.005 - 0.02]), None, [0.2, 0.2, 0.02])])
    assert _valid(ur10, q, check, scene=under).all()  # the robot clears the box under the object ...
    assert not _valid(ur10, q, check, scene=under, attached=obj).any()  # ... the attached object does not
    assert not _valid(ur10, q, check, attached=obj, vboxes_attached=boxes["storage"][c]).any()
    assert _valid(ur10, q, check, attached=obj, vboxes_attached=boxes["storage_attached"][c]).all()


def test_scene_capacity_is_a_clear_error():
    boxes = [((0.0, 0.0, float(i)), None, (0.1, 0.1, 0.1)) for i in range(5)]
    with pytest.raises(jaxplan.SceneError, match=r"5 boxs do not fit the requested capacity 4"):
        jaxplan.Scene.build(boxes=boxes, capacity={"box": 4})


# ---------------------------------------------------------------- stored grids


def test_verification_rejects_a_tampered_motion(ur10, tiny):
    assert verify(ur10, tiny, EMPTY).all()
    bad = tiny.approach.copy()
    c = int(np.nonzero(tiny.ok)[0][0])
    n = tiny.approach_len[c]
    bad[c, n // 2 :, 4] += np.radians(3.0)  # wrist 2 off the chart: tilted states
    assert not verify(ur10, dataclasses.replace(tiny, approach=bad), EMPTY)[c]
    moved = tiny.approach.copy()
    moved[c, n - 1 :, 0] += 0.01  # the approach no longer ends at the cell's configuration
    assert not verify(ur10, dataclasses.replace(tiny, approach=moved), EMPTY)[c]


def test_revalidation_rejects_motions_through_a_new_box(ur10, tiny):
    c = int(np.nonzero(tiny.ok)[0][0])
    dense = densify(tiny.approach[c, : tiny.approach_len[c]], np.radians(1.0))
    p = np.asarray(jaxplan.tool_pose(ur10, dense[len(dense) // 2][None]))[0, :3, 3]
    box = jaxplan.Scene.build(boxes=[(p, None, [0.05, 0.05, 0.05])])
    assert revalidate(ur10, tiny, EMPTY)[tiny.ok].all()
    assert not revalidate(ur10, tiny, box)[c]


def test_grid_checksum_detects_changed_arrays(tmp_path, ur10, tiny):
    a = tiny.save(tmp_path / "a")
    changed = tiny.approach.copy()
    changed[0, 0, 0] += 0.5
    b = dataclasses.replace(tiny, approach=changed).save(tmp_path / "b")
    shutil.rmtree(a / "arrays")
    shutil.copytree(b / "arrays", a / "arrays")  # valid orbax arrays, but not the ones the manifest describes
    with pytest.raises(jaxplan.GridFileError, match=r"fails its checksum"):
        CellGrid.load(a, ur10)


def test_grid_of_another_robot_model_is_refused(tmp_path, ur10, tiny):
    out = tiny.save(tmp_path / "g")
    other = replace(ur10, model_hash="0" * 64)  # e.g. the same robot with other spheres or configurations
    with pytest.raises(jaxplan.GridFileError, match=r"was computed for robot 'ur10' with model hash"):
        CellGrid.load(out, other)
    with pytest.raises(jaxplan.GridFileError, match=r"was computed for robot 'ur10'"):
        jaxplan.PickPlanner(other, tiny)
    man = json.loads((out / "manifest.json").read_text())
    assert man["robot_hash"] == ur10.model_hash


def test_model_hash_changes_with_the_robot_description(tmp_path, ur10):
    from conftest import copy_robot

    d = copy_robot(tmp_path, "ur10")
    text = (d / "robot.toml").read_text()
    (d / "robot.toml").write_text(text.replace("[configurations]", "# a comment only\n[configurations]"))
    assert jaxplan.load_robot(d).model_hash == ur10.model_hash  # comments do not matter
    (d / "robot.toml").write_text(text.replace("shoulder_lift_joint = [-2.35, 0.0]", "shoulder_lift_joint = [-2.3, 0.0]"))
    assert jaxplan.load_robot(d).model_hash != ur10.model_hash  # a restriction does


def test_resume_fingerprint_covers_every_input(ur10, fanuc):
    params = GridParams()
    base = fingerprint(ur10, TINY, params, EMPTY)
    assert fingerprint(ur10, TINY, params, EMPTY) == base
    assert fingerprint(replace(ur10, model_hash="1" * 64), TINY, params, EMPTY) != base
    assert fingerprint(ur10, dataclasses.replace(TINY, step_xy=0.05), params, EMPTY) != base
    assert fingerprint(ur10, TINY, dataclasses.replace(params, lift=0.3), EMPTY) != base
    box = jaxplan.Scene.build(boxes=[((1.0, 1.0, 1.0), None, (0.1, 0.1, 0.1))])
    assert fingerprint(ur10, TINY, params, box) != base


# ---------------------------------------------------------------- online planning


def test_pick_never_returns_a_stored_motion_that_the_live_scene_blocks(ur10, tiny):
    c = int(np.nonzero(tiny.ok)[0][0])
    stored = tiny.approach[c, : tiny.approach_len[c]]
    q_mid = densify(stored, np.radians(1.0))[len(densify(stored, np.radians(1.0))) // 2]  # halfway along the motion
    p = np.asarray(jaxplan.tool_pose(ur10, q_mid[None]))[0, :3, 3]
    box = jaxplan.Scene.build(boxes=[(p, None, [0.04, 0.04, 0.04])])
    assert states_valid(ur10, box, tiny.q[tiny.ok], CheckParams()).all()  # the cells themselves are clear
    assert not paths_valid(ur10, box, stored[None], np.array([len(stored)]), CheckParams())[0]
    fast = jaxplan.PickParams(full=PlannerConfig(time_limit=0.3, attempts=1, repeats=1),
                              short=PlannerConfig(time_limit=0.1, attempts=1, repeats=1))
    planner = jaxplan.PickPlanner(ur10, tiny, box, fast)
    yaw = np.arctan2(tiny.poses[c, 1, 0], tiny.poses[c, 0, 0])
    res = planner.plan_approach(gripper_down(tiny.poses[c, :3, 3][None] + [0.01, 0, 0], np.array([yaw]))[0])
    assert res.mode != "grid", res.reason  # both stored approaches pass the box: none may be used
    if res.success:  # a full plan around the box
        assert paths_valid(ur10, box, res.path[None].astype(np.float32), np.array([len(res.path)]), CheckParams())[0]


def _fast():
    """Quick planners, and no mesh-exact last fallback: these tests feed the sphere pipeline's guards (the
    fallback has its own guard test, `test_exact_fallback_rechecks_what_ompl_returns`)."""
    return jaxplan.PickParams(full=PlannerConfig(time_limit=0.2, attempts=1, repeats=1),
                              short=PlannerConfig(time_limit=0.1, attempts=1, repeats=1), exact=None)


def _target_in_a_box(ur10, tiny):
    """A target 4 cm beside a cell and a small box touching the tool there but clear of every cell."""
    c = int(np.nonzero(tiny.ok)[0][0])
    yaw = np.arctan2(tiny.poses[c, 1, 0], tiny.poses[c, 0, 0])
    target = tiny.poses[c, :3, 3] + [0.0, -0.04, 0.0]
    T = gripper_down(target[None], np.array([yaw]))[0]
    q_t = jaxplan.PickPlanner(ur10, tiny, None, _fast()).target_config(T, tiny.q[c].astype(np.float64))
    for dz in np.arange(0.0, 0.16, 0.01):  # up the tool from the TCP: fingers, jaws, body
        for dy in (-0.02, -0.03, -0.04, -0.05):
            box = jaxplan.Scene.build(boxes=[(target + [0.0, dy, dz], None, [0.01, 0.01, 0.01])])
            if (states_valid(ur10, box, tiny.q[tiny.ok], CheckParams()).all()
                    and not states_valid(ur10, box, q_t[None], CheckParams()).any()):
                return jaxplan.PickPlanner(ur10, tiny, box, _fast()), T
    raise AssertionError("no box blocks the target but not the cells")


def test_pick_short_motion_is_checked(ur10, tiny):
    """Every cell and stored approach is clear, the target is not: no motion may be returned."""
    planner, T = _target_in_a_box(ur10, tiny)
    res = planner.plan_approach(T)
    assert not res.success, res.reason


def _careless_ompl(monkeypatch, robot, q_mid=None):
    """OMPL replaced by a planner that returns start (→ ``q_mid``) → goal on the chart, checking nothing."""
    import jaxplan.planning.ompl as ompl_mod
    from jaxplan.planning.chart import chart_from_joints
    from jaxplan.planning.ompl import PlanResult

    chart = chart_for(robot, robot.q_initial)
    via = [] if q_mid is None else [np.asarray(chart_from_joints(robot, chart, np.asarray(q_mid)[None]), np.float64)[0]]

    def careless(start, goal, lower, upper, is_valid, config):
        return PlanResult(np.stack([start, *via, np.atleast_2d(goal)[0]]).astype(np.float64), True, 0.0, 1, 0.0, "ok")

    monkeypatch.setattr(ompl_mod, "plan", careless)


def test_pick_rejects_an_invalid_ompl_path(ur10, tiny, monkeypatch):
    """Whatever OMPL returns is re-checked densely (`plan_motion`): a path through the box is not passed on. The
    stored approaches are blocked (a box halfway along them) and the shortcut is off, so repair and full plan run
    OMPL."""
    c = int(np.nonzero(tiny.ok)[0][0])
    stored = tiny.approach[c, : tiny.approach_len[c]]
    dense = densify(stored, np.radians(1.0))
    q_mid = dense[len(dense) // 2]
    p = np.asarray(jaxplan.tool_pose(ur10, q_mid[None]))[0, :3, 3]
    box = jaxplan.Scene.build(boxes=[(p, None, [0.04, 0.04, 0.04])])
    assert not states_valid(ur10, box, q_mid[None], CheckParams())[0]
    params = dataclasses.replace(_fast(), shortcut=False, exact=None)
    planner = jaxplan.PickPlanner(ur10, tiny, box, params)
    _careless_ompl(monkeypatch, ur10, q_mid)  # through the box
    yaw = np.arctan2(tiny.poses[c, 1, 0], tiny.poses[c, 0, 0])
    res = planner.plan_approach(gripper_down(tiny.poses[c, :3, 3][None] + [0.01, 0, 0], np.array([yaw]))[0])
    assert res.mode != "grid" and not res.success, res.reason


def _box_on(ur10, path, share):
    """A 6 cm box around the flange at ``share`` of the densified ``path``."""
    dense = densify(path, np.radians(1.0))
    q = dense[int(share * (len(dense) - 1))]
    flange = ur10.link_names.index(ur10.tool_link)
    p = np.asarray(jaxplan.link_poses(ur10, q[None].astype(np.float32)))[0, flange, :3, 3]
    return jaxplan.Scene.build(boxes=[(p, None, [0.03] * 3)])


def test_pick_checks_the_warped_approach(ur10, tiny):
    """A stored approach warped onto the target is a new motion: a box on it (60 % along) makes the planner return
    something else, clear of the box."""
    params = dataclasses.replace(_fast(), shortcut=False)
    c = int(np.nonzero(tiny.ok)[0][0])
    yaw = np.arctan2(tiny.poses[c, 1, 0], tiny.poses[c, 0, 0]) + 0.3
    T = gripper_down(tiny.poses[c, :3, 3][None] + [0.03, 0.02, 0.0], np.array([yaw]))[0]
    free = jaxplan.PickPlanner(ur10, tiny, EMPTY, params).plan_approach(T)
    assert [lab for _, lab in free.segments] == ["warped"], free.reason
    box = _box_on(ur10, free.path, 0.6)
    assert not paths_valid(ur10, box, free.path[None], np.array([len(free.path)]), CheckParams())[0]
    res = jaxplan.PickPlanner(ur10, tiny, box, params).plan_approach(T)
    assert not res.success or paths_valid(ur10, box, res.path[None], np.array([len(res.path)]), CheckParams())[0]


def test_pick_checks_the_warped_retract(ur10, tiny):
    """The same for a stored retract warped onto the grasp (object attached)."""
    params = dataclasses.replace(_fast(), shortcut=False)
    c = int(np.nonzero(tiny.ok)[0][0])
    grasp = tiny.q[c].astype(float).copy()
    grasp[[0, 5]] += [0.03, 0.3]
    planner = jaxplan.PickPlanner(ur10, tiny, EMPTY, params)
    free = planner.plan_retract(grasp)
    assert [lab for _, lab in free.segments] == ["warped"], free.reason
    obj = planner.gparams.geometry.object_spheres()
    box = _box_on(ur10, free.path, 0.4)
    assert not paths_valid(ur10, box, free.path[None], np.array([len(free.path)]), CheckParams(), attached=obj)[0]
    res = jaxplan.PickPlanner(ur10, tiny, box, params).plan_retract(grasp)
    assert not res.success or paths_valid(ur10, box, res.path[None], np.array([len(res.path)]), CheckParams(),
                                          attached=obj)[0]


def test_pick_rechecks_the_blended_corners(ur10, tiny, monkeypatch):
    """The rounded corner of a returned motion is re-checked: a blend whose samples leave the chart (the tool
    tilts 29°) is not passed on; the motion keeps its corner."""
    import jaxplan.pick.planner as pick
    from jaxplan import timing

    def tilted(path, deviation, segments=None):
        b = timing.blend(path, deviation, segments)
        for i, j in b.windows:
            b.path[i + 1 : j, 4] += 0.5
        return b

    monkeypatch.setattr(pick, "blend", tilted)
    c = int(np.nonzero(tiny.ok)[0][0])
    yaw = np.arctan2(tiny.poses[c, 1, 0], tiny.poses[c, 0, 0]) + 0.3
    T = gripper_down(tiny.poses[c, :3, 3][None] + [0.02, 0.01, 0], np.array([yaw]))[0]
    # Stored + short motion (no warp: a warped motion has no corner to blend), so the cell is a corner.
    params = dataclasses.replace(_fast(), shortcut=False, warp=False)
    res = jaxplan.PickPlanner(ur10, tiny, EMPTY, params).plan_approach(T)
    assert res.success and res.mode == "grid" and [lab for _, lab in res.segments] == ["stored", "online"], res.reason
    assert path_tilt_deg(ur10, res.path[None], np.array([len(res.path)]))[0] <= 1.0


def test_fill_in_drops_a_planned_path_the_dense_check_rejects(monkeypatch, ur10):
    """OMPL checks its edges at a uniform chart step; `plan_motion` returns only what the dense check passes, so
    the fill-in keeps no path through a cube between OMPL's samples."""
    from jaxplan.grid import worker
    from jaxplan.kinematics import tool_pose
    from jaxplan.scene import Scene

    params = GridParams(seed=1)
    params = dataclasses.replace(params, geometry=params.geometry.resolve(ur10))
    q0 = np.asarray(ur10.q_initial, np.float64)
    q_cell = (q0 + np.array([0.4, 0, 0, 0, 0, 0]))[None]
    _careless_ompl(monkeypatch, ur10)  # the straight chart motion, unchecked
    tool_mid = np.asarray(tool_pose(ur10, (q0 + q_cell[0]) / 2))[:3, 3] + [0.0, 0.0, 0.1]  # in the gripper's way
    boxes = params.geometry.virtual_boxes(np.array([[0.6, -0.6, 0.2]]))

    def run(scene):
        worker._STATE.clear()
        worker._STATE.update(robot=ur10, scene=scene, params=params, chart=chart_for(ur10, ur10.q_initial),
                             q_cell=q_cell, boxes=boxes, obj=params.geometry.object_spheres())
        return worker.run_chunk([(0, "approach")])[(0, "approach")][0]

    try:
        assert run(Scene.build()) is not None  # clear: kept
        assert run(Scene.build(boxes=[(tool_mid, None, [0.01, 0.01, 0.01])])) is None  # a cube on the way
    finally:
        worker._STATE.clear()


def test_exact_fallback_rechecks_what_ompl_returns(ur10, tiny, monkeypatch):
    """The fallback planned on the real meshes re-checks OMPL's path densely with coal: a path through a box between
    two clear waypoints is not passed on."""
    import jaxplan.pick.exact as exact_mod
    from jaxplan.exact import object_geometry
    from jaxplan.planning.chart import chart_from_joints
    from jaxplan.planning.ompl import PlanResult

    c = int(np.nonzero(tiny.ok)[0][0])
    dense = densify(tiny.approach[c, : tiny.approach_len[c]], np.radians(1.0))
    q0, q_mid, q1 = dense[0], dense[len(dense) // 2], dense[-1]
    p = np.asarray(jaxplan.tool_pose(ur10, q_mid[None]))[0, :3, 3]
    box = jaxplan.Scene.build(boxes=[(p, None, [0.04, 0.04, 0.04])])
    chart = chart_for(ur10, ur10.q_initial)
    fb = exact_mod.ExactFallback(ur10, chart, CheckParams(), object_geometry(GridParams().geometry.resolve(ur10)))
    assert fb.valid(np.stack([q0, q1]), box).all() and not fb.valid(q_mid[None], box)[0]
    U = chart_from_joints(ur10, chart, np.stack([q0, q_mid, q1]))

    def careless(start, goal, lower, upper, is_valid, config):
        return PlanResult(U.astype(np.float64), True, 0.0, 1, 0.0, "")  # never checked: through the box

    monkeypatch.setattr(exact_mod, "plan", careless)
    assert fb.plan(q0, q1[None], box, False, PlannerConfig(time_limit=0.5)) is None


def test_exact_fallback_rejects_a_state_whose_meshes_touch_each_other(ur10):
    """The fallback's self-collision test asks coal about the states whose spheres overlap: random states (any
    orientation), some folded onto themselves, none of them passed while its meshes touch each other."""
    from jaxplan.exact import ExactChecker
    from jaxplan.pick.exact import ExactFallback

    fb = ExactFallback(ur10, chart_for(ur10, ur10.q_initial), CheckParams(tilt_tol_deg=180.0), None)
    rng = np.random.default_rng(5)
    q = rng.uniform(np.asarray(ur10.restrict_lower), np.asarray(ur10.restrict_upper), (300, ur10.dof))
    touching = ExactChecker(ur10).collides(q, jaxplan.Scene.build(), 0.0)  # self pairs alone, every pair
    assert touching.sum() > 10
    assert not (fb.valid(q, jaxplan.Scene.build()) & touching).any()


def test_live_scene_capacity_is_a_clear_error(ur10, tiny):
    planner = jaxplan.PickPlanner(ur10, tiny, None, _fast())
    planner.set_scene(jaxplan.Scene.build(boxes=[([3.0 + i, 3.0, 0.0], None, [0.01] * 3) for i in range(64)]))
    with pytest.raises(jaxplan.SceneError, match=r"65 boxes exceed the live-scene capacity of 64"):
        planner.set_scene(jaxplan.Scene.build(boxes=[([3.0 + i, 3.0, 0.0], None, [0.01] * 3) for i in range(65)]))


def _in_chunks(fn, q: np.ndarray, size: int = 4096):
    """``fn`` over ``q (N, dof)`` in fixed-size padded chunks (one compiled shape, bounded memory)."""
    outs = []
    for s in range(0, len(q), size):
        part = q[s : s + size]
        pad = np.concatenate([part, np.repeat(part[-1:], size - len(part), 0)]).astype(np.float32)
        outs.append([np.asarray(o, np.float64)[: len(part)] for o in fn(pad)])
    return [np.concatenate(k) for k in zip(*outs)]


def test_no_sphere_moves_more_than_the_margin_between_samples(ur10, fanuc):
    """The dense check's sampling: between two checked states no robot sphere (nor the tool with a held object)
    moves more than the clearance margin, on the worst case (the shoulder of the stretched arm) and on random
    motions of every joint."""
    from jaxplan.collision import sphere_centers
    from jaxplan.paths import densify_batch
    from jaxplan.planning.checker import sampling

    rng = np.random.default_rng(4)
    for robot in (ur10, fanuc):
        res, w, max_move = sampling(robot, CheckParams())
        assert max_move == pytest.approx(float(robot.margin) - float(robot.sphere_bound))
        stretched = np.zeros(robot.dof)
        a = np.stack([stretched, stretched + np.r_[1.0, np.zeros(robot.dof - 1)]])  # the whole arm turns about joint 1
        b = rng.uniform(np.asarray(robot.lower) / 2, np.asarray(robot.upper) / 2, (20, 2, robot.dof))
        paths = np.concatenate([a[None], b])
        dense, owner = densify_batch(paths, np.full(len(paths), 2), res, w, max_move)
        c, tool = _in_chunks(lambda q: (sphere_centers(robot, q), jaxplan.tool_pose(robot, q)[:, :3, 3]), dense)
        for k in range(len(paths)):
            m = owner == k
            step = np.linalg.norm(np.diff(c[m], axis=0), axis=-1).max()
            tstep = np.linalg.norm(np.diff(tool[m], axis=0), axis=-1).max()
            assert step <= max_move + 1e-6 and tstep <= max_move + 1e-6, (robot.name, k, step, tstep)
        first = owner == 0
        stretched_step = np.linalg.norm(np.diff(c[first], axis=0), axis=-1).max()
        assert stretched_step > 0.5 * max_move  # the bound is not absurdly loose on the worst case


def test_a_grid_is_refused_for_the_same_arm_with_another_end_effector(tmp_path, ur10, tiny):
    """The gripper is part of the robot model's fingerprint: a grid computed with the gripper is refused for the bare
    arm, and one computed for the bare arm would be refused for the arm with the gripper (same hash comparison)."""
    bare = jaxplan.load_robot("ur10", end_effector=False)
    assert bare.model_hash != ur10.model_hash
    with pytest.raises(jaxplan.JaxplanError):
        jaxplan.PickPlanner(bare, tiny)
    tiny.save(tmp_path / "g")
    with pytest.raises(jaxplan.JaxplanError):
        jaxplan.CellGrid.load(tmp_path / "g", bare)
    jaxplan.CellGrid.load(tmp_path / "g", ur10)  # the arm it was computed for loads it


def test_shortcuts_are_checked_between_their_coarse_samples():
    """A shortcut blocked only between the states the simplifier's coarse pass checks (a wall one state wide on
    the straight line under a bump) is not taken: the fine pass checks the rest of its states."""
    from jaxplan.planning.simplify import shortcut_path

    def valid(X):  # the wall x ≈ 1 below y = 0.5, wider than one step, so any segment through it has a state in it
        return ~((np.abs(X[:, 0] - 1.0) < 0.006) & (X[:, 1] < 0.5))

    path = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 0.0]])  # over the wall
    out = shortcut_path(path, valid, 0.01)
    assert valid(densify(out, 0.01)).all()
    assert np.allclose(out[[0, -1]], path[[0, -1]]) and len(out) >= 3
