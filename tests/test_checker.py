"""The batched state checker: the near check's capacity tiers agree with the whole-scene check."""

import numpy as np
import pytest

from jaxplan.planning import checker
from jaxplan.planning.params import CheckParams
from jaxplan.scene import Scene
from jaxplan.kinematics import tool_pose

SMALL = (2, 2, 2, 1, 1)
LARGE = (8, 16, 64, 8, 8)


def _motion(robot, n_states=700):
    """A long tool-vertical motion from the initial configuration, ``(n_states, 6)`` joint states (the UR10's
    chart is linear in the joints, so a joint-space line with q2 + q3 + q4 and q5 fixed stays on it)."""
    q0 = np.asarray(robot.q_initial, np.float32)
    q1 = q0 + np.array([1.6, 0.3, -0.4, 0.1, 0.0, 0.8], np.float32)
    q1[3] = q0[1] + q0[2] + q0[3] - q1[1] - q1[2]
    return np.linspace(q0, q1, n_states).astype(np.float32)


def _boxes_on(robot, q, k):
    """``k`` small boxes at tool positions along the motion (each blocks part of it)."""
    pos = np.asarray(tool_pose(robot, q[np.linspace(len(q) // 5, len(q) - 1, k).astype(int)]))[:, :3, 3]
    return Scene.build(boxes=[(p, None, [0.03, 0.03, 0.03]) for p in pos])


@pytest.mark.parametrize("k", [1, 5])
def test_tiers_agree_with_the_whole_scene_check(ur10, monkeypatch, k):
    q = _motion(ur10)
    scene = _boxes_on(ur10, q, k)
    params = CheckParams()
    whole = checker.states_valid(ur10, scene, q, params)
    assert 0 < whole.sum() < len(q)  # some states blocked, some clear: the comparison means something
    used = []
    core = checker._near_valid_core

    def spy(*args, capacity):
        out = core(*args, capacity=capacity)
        used.append((capacity, bool(out[1])))
        return out

    np.testing.assert_array_equal(checker.states_valid(ur10, scene, q, params, near=LARGE), whole)
    monkeypatch.setattr(checker, "_near_valid_core", spy)
    tiered = checker.states_valid(ur10, scene, q, params, near=(SMALL, LARGE))
    np.testing.assert_array_equal(tiered, whole)
    tiers_run = {cap for cap, _ in used}
    if k <= SMALL[1]:  # few boxes near: the small tier holds them, the large one never runs
        assert tiers_run == {SMALL} and not any(o for _, o in used)
    else:  # more near than the small tier holds: it overflows, the large tier answers
        assert (SMALL, True) in used and (LARGE, False) in used


def test_every_tier_overflowing_falls_back_to_the_whole_scene(ur10):
    q = _motion(ur10, 300)
    scene = _boxes_on(ur10, q, 6)
    params = CheckParams()
    whole = checker.states_valid(ur10, scene, q, params)
    np.testing.assert_array_equal(checker.states_valid(ur10, scene, q, params, near=((1, 1, 1, 1, 1), SMALL)), whole)
