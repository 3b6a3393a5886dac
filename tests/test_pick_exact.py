"""jaxplan.pick.exact: the mesh-exact fallback's scene cut to the arm's reach."""

import numpy as np
import pytest

import jaxplan
from jaxplan.pick.exact import reachable_part
from jaxplan.scene import primitive_lists


def _scene(rng, base) -> jaxplan.Scene:
    """Every primitive kind, in and far beyond the arm's reach, capsules long enough that only an end cap or only
    the middle comes near; and a point cloud's worth of spheres."""
    c = lambda: np.append(base + rng.uniform(-3.0, 3.0, 2), rng.uniform(0.0, 1.5))  # noqa: E731
    return jaxplan.Scene.build(
        planes=[([0.0, 0.0, 1.0], -0.05)],
        boxes=[(c(), None, rng.uniform(0.03, 0.6, 3)) for _ in range(40)],
        spheres=[(c(), rng.uniform(0.01, 0.3)) for _ in range(900)],
        capsules=[(p, p + rng.uniform(-2.5, 2.5, 3), rng.uniform(0.02, 0.2)) for p in (c() for _ in range(30))],
        cylinders=[(p, p + rng.uniform(-2.5, 2.5, 3), rng.uniform(0.02, 0.2)) for p in (c() for _ in range(30))],
    )


def _reference(base, scene, reach):
    """The cut written primitive by primitive (a capsule also kept when an end cap comes near: implied by its
    middle's bound)."""
    d = lambda p, ext: np.linalg.norm(np.asarray(p, np.float64)[:2] - base) - ext <= reach  # noqa: E731
    mid = lambda a, b, r: d((np.asarray(a) + b) / 2, r + np.linalg.norm(np.subtract(b, a)) / 2)  # noqa: E731
    planes, boxes, spheres, caps, cyls = primitive_lists(scene)
    return (len(planes), [b for b in boxes if d(b[0], np.linalg.norm(b[2]))], [s for s in spheres if d(s[0], s[1])],
            [k for k in caps if d(k[0], k[2]) or d(k[1], k[2]) or mid(*k)], [k for k in cyls if mid(*k)])


def test_reachable_part_keeps_exactly_what_comes_within_reach(ur10):
    base = np.asarray(ur10.T_frame_link, np.float64)[0][:2, 3]
    rng = np.random.default_rng(3)
    for reach in (0.8, 1.6):
        scene = _scene(rng, base)
        planes, *kinds = _reference(base, scene, reach)
        got = primitive_lists(reachable_part(ur10, scene, reach))
        assert len(got[0]) == planes
        for want, have, every in zip(kinds, got[1:], primitive_lists(scene)[1:]):
            assert 0 < len(want) < len(every) and len(have) == len(want)  # some kept, some cut, of every kind
            for a, b in zip(want, have):
                for x, y in zip(a, b):
                    np.testing.assert_allclose(x, y, atol=1e-6)


def test_primitive_lists_round_trip(ur10):
    scene = _scene(np.random.default_rng(4), np.zeros(2))
    lists = primitive_lists(scene)
    again = jaxplan.Scene.build(*lists)
    assert again.counts() == scene.counts() == {"plane": 1, "box": 40, "sphere": 900, "capsule": 30, "cylinder": 30}
    for a, b in zip(lists, primitive_lists(again)):
        flat = lambda items: np.array([np.concatenate([np.ravel(x) for x in it]) for it in items])  # noqa: E731
        np.testing.assert_array_equal(flat(a), flat(b))


