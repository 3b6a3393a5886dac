"""Workspace specs: lattice shapes, TOML loading, and clear errors before any work."""

import numpy as np
import pytest

from jaxplan.description import default_workspace as default_spec
from jaxplan.errors import WorkspaceError
from jaxplan.workspace import MAX_POSES, PoseGrid, Region, WorkspaceSpec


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


# -- region tables must be complete; lattices of absurd size are refused before they are built -----------------

REGION = '[[region]]\nname = "r"\n'


@pytest.mark.parametrize(
    "table, field, hint",
    [
        ('shape = "box"\nmin = [0.2, -0.8, 0.0]\n', "max", "a box region needs min and max"),
        ('max = [0.5, -0.5, 0.3]\n', "min", "a box region needs min and max; shape defaults to box"),
        ('shape = "cylinder"\nmin = [0, 0, 0]\nmax = [0, 0, 0.3]\nradius = 0.2\n', "center",
         "a cylinder region needs center, radius, and min and max for its z range"),
        ('shape = "cylinder"\ncenter = [0.5, -0.5, 0]\nradius = 0.2\n', "min", "a cylinder region needs center"),
        ('shape = "sphere"\nradius = 0.2\n', "center", "a sphere region needs center and radius"),
    ],
)
def test_region_tables_must_give_their_shapes_fields(tmp_path, table, field, hint):
    """A ``[[region]]`` table does not fall back on `Region`'s defaults (which would put it elsewhere)."""
    p = tmp_path / "w.toml"
    p.write_text('name = "w"\n' + REGION + table)
    with pytest.raises(WorkspaceError) as e:
        WorkspaceSpec.from_toml(p)
    assert str(e.value).startswith(f"workspace file '{p}': region[0].{field}: missing ({hint}")


@pytest.mark.parametrize(
    "text, message",
    [
        (REGION + 'min = [0.2, -0.8, 0.0]\nmax = [0.5, -0.5, 0.3]\nradius = 0.1\n',
         "region[0].radius = 0.1: unused (a box region uses only min and max; shape defaults to box)"),
        (REGION + 'shape = "sphere"\ncenter = [0.4, -0.6, 0.2]\nradius = 0.1\nmin = [0, 0, 0]\n',
         "region[0].min = [0, 0, 0]: unused (a sphere region uses only center and radius)"),
        ('shape = "box"\nmin = [0.2, -0.8, 0.0]\nmax = [0.5, -0.5, 0.3]\ncenter = [0.3, -0.6, 0.1]\n',
         "center = [0.3, -0.6, 0.1]: unused (a box region uses only min and max)"),
        ('min = [0.2, -0.8, 0.0]\n', "max: missing (a box region needs min and max; shape defaults to box)"),
        ('shape = "sphere"\nradius = 0.2\n', "center: missing (a sphere region needs center and radius)"),
        ('min = [0.2, -0.8, 0.0]\n' + REGION + 'min = [0.2, -0.8, 0.0]\nmax = [0.5, -0.5, 0.3]\n',
         "min = [0.2, -0.8, 0.0]: unused (the file has [[region]] tables; the top-level single-region fields apply "
         "only without them)"),
    ],
)
def test_region_fields_a_shape_does_not_use_are_refused(tmp_path, text, message):
    """A file gives its regions' fields exactly: a field the shape ignores (a box's radius: a cylinder whose shape
    was forgotten) or a single region given in part would grid another region than the user meant."""
    p = tmp_path / "w.toml"
    p.write_text('name = "w"\n' + text)
    with pytest.raises(WorkspaceError) as e:
        WorkspaceSpec.from_toml(p)
    assert str(e.value) == f"workspace file '{p}': {message}", str(e.value)


