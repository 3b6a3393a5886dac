"""The pick task's geometry: the attached object's spheres cover the object that coal checks."""

import numpy as np
import pytest

from jaxplan.task import TaskGeometry


@pytest.mark.parametrize("kw", [{}, {"grasp_depth": 0.03}, {"object_diameter": 0.2, "object_height": 0.02},
                                {"object_diameter": 0.04, "object_height": 0.3}])
def test_object_spheres_cover_the_cylinder(kw):
    """Every point of the object's cylinder (the one `jaxplan.exact.object_geometry` gives coal) lies in the union
    of the spheres, and the cover stays above the surface the object was taken from at the retract's start."""
    from jaxplan.exact import object_geometry

    g = TaskGeometry(**kw)
    S = g.object_spheres().astype(np.float64)
    cyl, T = object_geometry(g)
    r, h, zc = cyl.radius, 2 * cyl.halfLength, T[2, 3]
    rng = np.random.default_rng(1)
    n = 20000
    th, rad = rng.uniform(0, 2 * np.pi, n), r * np.sqrt(rng.uniform(0, 1, n))
    z = rng.uniform(zc - h / 2, zc + h / 2, n)
    pts = np.concatenate([np.stack([rad * np.cos(th), rad * np.sin(th), z], 1),  # inside
                          np.stack([r * np.cos(th), r * np.sin(th), z], 1),  # side wall
                          np.stack([rad * np.cos(th), rad * np.sin(th), np.full(n, zc + h / 2)], 1),  # bottom face
                          np.stack([rad * np.cos(th), rad * np.sin(th), np.full(n, zc - h / 2)], 1)])  # top face
    gap = np.min(np.linalg.norm(pts[:, None] - S[None, :, :3], axis=-1) - S[None, :, 3], axis=1)
    assert gap.max() <= 1e-6, f"{int((gap > 1e-6).sum())} points of the object outside its spheres"
    below = (S[:, 2] + S[:, 3]).max() - (zc + h / 2)  # tool z points down: the cover's lowest point past the bottom
    assert below <= 0.5 * (g.approach_gap + (g.grasp_depth or 0.0)) + 1e-9