@pytest.mark.parametrize("name", ["ur10", "fanuc_m20ia20m"])
def test_exact_fallback_asks_coal_about_self_pairs_only_where_the_spheres_overlap(name):
    """`ExactFallback.valid`'s self-collision test: the spheres (one batched call) and coal's mesh pairs only where
    they overlap. What it accepts is clear on the meshes (coal, every pair, no margin), and it accepts every state
    whose meshes clear the scene and each other by the margin (coal alone, as before the split)."""
    from jaxplan.exact import ExactChecker
    from jaxplan.pick.exact import ExactFallback
    from jaxplan.planning.chart import chart_for
    from jaxplan.planning.checker import self_clear
    from jaxplan.planning.params import CheckParams

    robot = jaxplan.load_robot(name)
    check = CheckParams(tilt_tol_deg=180.0)  # any orientation: random states, many folded onto themselves
    fb = ExactFallback(robot, chart_for(robot, robot.q_initial), check, None)
    ex = ExactChecker(robot)
    rng = np.random.default_rng(11)
    lo, hi = np.asarray(robot.restrict_lower), np.asarray(robot.restrict_upper)
    q = rng.uniform(lo, hi, (400, robot.dof))
    base = np.asarray(robot.T_frame_link, np.float64)[0][:3, 3]
    scene = jaxplan.Scene.build(boxes=[(base + [0.7, 0.3, 0.4], None, [0.15, 0.15, 0.15])])
    asked = []
    real = fb.exact.collides_with

    def spy(qq, obstacles, margin=0.0, attached=None, self_collision=True, broadphase=True):
        # the states whose self pairs coal is asked about: those the mask names, unless the scene already hit them
        mask = np.broadcast_to(np.asarray(self_collision, bool), (len(qq),))
        hit = real(qq, obstacles, margin, attached, False, broadphase)
        asked.append(np.array(qq)[mask & ~hit])
        return real(qq, obstacles, margin, attached, self_collision, broadphase)

    fb.exact.collides_with = spy
    ok = fb.valid(q, scene)
    limits = np.all((q >= lo - 1e-6) & (q <= hi + 1e-6), 1)
    A = np.asarray(robot.coupled_A, np.float64)
    if len(A):
        s = q @ A.T
        limits &= np.all((s >= np.asarray(robot.coupled_lower)) & (s <= np.asarray(robot.coupled_upper)), 1)
    sound = ~ex.collides(q, scene, 0.0)  # every pair, no margin
    strict = ~ex.collides(q, scene, fb.margin)  # scene and self by the margin: the old test
    assert not (ok & ~sound).any()
    np.testing.assert_array_equal(ok & limits, ok)
    assert (ok | ~(strict & limits)).all()
    spheres_apart = self_clear(robot, q)
    overlapping = limits & ~spheres_apart & ~ex.collides(q, scene, fb.margin, self_collision=False)
    assert overlapping.sum() > 10 and (limits & spheres_apart).sum() > 10  # both branches occur
    Q = np.concatenate(asked) if asked else np.zeros((0, robot.dof))
    assert len(Q) == overlapping.sum()  # coal's self pairs asked about exactly the states whose spheres overlap
    assert not self_clear(robot, Q).any()


def test_exact_fallback_verdicts_are_the_same_with_the_sphere_check_vouching(ur10):
    """``vouch`` (the planner's own sphere check) only saves coal calls: the verdicts of states in clutter (some clear
    by the spheres, some only on the meshes, some colliding) are those of coal alone, and coal is asked only about
    the states the spheres do not pass."""
    from jaxplan.pick.exact import VOUCH_MIN, ExactFallback
    from jaxplan.planning.chart import chart_for
    from jaxplan.planning.checker import states_valid
    from jaxplan.planning.params import CheckParams

    check = CheckParams(tilt_tol_deg=180.0)
    spheres = lambda q, scene, attached: states_valid(ur10, scene, q, check)  # noqa: E731
    with_vouch = ExactFallback(ur10, chart_for(ur10, ur10.q_initial), check, None, vouch=spheres)
    alone = ExactFallback(ur10, chart_for(ur10, ur10.q_initial), check, None)
    rng = np.random.default_rng(2)
    q0 = np.asarray(ur10.q_initial, np.float64)
    q = q0 + rng.uniform(-0.8, 0.8, (300, ur10.dof)) * [1, 0.5, 0.5, 0.5, 0.5, 1]
    q = np.clip(q, np.asarray(ur10.restrict_lower), np.asarray(ur10.restrict_upper))
    tcp = np.asarray(jaxplan.tool_pose(ur10, q0[None]))[0, :3, 3]
    box = np.random.default_rng(0)
    scene = jaxplan.Scene.build(boxes=[(tcp + box.uniform(-0.5, 0.5, 3), None, box.uniform(0.02, 0.06, 3))
                                       for _ in range(3)])
    asked = []
    real = with_vouch.exact.collides_with

    def spy(qq, *a, **k):
        asked.append(len(qq))
        return real(qq, *a, **k)

    with_vouch.exact.collides_with = spy
    got, want = with_vouch.valid(q, scene), alone.valid(q, scene)
    np.testing.assert_array_equal(got, want)
    by_spheres = states_valid(ur10, scene, q, check)
    assert len(q) >= VOUCH_MIN and 10 < by_spheres.sum() < len(q) - 10  # some vouched, some not
    assert (want & ~by_spheres).any() and (~want).any()  # clear on the meshes only, and colliding, both occur
    assert asked and asked[0] == int((~by_spheres).sum())  # coal's scene pairs: only the states not vouched
    assert with_vouch.valid(q[:VOUCH_MIN - 1], scene).tolist() == want[:VOUCH_MIN - 1].tolist()  # below: coal only
