"""Workspace specs: lattice shapes, TOML loading, and clear errors before any work."""

import numpy as np
import pytest

from jaxplan.description import default_workspace as default_spec
from jaxplan.workspace import PoseGrid, WorkspaceSpec


def test_box_lattice_and_yaws():
    s = WorkspaceSpec(name="t", min=(0.0, 0.0, 0.0), max=(0.14, 0.07, 0.14), step_xy=0.07, step_z=0.14, yaw_samples=2)
    P = s.positions()
    assert len(P) == 3 * 2 * 2
    g = PoseGrid.from_spec(s)
    assert len(g) == 24
    np.testing.assert_allclose(sorted(set(np.round(g.yaws, 6))), [0.0, np.round(np.pi / 2, 6)])
    # gripper down: tool z = world -z
    np.testing.assert_allclose(g.poses[:, :3, 2], np.tile([0, 0, -1.0], (24, 1)), atol=1e-12)


def test_cylinder_and_sphere_shapes():
    c = WorkspaceSpec(name="c", shape="cylinder", center=(0.5, -0.5, 0), radius=0.2, min=(0, 0, 0.0), max=(0, 0, 0.3))
    P = c.positions()
    assert len(P) and np.all(np.hypot(P[:, 0] - 0.5, P[:, 1] + 0.5) <= 0.2 + 1e-9)
    s = WorkspaceSpec(name="s", shape="sphere", center=(0.5, -0.5, 0.3), radius=0.2)
    P = s.positions()
    assert len(P) and np.all(np.linalg.norm(P - [0.5, -0.5, 0.3], axis=1) <= 0.2 + 1e-9)


def test_default_specs_load():
    s = default_spec("ur10")
    assert s.name == "ur10_default" and len(PoseGrid.from_spec(s)) >= 2600


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"min": (0.5, 0, 0), "max": (0.2, 1, 1)}, r"min x = 0.5 > max x = 0.2"),
        ({"step_xy": 0.0}, r"step_xy must be > 0, got 0.0"),
        ({"step_z": -1.0}, r"step_z must be > 0"),
        ({"yaw_samples": 0}, r"yaw_samples must be an integer >= 1"),
        ({"shape": "cone"}, r"unknown shape 'cone'"),
        ({"shape": "sphere", "radius": 0.0}, r"needs radius > 0"),
        ({"min": (0, float("nan"), 0)}, r"min must be 3 finite numbers"),
    ],
)
def test_bad_specs_are_named(kwargs, message):
    with pytest.raises(ValueError, match=message):
        WorkspaceSpec(name="bad", **kwargs)


def test_toml_errors(tmp_path):
    p = tmp_path / "w.toml"
    p.write_text('name = "w"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nstep = 0.1\n')
    with pytest.raises(ValueError, match=r"unknown keys \['step'\]"):
        WorkspaceSpec.from_toml(p)
    p.write_text('name = "w"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nstep_xy = 0.1\n')
    assert WorkspaceSpec.from_toml(p).step_xy == 0.1
    with pytest.raises(ValueError, match=r"workspace file not found"):
        WorkspaceSpec.from_toml(tmp_path / "missing.toml")
