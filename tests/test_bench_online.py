"""The online benchmark's batch targets: picks beside the clutter, as its single queries are."""

import numpy as np

from jaxplan.bench.online import clear_targets
from jaxplan.description import default_workspace
from jaxplan.scene import Scene


def test_clear_targets_keep_their_columns_clear_of_every_box():
    spec = default_workspace("ur10")
    lo, hi = np.asarray(spec.min), np.asarray(spec.max)
    mid = (lo + hi) / 2
    boxes = [(mid + [dx, dy, 0.0], None, [0.05] * 3) for dx in (-0.2, 0.2) for dy in (-0.2, 0.2)]
    scene = Scene.build(boxes=boxes)
    T = clear_targets(spec, scene, np.random.default_rng(0), 300)
    assert T.shape == (300, 4, 4)
    p = T[:, :3, 3]
    assert np.all((p >= lo - 1e-9) & (p <= hi + 1e-9))
    centres = np.array([b[0][:2] for b in boxes])
    assert np.min(np.linalg.norm(p[:, None, :2] - centres[None], axis=-1)) >= 0.3
    np.testing.assert_allclose(T[:, 2, 2], -1.0, atol=1e-9)  # gripper-down
    # Without the rule, the same box holds targets right above the clutter: the rule is what keeps them out.
    anywhere = np.random.default_rng(0).uniform(lo, hi, (300, 3))
    assert np.min(np.linalg.norm(anywhere[:, None, :2] - centres[None], axis=-1)) < 0.3
