"""Stored motions warped onto the target (`jaxplan.pick.warp`): ends exact, tool vertical on both chart kinds, the
planner serves picks and retracts with them without a stop at the cell, and a warped motion through an obstacle
is never returned."""

import dataclasses
import math

import numpy as np

import jaxplan
from jaxplan.paths import densify
from jaxplan.pick import PickParams, PickPlanner, dense_recheck
from jaxplan.pick.warp import progress, warp
from jaxplan.planning.chart import chart_for, chart_ik, realize
from jaxplan.planning.checker import path_tilt_deg
from jaxplan.planning.params import PlannerConfig
from jaxplan.scene import Scene
from jaxplan.workspace import gripper_down

GRID_ONLY = PickParams(full=PlannerConfig(time_limit=0.5, attempts=1, repeats=1),
                       short=PlannerConfig(time_limit=0.1, attempts=1, repeats=1), shortcut=False)
NO_WARP = dataclasses.replace(GRID_ONLY, warp=False)


def _yaw(T):
    return float(np.arctan2(T[1, 0], T[0, 0]))


def _tilt(robot, path):
    return float(path_tilt_deg(robot, np.asarray(path)[None], np.array([len(path)]), resolution_deg=0.5)[0])


def test_progress_rises_from_zero_to_one_and_stays_there_in_the_padding():
    P = np.zeros((1, 5, 2))
    P[0, 1:, 0] = [1.0, 2.0, 4.0, 4.0]
    w = progress(P, np.array([4]), np.array([1.0, 1.0]))
    np.testing.assert_allclose(w[0], [0.0, 0.25, 0.5, 1.0, 1.0])


def test_warp_on_the_linear_chart_keeps_the_start_and_ends_at_the_new_configuration(ur10, small_grid):
    c = int(np.nonzero(small_grid.ok)[0][2])
    L = int(small_grid.approach_len[c])
    P = small_grid.approach[c][None].astype(np.float64)
    q_new = small_grid.q[c].astype(np.float64).copy()
    q_new[[0, 1, 3, 5]] += [0.03, 0.02, -0.02, 0.4]  # on the chart: q2 + q3 + q4 unchanged
    W, ok = warp(ur10, chart_for(ur10, ur10.q_initial), P, np.array([L]), q_new[None], True, np.asarray(ur10.velocity))
    assert ok[0]
    np.testing.assert_allclose(W[0, 0], P[0, 0])
    np.testing.assert_allclose(W[0, L - 1], q_new)
    assert np.all(W[0, L:] == W[0, L - 1])  # padding follows the new end
    assert _tilt(ur10, W[0, :L]) <= 0.05
    # the offset grows along the motion: no waypoint moves more than the end does
    assert np.abs(W[0, :L] - P[0, :L]).max() <= np.abs(q_new - P[0, L - 1]).max() + 1e-9


def test_warp_on_a_nonlinear_chart_stays_vertical(fanuc):
    """FANUC (OPW chart): the warp runs in chart coordinates and is mapped back, so every waypoint is gripper-down;
    densified as the dense check samples it, the tilt stays within the tolerance."""
    chart = chart_for(fanuc, fanuc.q_initial)
    targets = gripper_down(np.array([[1.2, -0.3, 0.3], [1.23, -0.27, 0.32]]), np.array([0.3, 0.75]))
    q, found = chart_ik(fanuc, chart, targets, np.repeat(np.asarray(fanuc.q_initial)[None], 2, 0))
    assert found.all()
    P = realize(fanuc, chart, np.stack([np.asarray(fanuc.q_initial), q[0]])[None], math.radians(1.0)).astype(np.float64)
    W, ok = warp(fanuc, chart, P, np.array([P.shape[1]]), q[1][None].astype(np.float64), True, np.asarray(fanuc.velocity))
    assert ok[0]
    np.testing.assert_allclose(W[0, -1], q[1], atol=1e-6)
    np.testing.assert_allclose(W[0, 0], P[0, 0])
    assert _tilt(fanuc, W[0]) <= 1.0
    T_end = np.asarray(jaxplan.tool_pose(fanuc, W[0, -1][None].astype(np.float32)))[0]
    np.testing.assert_allclose(T_end[:3, 3], targets[1, :3, 3], atol=2e-3)


