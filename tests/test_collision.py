"""Sphere-model collision against coal's exact distances, batching, masks and NaN safety."""

import coal
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxplan import collision as C
from jaxplan.exact import scene_geometry
from jaxplan.scene import Scene


def _rot(rng):
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _coal_distance(g1, p1, g2, T2):
    o1 = coal.CollisionObject(g1, coal.Transform3s(np.eye(3), np.asarray(p1, float)))
    o2 = coal.CollisionObject(g2, T2)
    return coal.distance(o1, o2, coal.DistanceRequest(), coal.DistanceResult())


def _random_scene(rng):
    boxes, spheres, capsules, cylinders = [], [], [], []
    for _ in range(3):
        boxes.append((rng.uniform(-1, 1, 3), _rot(rng), rng.uniform(0.05, 0.3, 3)))
        spheres.append((rng.uniform(-1, 1, 3), rng.uniform(0.05, 0.3)))
        a = rng.uniform(-1, 1, 3)
        capsules.append((a, a + rng.uniform(-0.4, 0.4, 3), rng.uniform(0.03, 0.2)))
        b = rng.uniform(-1, 1, 3)
        cylinders.append((b, b + rng.uniform(-0.4, 0.4, 3), rng.uniform(0.03, 0.2)))
    planes = [(np.array([0.0, 0.0, 1.0]), -0.8), (rng.normal(size=3), -1.0)]
    return planes, boxes, spheres, capsules, cylinders


def _coal_geoms(*prims):
    return [(g, coal.Transform3s(T[:3, :3].copy(), T[:3, 3].copy())) for g, T in scene_geometry(Scene.build(*prims))]


def test_point_distances_match_coal():
    rng = np.random.default_rng(0)
    prims = _random_scene(rng)
    scene = Scene.build(*prims)
    geoms = _coal_geoms(*prims)
    pts = rng.uniform(-1.2, 1.2, (300, 3))
    r = 0.05
    ours = np.asarray(C.point_distances(scene, jnp.asarray(pts, jnp.float32))) - r
    ref = np.array([min(_coal_distance(coal.Sphere(r), p, g, T) for g, T in geoms) for p in pts])
    # Separations are exact in both; coal's EPA only approximates penetration depths into curved shapes
    # (cylinders), so inside an obstacle the two need only agree that it is a penetration.
    sep = (ref > 0) | (ours > 0)
    np.testing.assert_allclose(ours[sep], ref[sep], atol=2e-4)
    assert np.all(ours[~sep] <= 1e-4) and sep.sum() > 100


def test_robot_sphere_distances_match_coal(robot):
    rng = np.random.default_rng(1)
    prims = _random_scene(rng)
    scene = Scene.build(*prims)
    geoms = _coal_geoms(*prims)
    q = rng.uniform(np.asarray(robot.lower), np.asarray(robot.upper), (4, robot.dof))
    d = np.asarray(C.scene_distances(robot, scene, q))
    centers = np.asarray(C.sphere_centers(robot, q))
    radii = np.asarray(robot.sphere_radius)
    for b in range(len(q)):
        for s in range(robot.num_spheres):
            ref = min(_coal_distance(coal.Sphere(float(radii[s])), centers[b, s], g, T) for g, T in geoms)
            assert abs(d[b, s] - ref) < 2e-4
    # The boolean hot path agrees with the signed distances (margin 0 and 5 cm).
    for margin in (0.0, 0.05):
        hit = np.asarray(C.in_collision(robot, scene, q, margin=margin))
        self_hit = (np.asarray(C.self_distances(robot, q)) < 0).any(-1)
        np.testing.assert_array_equal(hit, (d < margin).any(-1) | self_hit)


def test_self_distances_match_coal(robot):
    rng = np.random.default_rng(2)
    q = rng.uniform(np.asarray(robot.lower), np.asarray(robot.upper), (3, robot.dof))
    d = np.asarray(C.self_distances(robot, q))
    c = np.asarray(C.sphere_centers(robot, q))
    r = np.asarray(robot.sphere_radius)
    ia, ib = robot.self_pairs
    for b in range(len(q)):
        for k in range(0, len(ia), 7):
            ref = _coal_distance(coal.Sphere(float(r[ia[k]])), c[b, ia[k]], coal.Sphere(float(r[ib[k]])),
                                 coal.Transform3s(np.eye(3), c[b, ib[k]].astype(float)))
            assert abs(d[b, k] - ref) < 1e-5


