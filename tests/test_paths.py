"""Path sampling: the batched densification gives each path exactly the samples `densify` gives it."""

import numpy as np

from jaxplan.paths import densify, densify_batch, pad_paths, path_groups


def test_densify_batch_equals_densify_per_path_and_keeps_the_weighted_step():
    rng = np.random.default_rng(3)
    paths = [rng.normal(0, 1, (int(rng.integers(1, 7)), 6)) for _ in range(40)]
    P, L = pad_paths(paths, 6, np.float64)
    S, owner = densify_batch(P, L, 0.05)
    for c, p in enumerate(paths):
        np.testing.assert_allclose(S[owner == c], densify(p, 0.05), rtol=0, atol=1e-12)
    w = rng.uniform(0.2, 2.0, 6)
    S, owner = densify_batch(P, L, 0.05, w, 0.01)
    for c, p in enumerate(paths):
        mine = S[owner == c]
        np.testing.assert_array_equal(mine[0], p[0])
        np.testing.assert_allclose(mine[-1], p[-1], atol=1e-12)
        step = np.abs(np.diff(mine, axis=0))
        assert (step.max(initial=0) <= 0.05 + 1e-12) and ((step @ w).max(initial=0) <= 0.01 + 1e-12)


def test_path_groups_cover_the_batch_in_even_consecutive_groups():
    rng = np.random.default_rng(4)
    paths = [rng.normal(0, 1, (int(rng.integers(1, 7)), 6)) for _ in range(300)]
    P, L = pad_paths(paths, 6, np.float64)
    counts = np.bincount(densify_batch(P, L, 0.05)[1], minlength=len(paths))
    groups = path_groups(P, L, 0.05, budget=2000)
    assert groups[0].start == 0 and groups[-1].stop == len(paths)
    assert all(a.stop == b.start for a, b in zip(groups[:-1], groups[1:]))
    sizes = np.array([counts[g].sum() for g in groups])
    assert len(groups) == -(-counts.sum() // 2000) and sizes.max() <= 2000 + counts.max()
    assert sizes.min() >= counts.sum() / len(groups) - counts.max()
    assert path_groups(P, L, 0.05, budget=10**9) == [slice(0, len(paths))]


def test_densify_groups_equal_path_groups_densified_one_by_one():
    """`densify_groups` counts the segments once; its groups and samples are `path_groups` + `densify_batch`."""
    from jaxplan.paths import densify_groups

    rng = np.random.default_rng(6)
    paths = [rng.normal(0, 1, (int(rng.integers(1, 7)), 6)) for _ in range(120)]
    P, L = pad_paths(paths, 6, np.float64)
    w = rng.uniform(0.1, 1.0, 6)
    got = list(densify_groups(P, L, 0.05, w, 0.02, budget=1500))
    assert [g for g, _, _ in got] == path_groups(P, L, 0.05, w, 0.02, budget=1500) and len(got) > 2
    for g, samples, owner in got:
        want, want_owner = densify_batch(P[g], L[g], 0.05, w, 0.02)
        np.testing.assert_array_equal(samples, want)
        np.testing.assert_array_equal(owner, want_owner)


def test_grouped_checks_equal_one_group(ur10, monkeypatch):
    """paths_valid, swept_aabbs and path_tilt_deg stream large batches in groups: the same answers as in one."""
    import jaxplan
    import jaxplan.paths as jp
    from jaxplan.planning.checker import path_tilt_deg, paths_valid, swept_aabbs

    rng = np.random.default_rng(5)
    q0 = np.asarray(ur10.q_initial)
    paths = [q0 + np.cumsum(rng.normal(0, 0.15, (int(rng.integers(2, 6)), 6)), 0) for _ in range(60)]
    P, L = pad_paths(paths, 6)
    scene = jaxplan.Scene.build(boxes=[((0.0, -0.8, 0.6), None, (0.3, 0.3, 0.3))])
    check = jaxplan.CheckParams(scene_only=True)  # random paths tilt the tool: compare the scene check
    one = (paths_valid(ur10, scene, P, L, check), swept_aabbs(ur10, P, L), path_tilt_deg(ur10, P, L))
    monkeypatch.setattr(jp, "GROUP_SAMPLES", 700)
    assert len(jp.path_groups(P, L, np.radians(1.0))) > 3
    many = (paths_valid(ur10, scene, P, L, check), swept_aabbs(ur10, P, L), path_tilt_deg(ur10, P, L))
    assert 0 < one[0].sum() < len(P), one[0].sum()  # some of both
    np.testing.assert_array_equal(one[0], many[0])
    np.testing.assert_array_equal(one[1], many[1])
    np.testing.assert_array_equal(one[2], many[2])


def test_path_durations_of_a_densely_sampled_line_equal_the_line_duration():
    """A straight motion sampled in 100 pieces is timed like the one edge (`line_durations`), whether it reaches
    full speed (trapezoid) or not (triangle): dense stored motions (non-linear charts) are not overestimated."""
    from jaxplan.paths import line_durations, path_durations

    vmax, amax = np.array([2.0, 3.0]), np.array([1.4, 1.4])
    for delta in (np.array([0.2, -0.1]), np.array([4.0, 2.5])):  # triangle, trapezoid
        P = np.linspace(np.zeros(2), delta, 101)[None]
        want = line_durations(delta, vmax, amax)
        np.testing.assert_allclose(path_durations(P, np.array([101]), vmax, amax), want, rtol=1e-9)
        np.testing.assert_allclose(path_durations(P[:, [0, -1]], np.array([2]), vmax, amax), want, rtol=1e-9)
    # a right-angle corner is a stop: two runs (timed exactly where both runs have the same limits and lengths)
    P, v2 = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]]), np.array([2.0, 2.0])
    two = 2 * line_durations(np.array([1.0, 0.0]), v2, amax)
    np.testing.assert_allclose(path_durations(P, np.array([3]), v2, amax), two, rtol=1e-9)