def test_warped_approach_serves_the_pick_without_stopping_at_the_cell(ur10, small_grid):
    """Near a cell with a turned yaw: the warped stored approach is the quicker grid option; it ends at the target,
    is clear and vertical, and is faster than stored + short motion."""
    on, off = PickPlanner(ur10, small_grid, params=GRID_ONLY), PickPlanner(ur10, small_grid, params=NO_WARP)
    quicker = 0
    for c in np.nonzero(small_grid.ok)[0][:4]:
        P = small_grid.poses[c].astype(float)
        T = gripper_down(P[:3, 3][None] + [0.02, -0.015, 0.01], np.array([_yaw(P) + 0.35]))[0]
        res, ref = on.plan_approach(T), off.plan_approach(T)
        assert res.success and res.mode == "grid" and [lab for _, lab in res.segments] == ["warped"], res.reason
        assert "warped" in res.reason
        np.testing.assert_allclose(res.path[0], np.asarray(ur10.q_initial), atol=1e-6)
        np.testing.assert_allclose(np.asarray(jaxplan.tool_pose(ur10, res.path[-1][None]))[0, :3, 3], T[:3, 3], atol=2e-3)
        assert dense_recheck(ur10, on.scene, res.path) and _tilt(ur10, res.path) <= 1.0
        assert ref.success and [lab for _, lab in ref.segments] == ["stored", "online"]
        quicker += res.trajectory.time_from_start[-1] < ref.trajectory.time_from_start[-1] - 0.1
        assert abs(res.predicted_s - res.trajectory.time_from_start[-1]) <= 0.3 * res.trajectory.time_from_start[-1]
    assert quicker == 4


def test_warped_retract_starts_at_the_grasp(ur10, small_grid):
    pp = PickPlanner(ur10, small_grid, params=GRID_ONLY)
    c = int(np.nonzero(small_grid.ok)[0][3])
    grasp = small_grid.q[c].astype(float).copy()
    grasp[[0, 5]] += [0.02, 0.3]  # near the cell, on the chart, the wrist turned
    res = pp.plan_retract(grasp)
    assert res.success and [lab for _, lab in res.segments] == ["warped"], res.reason
    np.testing.assert_allclose(res.path[0], grasp, atol=1e-6)
    np.testing.assert_allclose(res.path[-1], np.asarray(ur10.q_final), atol=1e-6)
    assert dense_recheck(ur10, pp.scene, res.path, attached=pp.gparams.geometry.object_spheres())


def test_a_warped_motion_through_an_obstacle_is_not_returned(ur10, small_grid):
    """A box on the warped approach (at the tool, late in the motion): whatever is returned is clear of it."""
    pp = PickPlanner(ur10, small_grid, params=GRID_ONLY)
    flange = ur10.link_names.index(ur10.tool_link)
    c = int(np.nonzero(small_grid.ok)[0][1])
    P = small_grid.poses[c].astype(float)
    T = gripper_down(P[:3, 3][None] + [0.03, 0.02, 0.0], np.array([_yaw(P) + 0.3]))[0]
    free = pp.plan_approach(T)
    assert [lab for _, lab in free.segments] == ["warped"]
    dense = densify(free.path, np.radians(1.0))
    q = dense[int(0.6 * len(dense))]
    p = np.asarray(jaxplan.link_poses(ur10, q[None].astype(np.float32)))[0, flange, :3, 3]
    scene = Scene.build(boxes=[(p, None, [0.03] * 3)])
    assert not dense_recheck(ur10, scene, free.path)
    pp.set_scene(scene)
    res = pp.plan_approach(T)
    if res.success:
        assert dense_recheck(ur10, scene, res.path), res.reason


