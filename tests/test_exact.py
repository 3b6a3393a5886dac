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


def _plain_collides(ex: ExactChecker, q, obstacles, margin, attached):
    """The reference: coal on every pair, one state at a time, straight from the link poses (no shape tables, no
    broad phase, nothing reused between calls)."""
    import coal

    robot = ex.robot
    req = coal.CollisionRequest()
    req.security_margin = margin
    tf = lambda T: coal.Transform3s(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))  # noqa: E731
    collide = lambda g1, T1, g2, T2: coal.collide(g1, tf(T1), g2, tf(T2), req, coal.CollisionResult()) > 0  # noqa: E731
    geometry = dict(ex.geometry)
    if ex.end_effector is not None:
        geometry[ex.end_effector[0]] = [(ex.end_effector[1], np.eye(4))]
    out = []
    for k in range(len(q)):
        poses = {n: T[0] for n, T in ex.link_poses(q[k : k + 1]).items()}
        bodies = [(g, poses[n] @ T) for n, gs in geometry.items() for g, T in gs
                  if robot.link_frame[robot.link_names.index(n)] >= 1]
        if attached is not None:
            bodies.append((attached[0], ex.tcp_poses(q[k : k + 1])[0] @ attached[1]))
        hit = any(collide(g, T, go, To) for g, T in bodies for go, To in obstacles)
        hit = hit or any(collide(g1, poses[a] @ T1, g2, poses[b] @ T2) for a, b in ex.self_pairs
                         for g1, T1 in geometry.get(a, []) for g2, T2 in geometry.get(b, []))
        out.append(hit)
    return np.array(out)


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m"])
def test_collides_with_equals_coal_on_every_pair(name):
    """The batched check (one shape table, reused coal transforms, per-scene obstacle boxes) answers as coal asked
    about every robot shape and every obstacle, state by state."""
    robot = jaxplan.load_robot(name)
    ex = ExactChecker(robot)
    rng = np.random.default_rng(11)
    obj = object_geometry(TaskGeometry())
    lo, hi = np.asarray(robot.restrict_lower), np.asarray(robot.restrict_upper)
    obstacles = scene_geometry(_scene(rng, 6))
    q = rng.uniform(lo, hi, (30, robot.dof))
    answers = []
    for margin, att in ((0.0, None), (0.03, obj)):
        fast = ex.collides_with(q, obstacles, margin, att)
        fast_again = ex.collides_with(q, obstacles, margin, att)  # the obstacle boxes kept from the first call
        np.testing.assert_array_equal(fast, _plain_collides(ex, q, obstacles, margin, att))
        np.testing.assert_array_equal(fast_again, fast)
        answers.append(fast)
    both = np.concatenate(answers)
    assert both.any() and not both.all()


def test_fk_runs_on_one_torch_thread_and_restores_the_count(ur10, monkeypatch):
    """A second OpenMP thread would spin on the other core after each FK and slow the JAX query that follows;
    the caller's own torch setting is left as it was."""
    import torch

    ex = ExactChecker(ur10)
    seen = []
    fk = ex.chain.forward_kinematics_tensor

    def spy(th):
        seen.append(torch.get_num_threads())
        return fk(th)

    monkeypatch.setattr(ex.chain, "forward_kinematics_tensor", spy)
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    try:
        poses = ex.tcp_poses(np.repeat(np.asarray(ur10.q_initial, np.float64)[None], 3, 0))
        assert seen == [1] and torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(before)
    assert poses.shape == (3, 4, 4)