def test_single_region_defaults_and_complete_tables_still_load(tmp_path):
    p = tmp_path / "w.toml"
    p.write_text('name = "w"\n')  # no region tables: the single-region fields keep their defaults
    assert len(WorkspaceSpec.from_toml(p).positions()) > 0
    p.write_text('name = "w"\n' + REGION + 'shape = "sphere"\ncenter = [0.5, -0.5, 0.3]\nradius = 0.2\n'
                 + REGION.replace('"r"', '"c"') + 'shape = "cylinder"\ncenter = [0.5, -0.5, 0]\nradius = 0.2\n'
                 'min = [0, 0, 0]\nmax = [0, 0, 0.3]\n')
    assert [r.shape for r in WorkspaceSpec.from_toml(p).regions] == ["sphere", "cylinder"]
    for name in ("ur10", "xarm6", "fanuc_m20ia20m"):
        assert len(PoseGrid.from_spec(default_spec(name))) > 1000


def test_lattice_size_counts_what_positions_builds():
    for r in (Region("b", "box", (0.0, 0.0, 0.0), (0.14, 0.07, 0.14)),
              Region("c", "cylinder", (0, 0, 0.1), (0, 0, 0.4), (0.5, -0.5, 0), 0.2),
              Region("s", "sphere", center=(0.5, -0.5, 0.3), radius=0.21)):
        lo, hi = r.bounds()
        full = Region("full", "box", tuple(lo), tuple(hi))  # the bounding-box lattice
        assert r.lattice_size(0.07, 0.14) == len(full.positions(0.07, 0.14))


def test_millimetres_are_refused_before_the_lattice_is_built():
    """The report's region (millimetres, steps in metres) would be ~12 million poses: refused at once, naming
    the region and hinting at units."""
    with pytest.raises(WorkspaceError, match=r"region 'r': min = \(230, -870, 400\): beyond 20 m, too far for a robot "
                                             r"cell \(coordinates are in metres, not millimetres\)"):
        WorkspaceSpec(name="w", regions=(Region("r", "box", (230, -870, 400), (440, -730, 400)),))
    with pytest.raises(WorkspaceError, match=r"region 'r': radius = 300: beyond 20 m"):
        Region("r", "sphere", center=(0.4, 0.0, 0.3), radius=300)
    with pytest.raises(WorkspaceError, match=r"workspace 'w': step_xy = 70: more than 20 m \(steps are in metres"):
        WorkspaceSpec(name="w", step_xy=70)
    Region("r", "sphere", min=(999, 999, 999), max=(999, 999, 999), center=(0.4, 0.0, 0.3), radius=0.2)  # unused


def test_pose_count_limit():
    """More than `MAX_POSES` poses in one region is refused with its bounds, extent, steps and a units hint; the
    count is arithmetic, so the refusal is instant."""
    import re
    import time

    t0 = time.perf_counter()
    with pytest.raises(WorkspaceError) as e:
        WorkspaceSpec(name="w", min=(0.2, -0.8, 0.0), max=(0.5, -0.5, 0.3), step_xy=0.0001, step_z=0.14)
    assert time.perf_counter() - t0 < 1.0
    assert re.fullmatch(r"workspace 'w': region 'w' spans \[0.2, -0.8, 0\] to \[0.5, -0.5, 0.3\] \(extent \[0.3, 0.3, "
                        r"0.3\]\) with step_xy = 0.0001, step_z = 0.14 and 2 yaws: 54,036,006 poses, more than "
                        r"MAX_POSES = 2,000,000 \(coordinates and steps are in metres: .*\)", str(e.value)), e.value
    with pytest.raises(WorkspaceError, match=r"region 'far' spans .*: inf poses"):
        WorkspaceSpec(name="w", step_xy=5e-324, regions=(Region("far", "box", (0, 0, 0), (1, 1, 0)),))
    # The limit is per region and counts yaws; well above the README's dense grid (~45,000 poses).
    assert MAX_POSES >= 40 * 45_000
    box = Region("b", "box", (0.0, 0.0, 0.0), (0.99, 0.99, 0.0))  # 100 x 100 x 1 positions
    WorkspaceSpec(name="w", step_xy=0.01, yaw_samples=MAX_POSES // 10_000, regions=(box,))  # exactly the limit
    with pytest.raises(WorkspaceError, match=r"region 'b'.* and 201 yaws: 2,010,000 poses, more than MAX_POSES"):
        WorkspaceSpec(name="w", step_xy=0.01, yaw_samples=MAX_POSES // 10_000 + 1, regions=(box,))