def test_options_are_served_in_rank_order():
    """`_serve` checks the next option (and the next cheap stored + short one) per round and takes the first in rank
    order that passes once every option before it has failed: a stored + short option checked early as the cheap
    partner does not jump ahead of a quicker warped motion."""
    import types

    from jaxplan.pick.planner import PickPlanner, _Option

    verdict = {}
    rounds = []

    def fake_check(paths, attached, ranked):  # (every path decided)
        rounds.append(list(paths))
        ok = np.array([verdict[p] for p in paths], bool)
        return ok, np.ones(len(ok), bool)

    def opts():
        a = _Option(1.0, "direct", np.zeros(6), check=["direct"])
        b = _Option(1.1, "warp", np.zeros(6), check=["warped"])
        c = _Option(1.5, "grid", np.zeros(6), check=["line"])
        return [a, b, c]

    stub = types.SimpleNamespace(_check_ranked=fake_check, _realize_warps=lambda options: None,
                                 _end_states=lambda options, attached: None)  # every target state clear
    verdict.update(direct=False, warped=True, line=True)
    chosen = PickPlanner._serve(stub, [opts()], False)[0]
    assert chosen.kind == "warp" and rounds == [["direct", "line"], ["warped"]]
    rounds.clear()
    verdict.update(direct=True)
    assert PickPlanner._serve(stub, [opts()], False)[0].kind == "direct" and rounds == [["direct", "line"]]
    rounds.clear()
    verdict.update(direct=False, warped=False, line=False)
    assert PickPlanner._serve(stub, [opts()], False)[0] is None and len(rounds) == 2
    # From the second round on an option whose target state is blocked fails unchecked: here the warp, so the
    # cheap partner that passed in the first round is served.
    rounds.clear()
    verdict.update(direct=False, warped=True, line=True)

    def blocked(options, attached):
        for o in options:
            o.end_blocked = True

    stub._end_states = blocked
    chosen = PickPlanner._serve(stub, [opts()], False)[0]
    assert chosen.kind == "grid" and rounds == [["direct", "line"], []]
    # Every option's target blocked after the first round: the pick ends with no path checked there, a stored
    # approach's own verdict left open for a repair (`_repairable`), the others failed.
    rounds.clear()
    verdict.update(direct=False, line=False)
    stub._end_states = blocked
    a, c, late = opts()[0], opts()[2], _Option(1.6, "grid", np.zeros(6), stored="stored", check=["stored", "line"])
    assert PickPlanner._serve(stub, [[a, c, late]], False)[0] is None and rounds == [["direct", "line"], []]
    assert [o.passed for o in (a, c, late)] == [[False], [False], [None, False]]
    # Once an option has passed, only the ones ranked above it are still checked (and their target states): here
    # the warp, not the lift and the second grid option ranked below the grid option that passed in round one.
    rounds.clear()
    verdict.update(direct=False, warped=False, line=True, lift="x", stored=True)
    ends = []
    stub._end_states = lambda options, attached: ends.extend(o.kind for o in options)
    lift = _Option(1.55, "lift", np.zeros(6), check=["lift"])
    o = opts() + [lift, _Option(1.6, "grid", np.zeros(6), check=["stored"])]
    chosen = PickPlanner._serve(stub, [o], False)[0]
    assert chosen is o[2] and rounds == [["direct", "line"], ["warped"]] and ends == ["warp"]


def test_repair_candidates_check_the_stored_approaches_left_open():
    """`_repairable`: a stored approach left unchecked (its option ended in collision) is checked before it can be
    repaired; one found clear is not a repair candidate (nothing to repair), one that collides is; known verdicts
    are not checked again."""
    import types

    from jaxplan.pick.planner import PickPlanner, _Option

    checked = []

    def fake_check(paths, attached=False):
        checked.append(list(paths))
        return np.array([p == "clear" for p in paths], bool)

    def grid(stored, passed):
        return _Option(1.0, "grid", np.zeros(6), stored=stored, check=[stored, "line"], passed=passed, checked=True,
                       first_hit=9)

    stub = types.SimpleNamespace(_check=fake_check, grid=types.SimpleNamespace(aabb=np.zeros((1, 2, 10, 6))),
                                 params=types.SimpleNamespace(repair_prefix=0.5))
    a, b, c, d = grid("hit", [False, False]), grid("clear", [None, False]), grid("hit", [None, False]), \
        grid("hit", [True, False])
    early = grid("hit", [False, False])
    early.first_hit = 2  # collides before the prefix a repair keeps
    assert PickPlanner._repairable(stub, [a, b, early, c, d]) == [a, c]
    assert checked == [["clear", "hit"]] and b.passed == [True, False] and c.passed == [False, False]


def test_warp_flag_must_be_a_bool():
    import pytest

    from jaxplan.errors import InvalidInput

    with pytest.raises(InvalidInput, match=r"PickParams.warp = 'no': must be True or False"):
        PickParams(warp="no")
    with pytest.raises(InvalidInput, match=r"PickParams.shortcut = 1"):
        PickParams(shortcut=1)
