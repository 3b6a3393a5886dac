"""The batched state checker: the near check's capacity tiers agree with the whole-scene check."""

import jax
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

    def spy(core):  # the one-group program and the grouped one
        def run(*args, capacity):
            out = core(*args, capacity=capacity)
            if not isinstance(out[1], jax.core.Tracer):  # (the grouped program traces the one-group one)
                used.append((capacity, bool(np.any(out[1]))))
            return out
        return run

    np.testing.assert_array_equal(checker.states_valid(ur10, scene, q, params, near=LARGE), whole)
    for name in ("_near_valid_core", "_near_groups_core"):
        monkeypatch.setattr(checker, name, spy(getattr(checker, name)))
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


def _random_paths(robot, rng, C, T, spread):
    """``C`` random joint paths of up to ``T`` waypoints around the initial configuration, inside the limits."""
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    P = np.asarray(robot.q_initial) + rng.uniform(-1, 1, (C, T, robot.dof)) * rng.uniform(0, spread, (C, 1, 1))
    return np.clip(P, lo, hi).astype(np.float32), rng.integers(1, T + 1, C)


@pytest.mark.parametrize("name,C,stride,wave", [("ur10", 40, 8, 1024), ("fanuc_m20ia20m", 40, 8, 1024),
                                                ("ur10", 400, 8, 1024), ("fanuc_m20ia20m", 40, 32, 16)])
def test_coarse_to_fine_path_check_equals_checking_every_sample(name, C, stride, wave, monkeypatch):
    """`paths_valid` (coarse samples with swept clearance, then finer where they fail, the finest in two waves when
    many) gives exactly the answer of checking every dense sample: random paths through random boxes, with and
    without virtual boxes, a held object, the near check; 40 paths with one stride of 8 samples, 400 with the
    large-check strides, and 40 with a stride of 32 (obstacles between an interval's ends) and the last level in
    waves from 16 samples on."""
    import jaxplan
    from jaxplan.paths import densify_batch

    monkeypatch.setattr(checker, "COARSE_STRIDES_SMALL", (stride,))
    monkeypatch.setattr(checker, "FINE_WAVE", wave)

    robot = jaxplan.load_robot(name)
    rng = np.random.default_rng(3)
    mixed = 0
    for trial in range(6):
        P, L = _random_paths(robot, rng, C, 6, 1.2)
        boxes = [(rng.uniform([-1.2, -1.2, 0.0], [1.2, 1.2, 1.5]), None, rng.uniform(0.02, 0.2, 3))
                 for _ in range(int(rng.integers(1, 10)))]
        scene = Scene.build(boxes=boxes, spheres=[(rng.uniform(-1, 1, 3), 0.05) for _ in range(3)])
        params = CheckParams(tilt_tol_deg=(180.0, 60.0)[trial % 2], restricted=False)
        vb = np.repeat(np.array([[[-0.4, -0.4, 0.0, 0.4, 0.4, 0.4]]], np.float32), C, 0) if trial % 2 else None
        att = np.array([[0.0, 0.0, 0.1, 0.06]], np.float32) if trial % 3 == 0 else None
        near = (SMALL, LARGE) if trial % 2 else None
        samples, owner = densify_batch(P, L, *checker.sampling(robot, params))
        per = None if vb is None else vb[owner]
        each = checker.states_valid(robot, scene, samples, params, per, att, per, near=near)
        want = np.bincount(owner, weights=~each, minlength=C) == 0
        got = checker.paths_valid(robot, scene, P, L, params, vb, att, vb, near=near)
        np.testing.assert_array_equal(got, want)
        mixed += 0 < want.sum() < C
    assert mixed >= 3  # enough trials with both answers for the comparison to mean something


def test_fine_waves_find_an_obstacle_between_valid_interval_ends(ur10, monkeypatch):
    """The last level's second wave: a small box that only samples inside a failed interval reach (its ends clear)
    makes the path invalid, also when the last level runs in waves (`FINE_WAVE`)."""
    from jaxplan.collision import spheres_soa
    from jaxplan.kinematics import frames_soa
    from jaxplan.paths import densify_batch

    monkeypatch.setattr(checker, "COARSE_STRIDES_SMALL", (64,))
    monkeypatch.setattr(checker, "FINE_WAVE", 16)
    q0 = np.array([0.0, 0.0, 0.0, 0.0, np.pi / 2, 0.0], np.float32)  # stretched out
    q1 = q0.copy()
    q1[0] += 0.6  # the base turns: the tool sweeps a long arc
    P, L = np.stack([q0, q1])[None], np.array([2])
    params = CheckParams(tilt_tol_deg=180.0, restricted=False)
    samples, _ = densify_batch(P, L, *checker.sampling(ur10, params))
    xyz = np.stack([np.asarray(c)[:, 0] for c in spheres_soa(ur10, frames_soa(ur10, samples[24:25].T))], 1)
    centre = xyz[np.argmax(np.linalg.norm(xyz[:, :2], axis=1))]  # the sphere farthest from the base axis
    scene = Scene.build(boxes=[(centre, None, [0.005, 0.005, 0.005])])
    each = checker.states_valid(ur10, scene, samples, params)
    assert len(samples) > 70 and each[0] and each[64] and each[-1] and not each[24]  # between the ends only
    assert not checker.paths_valid(ur10, scene, P, L, params)[0]
    assert checker.paths_valid(ur10, Scene.build(), P, L, params)[0]


def test_ranked_check_decides_each_pick_up_to_its_best_valid_option():
    """`paths_valid` with ``ranked`` (options of picks, best first; an option may have two paths): every path it
    decides gets the plain check's verdict, every option up to a pick's best valid one is decided, and options
    ranked below a clear one are left undecided (checked no further)."""
    import jaxplan

    robot = jaxplan.load_robot("ur10")
    rng = np.random.default_rng(8)
    skipped = 0
    for trial in range(6):
        P, L = _random_paths(robot, rng, 48, 5, (0.2, 0.6)[trial % 2])
        boxes = [(rng.uniform([-1.2, -1.2, 0.0], [1.2, 1.2, 1.5]), None, rng.uniform(0.02, 0.2, 3))
                 for _ in range(int(rng.integers(1, 8)))]
        scene = Scene.build(boxes=boxes)
        params = CheckParams(tilt_tol_deg=60.0, restricted=False)
        near = (SMALL, LARGE) if trial % 2 else None
        pick = np.repeat(np.arange(8), 6)  # 8 picks of 4 options: two of one path, two of two paths
        rank = np.tile([0, 1, 1, 2, 3, 3], 8)
        want = checker.paths_valid(robot, scene, P, L, params, near=near)
        ok, decided = checker.ranked_paths_valid(robot, scene, P, L, (pick, rank), params, near=near)
        np.testing.assert_array_equal(ok[decided], want[decided])
        for i in range(8):
            m = pick == i
            valid_opts = [r for r in range(4) if want[m][rank[m] == r].all()]
            upto = valid_opts[0] if valid_opts else 3
            assert decided[m][rank[m] <= upto].all()
        skipped += int((~decided).sum())
    assert skipped > 0  # the ranking saved work in some trials
