"""Batched FK against pytorch-kinematics on the same URDF, shapes, Jacobian and tilt."""

from pathlib import Path

import numpy as np
import pytest
import pytorch_kinematics as pk
import torch

from jaxplan import kinematics as K


def _reference_chain(robot):
    urdf = Path(robot.urdf_path)
    return pk.build_serial_chain_from_urdf(urdf.read_bytes(), robot.tool_link).to(dtype=torch.float64)


def test_fk_matches_pytorch_kinematics(robot):
    chain = _reference_chain(robot)
    rng = np.random.default_rng(0)
    q = rng.uniform(np.asarray(robot.lower), np.asarray(robot.upper), (1000, robot.dof))
    ref = chain.forward_kinematics(torch.tensor(q), end_only=False)
    Ts = np.asarray(K.link_poses(robot, q), dtype=np.float64)
    compared = 0
    for i, name in enumerate(robot.link_names):
        if name not in ref:
            continue
        m = ref[name].get_matrix().numpy()
        assert np.abs(m[:, :3, 3] - Ts[:, i, :3, 3]).max() < 1e-5, name
        assert np.abs(m[:, :3, :3] - Ts[:, i, :3, :3]).max() < 1e-5, name
        compared += 1
    assert compared >= robot.dof + 1
    # The tool is the TCP: the URDF tool link times the end effector's constant offset.
    Tl = np.asarray(robot.T_frame_link, np.float64)
    offset = np.linalg.inv(Tl[robot.link_names.index(robot.tool_link)]) @ Tl[-1]
    tool = np.asarray(K.tool_pose(robot, q))
    np.testing.assert_allclose(tool, ref[robot.tool_link].get_matrix().numpy() @ offset, atol=1e-5)
    # The host FK (load-time checks, chart references) is the same chain in float64.
    for link in (robot.link_names.index(robot.tool_link), len(robot.link_names) - 1):
        np.testing.assert_allclose(K.link_pose_host(robot, q, link), Ts[:, link], atol=1e-5)


@pytest.mark.parametrize("shape", [(), (1,), (3, 1, 2)])
def test_batch_shapes_broadcast(ur10, shape):
    rng = np.random.default_rng(1)
    q = rng.uniform(-3, 3, shape + (6,))
    T = np.asarray(K.tool_pose(ur10, q))
    assert T.shape == shape + (4, 4)
    flat = np.asarray(K.tool_pose(ur10, q.reshape(-1, 6)))
    np.testing.assert_allclose(T.reshape(-1, 4, 4), flat, atol=1e-6)
    assert K.link_poses(ur10, q).shape == shape + (len(ur10.link_names), 4, 4)
    assert K.tool_tilt(ur10, q).shape == shape


def test_jacobian_matches_finite_differences(robot):
    rng = np.random.default_rng(2)
    q = rng.uniform(-2, 2, (5, robot.dof))
    J = np.asarray(K.jacobian(robot, q), dtype=np.float64)
    eps = 1e-3
    for j in range(robot.dof):
        dq = np.zeros(robot.dof)
        dq[j] = eps
        Tp = np.asarray(K.tool_pose(robot, q + dq), dtype=np.float64)
        Tm = np.asarray(K.tool_pose(robot, q - dq), dtype=np.float64)
        lin = (Tp[:, :3, 3] - Tm[:, :3, 3]) / (2 * eps)
        dR = (Tp[:, :3, :3] - Tm[:, :3, :3]) / (2 * eps) @ np.swapaxes(Tp[:, :3, :3] + Tm[:, :3, :3], 1, 2) / 2
        ang = np.stack([dR[:, 2, 1], dR[:, 0, 2], dR[:, 1, 0]], -1)
        np.testing.assert_allclose(J[:, :3, j], lin, atol=2e-3)
        np.testing.assert_allclose(J[:, 3:, j], ang, atol=2e-3)


def test_tilt_zero_for_gripper_down_configurations(robot):
    q = np.stack([robot.q_initial, robot.q_final])
    assert np.degrees(np.asarray(K.tool_tilt(robot, q))).max() < 1e-3
    T = np.asarray(K.tool_pose(robot, q))
    tilt = np.degrees(np.arccos(np.clip(-T[:, 2, 2], -1, 1)))
    np.testing.assert_allclose(np.asarray(np.degrees(K.tool_tilt(robot, q))), tilt, atol=1e-3)


def test_bad_joint_arrays_are_named(ur10):
    with pytest.raises(ValueError, match=r"shape \(\*batch, 6\), got \(4, 5\)"):
        K.tool_pose(ur10, np.zeros((4, 5)))
    q = np.zeros((3, 6))
    q[1, 2] = np.nan
    with pytest.raises(ValueError, match=r"non-finite value at index \(1, 2\)"):
        K.tool_pose(ur10, q)
