"""Path sampling: the batched densification gives each path exactly the samples `densify` gives it."""

import numpy as np

from jaxplan.paths import densify, densify_batch, pad_paths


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
