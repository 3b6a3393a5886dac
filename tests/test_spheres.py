"""The collision spheres of every robot in robots/ and every end effector in robots/end_effectors/: the stated
coverage bound holds on fresh surface samples, the metric code sees gaps, reports match the sphere files,
and the geometry the proof rests on (the l/sqrt(3) lemma, exact mesh distances) is right."""

from __future__ import annotations

import importlib
import json
import math
import sys
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import trimesh

import jaxplan
from conftest import copy_robot
from jaxplan.description import available_robots, robots_dir

ROBOTS_DIR = robots_dir()

ROOT = Path(__file__).resolve().parent.parent
EFFECTORS = sorted(p.parent.name for p in (ROBOTS_DIR / "end_effectors").glob("*/end_effector.toml"))
PARTS = available_robots() + EFFECTORS
BUDGET = 64


def _geometry():
    """scripts/sphere_geometry.py (the fitter's mesh and sphere-file helpers)."""
    scripts = str(ROOT / "scripts")
    if scripts not in sys.path:
        sys.path.insert(0, scripts)
    return importlib.import_module("sphere_geometry")


@pytest.fixture(scope="module")
def geom():
    return _geometry()


@lru_cache(None)
def _part(name):
    g = _geometry()
    part = g.load_part(name)
    spheres, bound = g.read_spheres(part.spheres_path)
    return part, spheres, bound


def _excess(p, c, r):
    return (np.linalg.norm(p[:, None] - c[None], axis=2) - r[None]).min(1)


@pytest.mark.parametrize("name", PARTS)
def test_fresh_surface_samples_within_stated_bound(geom, name):
    """trimesh's own sampler (not the fit's), a seed the fit never used, plus every vertex and edge midpoint."""
    part, spheres, bound = _part(name)
    assert bound is not None, "the sphere file states coverage_bound_m"
    assert set(spheres) == set(part.meshes), "every link with a mesh, and only those, has spheres"
    for i, (link, mesh) in enumerate(part.meshes.items()):
        pts, _ = trimesh.sample.sample_surface(mesh, 4000, seed=2718 + i)
        e = mesh.vertices[mesh.edges_unique]
        pts = np.concatenate([pts, mesh.vertices, e.mean(1)])
        ex = _excess(pts, *spheres[link])
        assert ex.max() <= bound + 1e-9, f"{name}/{link}: a surface point {ex.max() * 1e3:.2f} mm outside the spheres"


@pytest.mark.parametrize("name", EFFECTORS + ["ur10"])
def test_certificate_of_a_small_part(geom, name):
    """The proof itself on the smallest mesh: the split vertices are covered deeply enough at the fit's edge."""
    part, spheres, bound = _part(name)
    rep = json.loads((part.directory / "spheres_report.json").read_text())
    link = min(part.meshes, key=lambda k: part.meshes[k].area)
    pts = geom.certificate_points(part.meshes[link], rep["edge_m"])
    depth = -geom.union_excess(pts, *spheres[link])
    assert depth.min() >= geom.COVER_FACTOR * rep["edge_m"] - bound - 1e-12


def test_metrics_catch_a_gap(geom):
    """Drop the sphere that covers the most of the forearm: coverage < 1 and the max gap exceeds the bound."""
    part, spheres, bound = _part("ur10")
    mesh = part.meshes["forearm_link"]
    c, r = spheres["forearm_link"]
    full = geom.link_metrics(mesh, c, r, 3000, seed=5)
    assert full["coverage"] == 1.0 and full["max_gap_mm"] == 0.0 and full["p95_gap_mm"] == 0.0
    k = int(np.argmax(r))
    m = geom.link_metrics(mesh, np.delete(c, k, 0), np.delete(r, k), 3000, seed=5)
    assert m["coverage"] < 1.0 and m["max_gap_mm"] > bound * 1e3 + 1.0 and 0 < m["p95_gap_mm"] <= m["max_gap_mm"]
    assert m["spheres"] == len(r) - 1 and m["p95_protrusion_mm"] >= 0.0


@pytest.mark.parametrize("name", PARTS)
def test_report_matches_sphere_file(name):
    part, spheres, bound = _part(name)
    rep = json.loads((part.directory / "spheres_report.json").read_text())
    assert rep["name"] == part.name and rep["coverage_bound_m"] == bound and rep["bound_holds"]
    assert set(rep["links"]) == set(spheres)
    for link, (c, r) in spheres.items():
        m = rep["links"][link]
        assert m["spheres"] == len(r)
        assert m["coverage"] == 1.0 if bound == 0.0 else m["max_gap_mm"] <= bound * 1e3
        assert m["certified_bound_mm"] <= bound * 1e3 + 1e-9
    assert rep["spheres"] == sum(len(r) for _, r in spheres.values())
    assert rep["margin_min_m"] == pytest.approx(bound + 0.005)


@pytest.mark.parametrize("name", available_robots())
def test_budget_includes_end_effector(name):
    part, spheres, _ = _part(name)
    n = sum(len(r) for _, r in spheres.values())
    ee = part.settings.get("end_effector")
    if ee is not None:
        _, ee_spheres, _ = _part(str((part.directory / ee).resolve()))
        n += sum(len(r) for _, r in ee_spheres.values())
    assert n <= part.settings.get("total", BUDGET) <= BUDGET


@pytest.mark.parametrize("name", available_robots())
def test_robot_exposes_bound_and_margin(name):
    robot = jaxplan.load_robot(name)
    _, spheres, bound = _part(name)
    assert float(robot.sphere_bound) == pytest.approx(bound)
    assert float(robot.margin) >= bound + 0.005 - 1e-9  # the check margin exceeds the stated bound
    bare = jaxplan.load_robot(name, end_effector=False)
    assert bare.num_spheres == sum(len(r) for _, r in spheres.values())
    assert robot.num_spheres <= BUDGET


