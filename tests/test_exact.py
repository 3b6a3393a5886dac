"""jaxplan.exact: the broad phase of the coal re-check gives the answer of every pair."""

import numpy as np
import pytest

import jaxplan
from jaxplan.exact import ExactChecker, object_geometry, scene_geometry
from jaxplan.task import TaskGeometry


def _scene(rng, n: int) -> jaxplan.Scene:
    """Every primitive kind around the arm's reach (rotated boxes included), and a floor plane."""
    c = lambda: rng.uniform([-1.2, -1.2, 0.0], [1.2, 1.2, 1.5])  # noqa: E731
    R = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    R *= np.sign(np.linalg.det(R))
    return jaxplan.Scene.build(
        planes=[([0.0, 0.0, 1.0], -0.05)],
        boxes=[(c(), R if k % 2 else None, rng.uniform(0.03, 0.2, 3)) for k in range(n)],
        spheres=[(c(), rng.uniform(0.03, 0.15)) for _ in range(n)],
        capsules=[(p, p + rng.uniform(-0.3, 0.3, 3), rng.uniform(0.02, 0.1)) for p in (c() for _ in range(n // 2))],
        cylinders=[(p, p + rng.uniform(-0.3, 0.3, 3), rng.uniform(0.02, 0.1)) for p in (c() for _ in range(n // 2))],
    )


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m"])
def test_broadphase_gives_every_pairs_answer(name):
    robot = jaxplan.load_robot(name)
    ex = ExactChecker(robot)
    rng = np.random.default_rng(7)
    obj = object_geometry(TaskGeometry())
    lo, hi = np.asarray(robot.restrict_lower), np.asarray(robot.restrict_upper)
    hits = misses = 0
    for k in range(3):
        obstacles = scene_geometry(_scene(rng, 6 + 4 * k))
        q = rng.uniform(lo, hi, (24, robot.dof))  # self-collisions among them too
        for margin, att in ((0.0, None), (0.02, obj), (0.1, None)):
            fast = ex.collides_with(q, obstacles, margin, att)
            every = ex.collides_with(q, obstacles, margin, att, broadphase=False)
            np.testing.assert_array_equal(fast, every)
            hits, misses = hits + int(every.sum()), misses + int((~every).sum())
    assert hits > 20 and misses > 20  # both answers occur, so the comparison means something
    # Self-collision only (no obstacles) and no states at all.
    q = rng.uniform(lo, hi, (24, robot.dof))
    np.testing.assert_array_equal(ex.collides_with(q, []), ex.collides_with(q, [], broadphase=False))
    assert ex.collides_with(np.zeros((0, robot.dof)), obstacles).shape == (0,)


def test_broadphase_skips_far_content(ur10):
    """A scene of many far primitives costs the re-check no coal calls for them (the online benchmark's far
    content: thousands of voxel spheres several metres away)."""
    ex = ExactChecker(ur10)
    far = jaxplan.Scene.build(spheres=[([6.0 + 0.1 * i, 4.0, 1.0], 0.05) for i in range(500)])
    q = np.asarray(ur10.q_initial)[None]
    calls = []
    import coal

    real = coal.collide
    try:
        coal.collide = lambda *a: calls.append(1) or real(*a)
        assert not ex.collides(q, far, 0.01, self_collision=False)[0]
    finally:
        coal.collide = real
    assert calls == []