def test_batched_equals_looped(ur10):
    rng = np.random.default_rng(3)
    scene = Scene.build(*_random_scene(rng))
    q = rng.uniform(-3, 3, (64, 6))
    batched = np.asarray(C.in_collision(ur10, scene, q))
    looped = np.array([bool(C.in_collision(ur10, scene, qi[None])[0]) for qi in q])
    np.testing.assert_array_equal(batched, looped)
    paths = q.reshape(8, 8, 6)
    np.testing.assert_array_equal(np.asarray(C.in_collision(ur10, scene, paths)).ravel(), batched)


def test_padding_is_masked_and_buckets_do_not_recompile(ur10):
    q = np.asarray(ur10.q_initial)[None]
    far = Scene.build(boxes=[([5.0, 5.0, 5.0], None, [0.1, 0.1, 0.1])])
    assert not bool(C.in_collision(ur10, far, q)[0])
    C.in_collision(ur10, far, q)
    before = C.in_collision_core._cache_size()
    on_robot = Scene.build(boxes=[([5.0, 5.0, 5.0], None, [0.1] * 3), ([0.0, 0.0, 0.3], None, [0.2] * 3)])
    assert on_robot.capacity() == far.capacity()
    assert bool(C.in_collision(ur10, on_robot, q)[0])
    assert C.in_collision_core._cache_size() == before


def test_distance_is_nan_free_at_zero(ur10):
    scene = Scene.build(spheres=[([0.0, 0.0, 0.5], 0.1)], boxes=[([0.0, 0.0, 0.5], None, [0.0, 0.0, 0.0])])
    pts = jnp.asarray([[0.0, 0.0, 0.5]], jnp.float32)
    d = C.point_distances(scene, pts)
    g = jax.grad(lambda p: C.point_distances(scene, p).sum())(pts)
    assert np.isfinite(np.asarray(d)).all() and np.isfinite(np.asarray(g)).all()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"boxes": [([0, 0, np.nan], None, [1, 1, 1])]}, r"box #0 center: non-finite"),
        ({"boxes": [([0, 0, 0], None, [1, -1, 1])]}, r"box #0 half extents must be >= 0"),
        ({"spheres": [([0, 0], 0.1)]}, r"sphere #0 center: expected shape \(3,\)"),
        ({"planes": [([0, 0, 0], 0.0)]}, r"plane #0 normal is zero"),
        ({"boxes": [([0, 0, 0], np.ones((3, 3)), [1, 1, 1])]}, r"not a rotation matrix"),
    ],
)
def test_bad_scene_input_is_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Scene.build(**kwargs)


def test_sphere_centres_do_not_depend_on_the_order_of_the_spheres(ur10):
    """Spheres are computed per link in groups; a robot whose spheres are not sorted by link gets the same centres."""
    import dataclasses

    from jaxplan.collision import spheres_soa
    from jaxplan.kinematics import frames_soa

    q = jnp.asarray(np.random.default_rng(3).uniform(ur10.lower, ur10.upper, (20, ur10.dof)).T, jnp.float32)
    perm = np.random.default_rng(4).permutation(ur10.num_spheres)
    shuffled = dataclasses.replace(
        ur10, sphere_frame=tuple(ur10.sphere_frame[i] for i in perm), sphere_center=ur10.sphere_center[perm],
        sphere_pattern=tuple(ur10.sphere_pattern[i] for i in perm))
    ref = np.stack(spheres_soa(ur10, frames_soa(ur10, q)))
    got = np.stack(spheres_soa(shuffled, frames_soa(shuffled, q)))
    np.testing.assert_allclose(got, ref[:, perm], atol=1e-6)
    # and each centre is its link frame applied to its offset (the per-sphere definition)
    frames = frames_soa(ur10, q)
    k = 40
    R, p = frames[ur10.sphere_frame[k]]
    c = np.asarray(ur10.sphere_center[k])
    x = np.asarray(p[0] + R[0] * c[0] + R[1] * c[1] + R[2] * c[2])
    np.testing.assert_allclose(ref[0, k], x, atol=1e-6)