@pytest.mark.parametrize("value, ok", [("0.002", True), ("-0.001", False), ('"1 mm"', False), ("nan", False)])
def test_loader_checks_coverage_bound(tmp_path, value, ok):
    d = copy_robot(tmp_path, "ur10")
    text = (d / "spheres.toml").read_text()
    lines = [ln for ln in text.splitlines() if not ln.startswith("coverage_bound_m")]
    (d / "spheres.toml").write_text(f"coverage_bound_m = {value}\n" + "\n".join(lines) + "\n")
    if ok:
        assert float(jaxplan.load_robot(d).sphere_bound) == pytest.approx(float(value))
    else:
        with pytest.raises(jaxplan.RobotDescriptionError, match=r"coverage_bound_m = .*: must be a number >= 0"):
            jaxplan.load_robot(d)


def test_cover_factor_lemma(geom):
    """max over a triangle of the distance to its nearest vertex <= longest edge / sqrt(3) (random and
    extreme triangles: equilateral, right, obtuse slivers)."""
    rng = np.random.default_rng(0)
    T = np.concatenate([rng.normal(size=(500, 3, 3)),
                        np.array([[[0, 0, 0], [1, 0, 0], [0.5, math.sqrt(3) / 2, 0]],
                                  [[0, 0, 0], [1, 0, 0], [0, 1, 0]],
                                  [[0, 0, 0], [1, 0, 0], [0.5, 0.01, 0]]], float)])
    u = rng.random((len(T), 2000, 2))
    flip = u.sum(2) > 1
    u[flip] = 1 - u[flip]
    X = T[:, None, 0] + u[..., :1] * (T[:, None, 1] - T[:, None, 0]) + u[..., 1:] * (T[:, None, 2] - T[:, None, 0])
    far = np.linalg.norm(X[:, :, None] - T[:, None], axis=3).min(2).max(1)
    longest = np.max([np.linalg.norm(T[:, i] - T[:, (i + 1) % 3], axis=1) for i in range(3)], axis=0)
    assert np.all(far <= geom.COVER_FACTOR * longest + 1e-12)
    assert far[-3] / longest[-3] == pytest.approx(geom.COVER_FACTOR, abs=0.02)  # equilateral: tight
    sub = geom.subdivide(T[:50], 0.3)
    e = np.linalg.norm(sub - np.roll(sub, 1, axis=1), axis=2)
    assert e.max() <= 0.3 and np.isclose(_area(sub).sum(), _area(T[:50]).sum())


def _area(t):
    return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)


def test_mesh_query_exact_on_a_box(geom):
    box = trimesh.creation.box([0.2, 0.1, 0.3])
    rng = np.random.default_rng(1)
    P = rng.uniform(-0.3, 0.3, (3000, 3))
    q = np.abs(P) - [0.1, 0.05, 0.15]
    exact = np.linalg.norm(np.maximum(q, 0), axis=1) + np.minimum(q.max(1), 0)
    np.testing.assert_allclose(geom.MeshQuery(box).signed(P), exact, atol=1e-12)


def test_union_surface_samples_lie_on_the_boundary(geom):
    c = np.array([[0.0, 0, 0], [0.05, 0, 0], [0, 0.3, 0]])
    r = np.array([0.04, 0.03, 0.01])
    x = geom.sample_union_surface(c, r, 5000, np.random.default_rng(2))
    ex = np.linalg.norm(x[:, None] - c[None], axis=2) - r[None]
    assert np.allclose(ex.min(1), 0.0, atol=1e-12)
    # area-uniform: the small far sphere gets its share of the union's area (~ r^2, it is disjoint)
    share = np.mean(np.linalg.norm(x - c[2], axis=1) < 0.011)
    assert 0.01 < share < 0.06


@pytest.mark.parametrize("table, message", [
    ({"totl": 64}, r"sphere_fit\.totl: unknown key"),
    ({"total": "64"}, r"sphere_fit\.total = '64': expected an integer >= 1"),
    ({"total": 6.5}, r"sphere_fit\.total = 6\.5: expected an integer"),
    ({"edge": 0}, r"sphere_fit\.edge = 0: must be > 0"),
    ({"bound": True}, r"sphere_fit\.bound = True"),
    ({"budget": {"base_link_inertia": 0}}, r"sphere_fit\.budget\.base_link_inertia = 0: expected an integer >= 1"),
    ({"budget": 5}, r"sphere_fit\.budget = 5: expected a table"),
    ({"end_effector": 3}, r"sphere_fit\.end_effector = 3: expected a directory path"),
])
def test_fit_settings_name_the_file_field_and_value(geom, tmp_path, table, message):
    path = tmp_path / "robot.toml"
    with pytest.raises(jaxplan.RobotDescriptionError, match=rf"robot\.toml': {message}"):
        geom.fit_settings(path, table)


def test_fit_settings_of_the_shipped_parts_pass(geom):
    for name in PARTS:
        part = geom.load_part(name)
        assert set(part.settings) <= set(geom.FIT_KEYS)
        assert isinstance(part.settings.get("total", 1), int)


def test_a_missing_urdf_or_end_effector_mesh_names_the_file(geom, tmp_path):
    d = copy_robot(tmp_path, "ur10")
    text = (d / "robot.toml").read_text()
    urdf = next(line.split('"')[1] for line in text.splitlines() if line.startswith("urdf"))
    (d / urdf).unlink()
    with pytest.raises(jaxplan.RobotDescriptionError, match="URDF file not found"):
        geom.load_part(d)