def test_polyline_durations_equal_path_durations_of_the_padded_paths():
    """The unpadded timing of a list of polylines gives what `path_durations` gives them padded: random walks,
    straight lines, repeated waypoints (zero edges), one-waypoint paths, and corners at a path's first edge
    (the previous path's last edge is not its neighbour)."""
    from jaxplan.paths import line_durations, pad_paths, path_corners, path_durations, polyline_durations

    rng = np.random.default_rng(2)
    vmax, amax = rng.uniform(1, 3, 6), rng.uniform(2, 8, 6)
    for _ in range(50):
        paths = []
        for _ in range(int(rng.integers(1, 20))):
            n = int(rng.integers(1, 40))
            p = np.cumsum(rng.normal(0, 0.1, (n, 6)), 0) if rng.random() < 0.6 else np.linspace(
                rng.normal(size=6), rng.normal(size=6), n)
            if rng.random() < 0.3:
                p[rng.random(n) < 0.3] = p[0]
            paths.append(p)
        P, L = pad_paths(paths, 6, np.float64)
        want = path_durations(P, L, vmax, amax)
        np.testing.assert_allclose(polyline_durations(paths, vmax, amax), want, rtol=1e-12, atol=0)
        assert np.all((want == 0) == (L <= 1) | np.all(P == P[:, :1], axis=(1, 2)))
    # two straight paths meeting at a right angle: each is one run (no corner across the boundary)
    a, b = np.array([[0.0, 0.0], [1.0, 0.0]]), np.array([[5.0, 5.0], [5.0, 6.0]])
    v2, a2 = np.array([2.0, 2.0]), np.array([1.4, 1.4])
    P, L = pad_paths([a, b], 2, np.float64)
    assert path_corners(P, L).tolist() == [0, 0]
    lines = line_durations(np.array([a[1] - a[0], b[1] - b[0]]), v2, a2)
    np.testing.assert_allclose(path_durations(P, L, v2, a2), lines, rtol=1e-12)
    np.testing.assert_allclose(polyline_durations([a, b], v2, a2), lines, rtol=1e-12)
    np.testing.assert_allclose(path_durations(P.reshape(1, 4, 2), np.array([4]), v2, a2)[0],
                               polyline_durations([P.reshape(4, 2)], v2, a2)[0], rtol=1e-12)
    assert polyline_durations([], v2, a2).shape == (0,)


def test_a_repeated_waypoint_does_not_hide_a_corner():
    """A corner whose waypoint is repeated (a join of two pieces, a stored motion's padding) is still a corner to
    `path_corners`, `polyline_corners` and the duration estimate, as it is a stop to the time parameterization
    (which drops repeated waypoints first); random polylines agree padded and unpadded."""
    from jaxplan.paths import line_durations, pad_paths, path_corners, path_durations, polyline_corners
    from jaxplan.timing import parameterize

    v2, a2 = np.array([2.0, 2.0]), np.array([1.4, 1.4])
    plain = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    twice = plain[[0, 1, 1, 2]]
    P, L = pad_paths([plain, twice], 2, np.float64)
    assert path_corners(P, L).tolist() == [1, 1]
    assert polyline_corners([plain, twice]).tolist() == [1, 1]
    one = line_durations(np.array([1.0, 0.0]), v2, a2)
    np.testing.assert_allclose(path_durations(P, L, v2, a2), [2 * one, 2 * one], rtol=1e-12)
    traj = parameterize(twice, v2, a2, ("a", "b"))
    stops = np.flatnonzero(np.abs(traj.velocities).max(1) < 1e-9)
    assert len(stops) == 3  # start, the corner, the end
    rng = np.random.default_rng(5)
    for _ in range(30):
        paths = [np.cumsum(rng.normal(0, 0.1, (int(rng.integers(1, 30)), 6)), 0) for _ in range(int(rng.integers(1, 9)))]
        for p in paths:
            p[rng.random(len(p)) < 0.3] = p[0]
        P, L = pad_paths(paths, 6, np.float64)
        assert np.array_equal(polyline_corners(paths), path_corners(P, L))
    assert polyline_corners([]).shape == (0,)


def test_path_order_sorts_densify_output_as_a_stable_sort_would():
    from jaxplan.paths import densify_batch, path_order, sample_positions

    rng = np.random.default_rng(3)
    P = rng.uniform(-1, 1, (7, 5, 3))
    L = np.array([1, 2, 5, 3, 1, 4, 5])
    _, owner = densify_batch(P, L, 0.05)

    def reference(o, count):
        pos, n = sample_positions(o, count)
        order = np.lexsort((pos, o))
        return order, pos[order], n

    for o in (owner, owner[rng.permutation(len(owner))]):  # densify's layout (no sort), and any other order
        got, want = path_order(o, 7), reference(o, 7)
        for a, b in zip(got, want):
            np.testing.assert_array_equal(a, b)
    assert np.array_equal(np.sort(path_order(owner, 7)[0]), np.arange(len(owner)))
