"""Tool-vertical charts: every chart state is gripper-down, the charts of the closed forms agree with the
generic one built from the robot's constants, the Newton IK onto the generic chart hits its target, and an
orientation the wrist cannot reach is rejected."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxplan
from jaxplan.planning.chart import (
    VerticalChart,
    align_to_chart,
    chart_bounds,
    chart_for,
    chart_ik,
    from_joints,
    realize,
    realize_lines,
    to_joints,
)
from jaxplan.workspace import gripper_down


def _random_u(robot, chart, n, rng, spread=0.4):
    u0 = np.asarray(from_joints(robot, chart, np.asarray(robot.q_initial)), np.float64)
    return (u0 + rng.normal(0, spread, (n, 4))).astype(np.float32)


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m", "xarm6"])
def test_chart_states_are_gripper_down_with_the_chart_yaw(name):
    robot = jaxplan.load_robot(name)
    chart = chart_for(robot, robot.q_initial)
    rng = np.random.default_rng(0)
    U = _random_u(robot, chart, 2000, rng)
    Q = np.asarray(to_joints(robot, chart, U))
    ok = np.all(np.isfinite(Q), -1)
    assert ok.mean() > 0.9
    T = np.asarray(jaxplan.tool_pose(robot, Q[ok]), np.float64)
    assert np.abs(T[:, 2, 2] + 1.0).max() < 1e-5  # tool z = world -z
    if chart.family != "ur":  # the UR chart's 4th coordinate is wrist 3, the others' is the yaw itself
        yaw = np.arctan2(T[:, 1, 0], T[:, 0, 0])
        assert np.abs(np.angle(np.exp(1j * (yaw - U[ok, 3])))).max() < 1e-4
    # from_joints inverts to_joints, and chart states are on the chart.
    np.testing.assert_allclose(np.asarray(from_joints(robot, chart, Q[ok]))[:, :3], U[ok, :3], atol=1e-6)
    _, on = align_to_chart(robot, chart, Q[ok])
    assert np.asarray(on).all()


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m"])
def test_generic_chart_equals_the_closed_form_chart(name):
    """The wrist solved from the URDF's constant transforms (Paden–Kahan) matches the family's own chart."""
    robot = jaxplan.load_robot(name)
    chart = chart_for(robot, robot.q_initial)
    q0 = np.asarray(robot.q_initial, np.float64)
    generic = next(c for c in (VerticalChart("generic", b, jnp.float32(0), jnp.float32(0), jnp.asarray(q0[3:], jnp.float32))
                               for b in (0, 1))
                   if np.abs(np.asarray(to_joints(robot, c, from_joints(robot, c, q0))) - q0).max() < 1e-4)
    rng = np.random.default_rng(1)
    Q = np.asarray(to_joints(robot, chart, _random_u(robot, chart, 500, rng, 0.3)))
    Q = Q[np.all(np.isfinite(Q), -1)]
    back = np.asarray(to_joints(robot, generic, from_joints(robot, generic, Q)))
    d = np.angle(np.exp(1j * (back - Q)))  # equal up to 2π per joint
    assert np.abs(d).max() < 2e-4


def test_subproblems_solve_or_say_unreachable():
    """Paden–Kahan subproblem 2 with a 60° wrist (no full SO(3) coverage, as on a Jaco-type arm): solutions
    rotate p onto q; unreachable targets are flagged, and a NaN chart state fails every check."""
    from jaxplan.ik.subproblems import rotate, subproblem2
    from jaxplan.planning.checker import states_valid

    rng = np.random.default_rng(2)
    w1 = np.array([0.0, 0.0, 1.0])
    w2 = np.array([np.sin(np.pi / 3), 0.0, np.cos(np.pi / 3)])
    p = rng.normal(size=(2000, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    q = rng.normal(size=(2000, 3))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    W1, W2 = np.broadcast_to(w1, p.shape), np.broadcast_to(w2, p.shape)
    for sign in (1.0, -1.0):
        t1, t2, ok = (np.asarray(x) for x in subproblem2(jnp.asarray(W1), jnp.asarray(W2), jnp.asarray(p),
                                                            jnp.asarray(q), sign))
        assert 0.05 < ok.mean() < 0.95  # some targets are out of the wrist's reach
        got = np.asarray(rotate(jnp.asarray(W1), jnp.asarray(t1), rotate(jnp.asarray(W2), jnp.asarray(t2), jnp.asarray(p))))
        assert np.abs(got[ok] - q[ok]).max() < 1e-4
        assert np.abs(got[~ok] - q[~ok]).max(axis=1).min() > 1e-4  # where flagged, no exact solution was returned
    robot = jaxplan.load_robot("xarm6")
    nan = np.full((3, 6), np.nan, np.float32)
    assert not states_valid(robot, jaxplan.Scene.build(), nan, jaxplan.CheckParams(restricted=False)).any()


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m", "xarm6"])
def test_chart_ik_reaches_gripper_down_targets(name):
    robot = jaxplan.load_robot(name)
    chart = chart_for(robot, robot.q_initial)
    spec = jaxplan.default_workspace(name)
    rng = np.random.default_rng(3)
    P = rng.uniform(spec.min, spec.max, (300, 3))
    T = gripper_down(P, rng.uniform(-np.pi, np.pi, 300))
    q, found = chart_ik(robot, chart, T, robot.q_initial)
    assert found.mean() > 0.6
    Tq = np.asarray(jaxplan.tool_pose(robot, q[found]), np.float64)
    np.testing.assert_allclose(Tq[:, :3, 3], P[found], atol=5e-4)
    np.testing.assert_allclose(Tq[:, :3, :3], T[found][:, :3, :3], atol=2e-3)
    lo, hi = np.asarray(robot.restrict_lower), np.asarray(robot.restrict_upper)
    assert np.all((q[found] >= lo - 1e-5) & (q[found] <= hi + 1e-5))


def test_coupled_limit_rejects_ik_solutions():
    """FANUC: a J2/J3 coupling tightened past every workspace solution leaves the chart IK nothing."""
    robot = jaxplan.load_robot("fanuc_m20ia20m")
    chart = chart_for(robot, robot.q_initial)
    T = np.asarray(jaxplan.tool_pose(robot, np.asarray(robot.q_final)[None]))
    q, found = chart_ik(robot, chart, T, robot.q_initial)
    assert found.all()
    s = float(q[0, 2] - q[0, 1])
    tight = jaxplan.robot.replace(robot, coupled_upper=jnp.asarray([s - 0.05], jnp.float32))
    _, found = chart_ik(tight, chart, T, robot.q_initial)
    assert not found.any()


def test_realize_on_a_nonlinear_chart_returns_a_writable_dense_path():
    """The FANUC crash of issue 9: `realize` wrote into a read-only JAX array."""
    robot = jaxplan.load_robot("fanuc_m20ia20m")
    chart = chart_for(robot, robot.q_initial)
    corners = np.stack([np.asarray(robot.q_initial), np.asarray(robot.q_final)])[None]
    path = realize(robot, chart, corners, np.radians(1.0))
    assert path.flags.writeable and path.shape[1] > 2
    np.testing.assert_allclose(path[0, [0, -1]], corners[0], atol=1e-6)
    tilt = np.degrees(np.asarray(jaxplan.tool_tilt(robot, path[0])))
    assert tilt.max() < 0.1


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m"])
def test_realize_lines_samples_each_line_on_its_own(name):
    """One pick's straight lines in one call, each with its own samples: a long line as `realize` gives it alone,
    a short one with few samples (not the long one's), ends exact."""
    robot = jaxplan.load_robot(name)
    chart = chart_for(robot, robot.q_initial)
    q0, q1 = np.asarray(robot.q_initial, np.float64), np.asarray(robot.q_final, np.float64)
    a = np.stack([q0, q0, q1])
    b = np.stack([q1, q0 + 0.02 * (q1 - q0), q1])  # long, short, zero length
    res = np.radians(1.0)
    lines = realize_lines(robot, chart, a, b, res)
    assert len(lines) == 3
    for p, x, y in zip(lines, a, b):
        np.testing.assert_array_equal(p[0], x)
        np.testing.assert_array_equal(p[-1], y)
    if chart.linear:
        assert [len(p) for p in lines] == [2, 2, 2]
        return
    alone = realize(robot, chart, np.stack([a[0], b[0]])[None], res)[0]
    assert len(lines[0]) == len(alone) > 10
    np.testing.assert_allclose(lines[0], alone, atol=2e-5)
    assert 2 <= len(lines[1]) <= 4 and len(lines[2]) == 2
    tilt = np.degrees(np.asarray(jaxplan.tool_tilt(robot, np.concatenate(lines).astype(np.float32))))
    assert tilt.max() < 0.1


def test_chart_bounds_contain_both_ends():
    robot = jaxplan.load_robot("fanuc_m20ia20m")
    chart = chart_for(robot, robot.q_initial)
    u0 = np.asarray(from_joints(robot, chart, np.asarray(robot.q_initial)), np.float64)
    u1 = np.asarray(from_joints(robot, chart, np.asarray(robot.q_final)), np.float64)
    lo, hi = chart_bounds(robot, chart, u0, u1)
    assert np.all(lo <= np.minimum(u0, u1)) and np.all(hi >= np.maximum(u0, u1))
    assert hi[3] - lo[3] <= abs(u1[3] - u0[3]) + 2 * np.pi + 1e-9


def test_chart_maps_pad_to_five_sizes():
    from jaxplan.planning.chart import MAX_BATCH, padded_size

    sizes = {padded_size(n) for n in range(1, MAX_BATCH + 1)}
    assert sizes == {64, 256, 1024, 4096, MAX_BATCH}
    assert all(padded_size(n) >= n for n in range(1, MAX_BATCH + 1))
    assert padded_size(3 * MAX_BATCH) == MAX_BATCH  # larger inputs run in chunks of MAX_BATCH
