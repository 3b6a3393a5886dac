"""`solve_ik` (world frames, limit filtering, unwrapping) and the numeric DLS fallback, both robots."""

import numpy as np
import pytest

import jaxplan
from jaxplan.ik import select_branch, solve_ik, solve_ik_numeric, within_limits
from jaxplan.kinematics import tool_pose


def _rot_err(Ra, Rb):
    c = (np.trace(np.swapaxes(Ra, -1, -2) @ Rb, axis1=-2, axis2=-1) - 1) / 2
    return np.arccos(np.clip(c, -1, 1))


def test_round_trip_10k_every_valid_branch(robot):
    if robot.ik_family == "numeric":
        pytest.skip(f"{robot.name} has no closed form (its chart IK: tests/test_chart.py)")
    rng = np.random.default_rng(0)
    q = rng.uniform(np.asarray(robot.lower), np.asarray(robot.upper), (12_000, robot.dof)).astype(np.float32)
    q = q[np.asarray(within_limits(robot, q))][:10_000]  # the coupled limits too (FANUC J2/J3)
    assert len(q) == 10_000
    T = np.asarray(tool_pose(robot, q))
    qs, valid = (np.asarray(a) for a in solve_ik(robot, T))
    assert valid.any(1).mean() > 0.999
    Tb = np.asarray(tool_pose(robot, qs.reshape(-1, robot.dof))).reshape(qs.shape[:2] + (4, 4))
    v = valid
    assert np.abs(Tb[..., :3, 3] - T[:, None, :3, 3])[v].max() < 1e-4
    assert _rot_err(Tb[..., :3, :3], np.broadcast_to(T[:, None, :3, :3], Tb[..., :3, :3].shape))[v].max() < 1e-3
    # valid branches respect the joint limits
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    assert np.all((qs[v] >= lo - 1e-5) & (qs[v] <= hi + 1e-5))


def test_branch_nearest_reference(ur10):
    q0 = np.asarray(ur10.q_initial)
    T = np.asarray(tool_pose(ur10, q0[None]))
    qs, valid = solve_ik(ur10, T, q0[None])
    best, found = select_branch(qs, valid, q0[None], ur10.lower, ur10.upper)
    assert bool(found[0]) and np.abs(np.asarray(best)[0] - q0).max() < 1e-3


def test_unreachable_and_bad_poses(ur10):
    T = np.eye(4)[None].repeat(2, 0)
    T[:, 0, 3] = 5.0
    _, valid = solve_ik(ur10, T)
    assert not np.asarray(valid).any()
    bad = np.eye(4)
    bad[1, 3] = np.nan
    with pytest.raises(ValueError, match=r"non-finite value at index \(1, 3\)"):
        solve_ik(ur10, bad)
    with pytest.raises(ValueError, match=r"shape \(\*batch, 4, 4\)"):
        solve_ik(ur10, np.eye(3))
    with pytest.raises(ValueError, match=r"not orthonormal"):
        solve_ik(ur10, 2 * np.eye(4))


def test_numeric_ik_on_any_urdf(robot):
    bare = jaxplan.load_robot(robot.urdf_path, tool_link="tool0")
    rng = np.random.default_rng(1)
    lo, hi = np.maximum(np.asarray(bare.lower), -1.5), np.minimum(np.asarray(bare.upper), 1.5)
    q = rng.uniform(lo + 0.3, hi - 0.3, (200, 6)).astype(np.float32)  # seeds below stay inside the limits
    T = np.asarray(tool_pose(bare, q))
    seeds = q + rng.uniform(-0.3, 0.3, q.shape).astype(np.float32)
    qn, ok = solve_ik_numeric(bare, T, seeds)
    assert np.asarray(ok).mean() > 0.9
    Tn = np.asarray(tool_pose(bare, np.asarray(qn)))
    ok = np.asarray(ok)
    assert np.abs(Tn[ok, :3, 3] - T[ok, :3, 3]).max() < 1e-4


@pytest.mark.parametrize("solver", ["solve_ik", "solve_ik_numeric"])
def test_bad_reference_joints_are_named(ur10, solver):
    """A reference / seed that is not joint values fails as an `InvalidInput` naming the argument."""
    from jaxplan import ik
    from jaxplan.errors import InvalidInput

    fn = getattr(ik, solver)
    name = "q_ref" if solver == "solve_ik" else "q0"
    T = np.eye(4)[None].repeat(3, 0)
    T[:, :3, 3] = [0.6, 0.2, 0.4]
    T[:, :3, :3] = np.diag([1.0, -1.0, -1.0])
    for bad, message in ((["a"] * 6, "must be numbers"), ({"q": 1}, "must be numbers"), ([0.0] * 5, "end in 6 joints"),
                         ([0.0, np.nan, 0, 0, 0, 0], r"non-finite value at index \(1,\)"),
                         (np.zeros((2, 6)), r"does not broadcast to the \(3,\) poses")):
        with pytest.raises(InvalidInput, match=f"{name}.*{message}|{message}.*{name}|{name} {message}"):
            fn(ur10, T, bad)
    q, _ = fn(ur10, T, np.zeros((3, 6)))  # one reference per pose, and one for all, are fine
    assert q.shape[0] == 3
    fn(ur10, T, np.zeros(6))
