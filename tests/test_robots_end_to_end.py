"""Every robot in robots/ runs the main job end to end on a small workspace: the grid script computes,
verifies and stores a grid (OMPL fill-in included where the batch cannot serve a cell) and its recording;
the stored motions and online picks planned on it are re-checked on the real meshes with coal, every
state gripper-down, inside the limits (the FANUC's J2/J3 coupling included)."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import jaxplan
from jaxplan.exact import ExactChecker, object_geometry
from jaxplan.grid import CellGrid
from jaxplan.paths import densify
from jaxplan.workspace import gripper_down

ROOT = Path(__file__).resolve().parent.parent

# Small workspaces (min, max) per robot; the UR10's and the FANUC's include high cells next to the robot's
# column whose motions the batch candidates cannot serve, so OMPL fills them in.
SMALL = {
    "ur10": ((0.35, -0.44, 0.56), (0.49, -0.37, 0.56)),
    "fanuc_m20ia20m": ((0.77, -0.49, 0.84), (0.84, -0.42, 0.84)),
    "xarm6": ((0.20, -0.36, 0.08), (0.28, -0.28, 0.16)),
}


def test_every_shipped_robot_has_a_small_workspace_here():
    assert set(SMALL) == set(jaxplan.available_robots())


@pytest.fixture(scope="module", params=sorted(SMALL))
def computed(request, tmp_path_factory):
    name = request.param
    out = tmp_path_factory.mktemp(name) / "grid"
    lo, hi = SMALL[name]
    cmd = [sys.executable, str(ROOT / "scripts" / "compute_grid.py"), "--robot", name, "--name", f"{name}_small",
           "--min", *map(str, lo), "--max", *map(str, hi), "--out", str(out), "--rrd", str(out.with_suffix(".rrd")),
           "--workers", "1", "--time-limit", "1.0", "--attempts", "2"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stdout + r.stderr
    robot = jaxplan.load_robot(name)
    return robot, CellGrid.load(out, robot), out, r.stdout


def _limits_ok(robot, q):
    lo, hi = np.asarray(robot.restrict_lower), np.asarray(robot.restrict_upper)
    ok = np.all((q >= lo - 1e-5) & (q <= hi + 1e-5), axis=-1)
    A = np.asarray(robot.coupled_A)
    if len(A):
        s = q @ A.T
        ok &= np.all((s >= np.asarray(robot.coupled_lower) - 1e-5) & (s <= np.asarray(robot.coupled_upper) + 1e-5), -1)
    return ok


def test_main_job_stores_verified_motions(computed):
    robot, grid, out, stdout = computed
    assert grid.ok.sum() >= max(2, len(grid) // 3), grid.counts()
    assert out.with_suffix(".rrd").stat().st_size > 10_000
    if robot.name != "xarm6":
        assert grid.params["timings"]["ompl_jobs"] > 0 and (grid.source == 3).any(), "no OMPL fill-in was exercised"
    exact = ExactChecker(robot)
    geo = grid.grid_params.geometry
    obj = object_geometry(geo)
    empty = jaxplan.Scene.build()
    for c in np.nonzero(grid.ok)[0]:
        for paths, lengths, att in ((grid.approach, grid.approach_len, None), (grid.retract, grid.retract_len, obj)):
            P = densify(paths[c, : lengths[c]], np.radians(0.5))
            assert np.degrees(np.asarray(jaxplan.tool_tilt(robot, P))).max() <= 1.0
            assert _limits_ok(robot, P).all()
            assert not exact.collides(P[:: max(1, len(P) // 60)], empty, attached=att).any()


def test_picks_on_the_stored_grid(computed):
    robot, grid, _, _ = computed
    planner = jaxplan.PickPlanner(robot, grid, params=jaxplan.PickParams(shortcut=False))  # the grid's part
    exact = ExactChecker(robot)
    rng = np.random.default_rng(0)
    ok = np.nonzero(grid.ok)[0]
    served = 0
    for c in rng.choice(ok, size=min(3, len(ok)), replace=False):
        p = grid.poses[c, :3, 3] + rng.uniform(-0.02, 0.02, 3)
        yaw = np.arctan2(grid.poses[c, 1, 0], grid.poses[c, 0, 0]) + rng.uniform(-0.2, 0.2)
        res = planner.plan_approach(gripper_down(p[None], np.array([yaw]))[0])
        assert res.success, res.reason
        served += res.mode == "grid"
        P = densify(res.path, np.radians(0.5))
        assert np.degrees(np.asarray(jaxplan.tool_tilt(robot, P))).max() <= 1.0
        assert _limits_ok(robot, P).all()
        assert not exact.collides(P[:: max(1, len(P) // 60)], jaxplan.Scene.build()).any()
        T_end = np.asarray(jaxplan.tool_pose(robot, res.path[-1][None]))[0]
        np.testing.assert_allclose(T_end[:3, 3], p, atol=1e-3)
        back = planner.plan_retract(res.path[-1])
        assert back.success, back.reason
        np.testing.assert_allclose(back.path[-1], np.asarray(robot.q_final), atol=1e-4)
    assert served >= 1


def test_a_start_that_breaks_a_coupled_limit_is_named(computed):
    """current_q / grasp_q inside every joint's own limits but outside a coupled one (the FANUC's J2/J3) are bad
    input, named with the coupling (they were planned from)."""
    robot, grid, _, _ = computed
    A = np.asarray(robot.coupled_A, float)
    if not len(A):
        pytest.skip(f"{robot.name} has no coupled limits")
    planner = jaxplan.PickPlanner(robot, grid)
    lo, hi = np.asarray(robot.lower, float), np.asarray(robot.upper, float)
    q = np.asarray(robot.q_initial, float).copy()
    k, j = 0, int(np.nonzero(A[0])[0][-1])
    # move one coupled joint, within its own limits, until the coupled sum leaves its upper bound
    for v in np.linspace(lo[j], hi[j], 2001)[:: int(np.sign(A[k, j]))]:
        q[j] = v
        if A[k] @ q > float(robot.coupled_upper[k]) + 1e-3:
            break
    assert A[k] @ q > float(robot.coupled_upper[k]), "no joint value breaks the coupling"
    name = robot.joint_names[j]
    with pytest.raises(jaxplan.InvalidInput, match=rf"current_q: .*{name} = .* outside the coupled limit #0"):
        planner.plan_approach(grid.poses[int(np.nonzero(grid.ok)[0][0])].astype(float), q)
    with pytest.raises(jaxplan.InvalidInput, match=r"grasp_q: .* outside the coupled limit #0"):
        planner.plan_retract(q)


def test_a_warped_motion_through_an_obstacle_is_not_returned(computed):
    """A box on the warped approach a pick is served with (at the flange, 60 % along): planned again, whatever is
    returned is clear of it on the real meshes. On a non-linear chart (FANUC, xArm6) a warp is ranked by its
    joint-space estimate and mapped through the chart only when it comes up for its check
    (`PickPlanner._realize_warps`); this is that check, on every robot."""
    robot, grid, _, _ = computed
    planner = jaxplan.PickPlanner(robot, grid, params=jaxplan.PickParams(shortcut=False))
    exact = ExactChecker(robot)
    for c in np.nonzero(grid.ok)[0]:
        P = grid.poses[c].astype(float)
        T = gripper_down(P[:3, 3][None] + [0.02, -0.015, 0.0], np.array([np.arctan2(P[1, 0], P[0, 0]) + 0.3]))[0]
        free = planner.plan_approach(T)
        if free.success and [lab for _, lab in free.segments] == ["warped"]:
            break
    else:
        pytest.fail("no pick near a cell was served by a warped approach")
    dense = densify(free.path, np.radians(1.0))
    q = dense[int(0.6 * len(dense))]
    flange = robot.link_names.index(robot.tool_link)
    p = np.asarray(jaxplan.link_poses(robot, q[None].astype(np.float32)))[0, flange, :3, 3]
    scene = jaxplan.Scene.build(boxes=[(p, None, [0.03] * 3)])
    assert exact.path_collides(free.path, scene)
    planner.set_scene(scene)
    res = planner.plan_approach(T)
    if res.success:
        assert not exact.path_collides(res.path, scene, resolution_deg=1.0), res.reason


def test_warps_of_straight_chart_approaches_are_the_direct_motion(computed, monkeypatch):
    """On a non-linear chart a stored straight chart approach (the grid's source "direct") warped onto a target a few
    cm away lies on the straight chart line to it, so a pick beside such a cell is offered the direct motion and no
    copy of it as a warp (each copy was checked in turn when the direct motion was blocked)."""
    from jaxplan.grid.store import SOURCE
    from jaxplan.pick.planner import PickPlanner
    from jaxplan.planning.chart import chart_from_joints

    robot, grid, _, _ = computed
    planner = jaxplan.PickPlanner(robot, grid)
    if planner.chart.linear:
        pytest.skip("linear chart: a straight stored motion is a joint-space line (path_corners)")
    rows = np.nonzero(grid.source[planner._ok, 0] == SOURCE.index("direct"))[0]
    assert len(rows), "no straight stored approach in the small grid"
    offered = []
    serve = PickPlanner._serve
    monkeypatch.setattr(planner, "_serve", lambda options, attached: offered.append(options) or
                        serve(planner, options, attached))
    tested = 0
    for r in rows[:4]:
        P = grid.poses[planner._ok[r]].astype(float)
        T = gripper_down(P[:3, 3][None] + [0.02, -0.015, 0.0], np.array([np.arctan2(P[1, 0], P[0, 0]) + 0.2]))[0]
        _, _, qt, found = planner._ik(T[None], planner._qc[r][None])
        if not found[0]:
            continue
        W, L, _, ok = planner._warped(np.array([r]), qt[:1].astype(np.float64), True)
        assert ok[0]
        U = np.asarray(chart_from_joints(robot, planner.chart, W[0, : L[0]]), np.float64)
        t = (U - U[0]) @ (U[-1] - U[0]) / ((U[-1] - U[0]) @ (U[-1] - U[0]))
        assert np.abs(U - (U[0] + t[:, None] * (U[-1] - U[0]))).max() < 1e-5  # on the chart line to the target
        offered.clear()
        planner.plan_approach(T)
        opts = offered[0][0]
        direct = [o.q_target for o in opts if o.kind == "direct"]
        if not any(np.abs(d - qt[0]).max() < 1e-6 for d in direct):
            continue  # (the direct option is on another branch: the warp stays)
        assert not [o for o in opts if o.kind == "warp" and o.cell == r], "a copy of the direct motion as a warp"
        tested += 1
    assert tested
