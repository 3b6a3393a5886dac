"""Checks of the third shipped robot, robots/xarm6 (UFACTORY xArm6, numeric IK): URDF, meshes, spheres,
robot.toml, workspace, provenance. References: pytorch-kinematics (FK) and coal (mesh distances)."""

from __future__ import annotations

import itertools
import math
import tomllib
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest
import pytorch_kinematics as pk
import torch
import trimesh
from scipy.spatial.transform import Rotation

import jaxplan
from jaxplan.workspace import WorkspaceSpec, gripper_down

DIR = Path(__file__).resolve().parents[1] / "robots" / "xarm6"
URDF = DIR / "xarm6.urdf"
LINKS = ("link_base", "link1", "link2", "link3", "link4", "link5", "link6")  # links with a mesh, base to tip
COMMIT = "0b5118eb6bf664fc3891c14b203e6ecbd5095dca"
TWO_PI = 2 * math.pi
# joint: (lower, upper, velocity), xarm_description/urdf/xarm6/xarm6.urdf.xacro defaults
EXPECTED_LIMITS = {
    "joint1": (-TWO_PI, TWO_PI, 3.14),
    "joint2": (-2.059, 2.0944, 3.14),
    "joint3": (-3.927, 0.19198, 3.14),
    "joint4": (-TWO_PI, TWO_PI, 3.14),
    "joint5": (-1.69297, math.pi, 3.14),
    "joint6": (-TWO_PI, TWO_PI, 3.14),
}


@lru_cache(None)
def spec():
    return tomllib.loads((DIR / "robot.toml").read_text())


@lru_cache(None)
def robot():
    return jaxplan.load_robot(DIR)


@lru_cache(None)
def chain():
    return pk.build_serial_chain_from_urdf(URDF.read_bytes(), "tool0").to(dtype=torch.float64)


def fk(q):
    """{link: (*batch, 4, 4)} from pytorch-kinematics in float64."""
    q = torch.as_tensor(np.atleast_2d(np.asarray(q, dtype=np.float64)))
    return {k: v.get_matrix().numpy() for k, v in chain().forward_kinematics(q, end_only=False).items()}


@lru_cache(None)
def meshes():
    """{link: trimesh in the link frame} from the URDF <collision> elements."""
    out = {}
    for link in ET.parse(URDF).getroot().findall("link"):
        col = link.find("collision")
        if col is None:
            continue
        org = col.find("origin")
        m = trimesh.load(DIR / col.find("geometry/mesh").get("filename"), force="mesh")
        T = np.eye(4)
        T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in org.get("rpy").split()]).as_matrix()
        T[:3, 3] = [float(v) for v in org.get("xyz").split()]
        out[link.get("name")] = m.copy().apply_transform(T)
    return out


@lru_cache(None)
def bvhs():
    coal = pytest.importorskip("coal")
    out = {}
    for link, m in meshes().items():
        b = coal.BVHModelOBBRSS()
        b.beginModel(len(m.faces), len(m.vertices))
        b.addVertices(np.asarray(m.vertices, dtype=np.float64))
        b.addTriangles(np.asarray(m.faces, dtype=np.int64))
        b.endModel()
        out[link] = b
    return out


def mesh_distance(a, b, Ta, Tb):
    coal = pytest.importorskip("coal")
    ta = coal.Transform3s(Ta[:3, :3].copy(), Ta[:3, 3].copy())
    tb = coal.Transform3s(Tb[:3, :3].copy(), Tb[:3, 3].copy())
    return coal.distance(bvhs()[a], ta, bvhs()[b], tb, coal.DistanceRequest(), coal.DistanceResult())


def tilt(T_tool):
    z = T_tool[..., :3, 2]
    return np.arctan2(np.linalg.norm(z[..., :2], axis=-1), -z[..., 2])


def config(which):
    return np.array(spec()["configurations"][which], dtype=np.float64)


# ---------------------------------------------------------------- URDF and kinematics
def test_urdf_joints_limits_and_frames():
    root = ET.parse(URDF).getroot()
    joints = {j.get("name"): j for j in root.findall("joint")}
    assert {j.get("type") for j in joints.values()} <= {"revolute", "fixed"}
    assert chain().get_joint_parameter_names() == list(EXPECTED_LIMITS)
    for name, (lo, hi, vel) in EXPECTED_LIMITS.items():
        lim = joints[name].find("limit")
        assert float(lim.get("lower")) == pytest.approx(lo, abs=1e-7)
        assert float(lim.get("upper")) == pytest.approx(hi, abs=1e-7)
        assert float(lim.get("velocity")) == pytest.approx(vel, abs=1e-7)
        assert float(lim.get("effort")) > 0
    r = robot()
    np.testing.assert_allclose(r.lower, [v[0] for v in EXPECTED_LIMITS.values()], atol=1e-6)
    np.testing.assert_allclose(r.upper, [v[1] for v in EXPECTED_LIMITS.values()], atol=1e-6)
    np.testing.assert_allclose(r.velocity, [v[2] for v in EXPECTED_LIMITS.values()], atol=1e-6)
    assert r.link_names[0] == "base_link" and r.tool_link == "tool0" and r.dof == 6
    assert {"base_link", "flange", "tool0"} <= {ln.get("name") for ln in root.findall("link")}


def test_zero_pose_matches_ufactory():
    """UFACTORY's zero pose: TCP (flange) at x 207 mm, z 112 mm, roll 180 deg; tool0 z out of the flange."""
    T = fk(np.zeros(6))
    np.testing.assert_allclose(T["tool0"][0, :3, 3], [0.207, 0.0, 0.112], atol=1e-9)
    np.testing.assert_allclose(T["tool0"][0, :3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-12)
    # tool0 z is the J6 axis and points away from the flange mesh (which lies at z <= 0 in link6)
    assert meshes()["link6"].vertices[:, 2].max() <= 1e-6
    np.testing.assert_allclose(T["link5"][0, :3, 3], [0.131, 0.0, 0.209], atol=1e-9)


def test_fk_matches_pytorch_kinematics_500_random_q():
    r = robot()
    rng = np.random.default_rng(7)
    q = rng.uniform(np.asarray(r.lower), np.asarray(r.upper), size=(500, 6))
    ref = fk(q)
    ours = np.asarray(jaxplan.link_poses(r, q), dtype=np.float64)
    for i, link in enumerate(r.link_names):
        if link in ref:  # the URDF's links (the end effector's are not in it)
            np.testing.assert_allclose(ours[:, i], ref[link], atol=1e-5, err_msg=link)
    bare = jaxplan.load_robot("xarm6", end_effector=False)
    np.testing.assert_allclose(np.asarray(jaxplan.tool_pose(bare, q)), ref["tool0"], atol=1e-5)


def test_meshes_form_a_connected_arm_at_zero():
    T = fk(np.zeros(6))
    for a, b in zip(LINKS[:-1], LINKS[1:]):
        d = mesh_distance(a, b, T[a][0], T[b][0])
        assert d < 0.003, f"{a}/{b} meshes {d:.4f} m apart at q = 0"
    z_lo = {ln: (meshes()[ln].vertices @ T[ln][0, :3, :3].T + T[ln][0, :3, 3])[:, 2].min() for ln in LINKS}
    assert abs(z_lo["link_base"]) < 1e-6 and z_lo["link1"] > 0.15  # the base stands on z = 0


def test_assets_small_binary_stl():
    total = sum(f.stat().st_size for f in DIR.rglob("*") if f.is_file())
    assert total <= 5 * 2**20
    for link in LINKS:
        data = (DIR / "meshes" / f"{link}.stl").read_bytes()
        n = int.from_bytes(data[80:84], "little")
        assert len(data) == 84 + 50 * n, f"{link}.stl is not binary STL"
        assert n <= 6000


# ---------------------------------------------------------------- robot.toml
def test_robot_toml_fields():
    s = spec()
    assert s["name"] == "xarm6" and s["urdf"] == "xarm6.urdf" and s["spheres"] == "spheres.toml"
    assert s["base_link"] == "base_link" and s["tool_link"] == "tool0"
    assert s["ik"] == {"family": "numeric"}
    assert robot().ik_family == "numeric" and robot().ik_params is None
    acc = s["limits"]["acceleration"]
    assert len(acc) == 6 and all(a > 0 for a in acc)
    for jn, (lo, hi) in s["restrictions"].items():
        assert jn in EXPECTED_LIMITS and EXPECTED_LIMITS[jn][0] <= lo < hi <= EXPECTED_LIMITS[jn][1]


def test_disabled_pairs_adjacent_and_never_colliding():
    """Every adjacent pair is disabled; every other disabled pair never touches on the meshes (coal)."""
    coal = pytest.importorskip("coal")
    dis = {frozenset(p) for p in spec()["collision"]["disabled_pairs"]}
    assert all(len(p) == 2 and p <= set(LINKS) for p in dis)
    adjacent = {frozenset(p) for p in zip(LINKS[:-1], LINKS[1:])}
    assert adjacent <= dis
    r = robot()
    rng = np.random.default_rng(3)
    q = rng.uniform(np.asarray(r.lower), np.asarray(r.upper), size=(20000, 6))
    T = fk(q)
    for pair in sorted(tuple(sorted(p)) for p in dis - adjacent):
        a, b = pair
        for k in range(len(q)):
            ta = coal.Transform3s(T[a][k, :3, :3].copy(), T[a][k, :3, 3].copy())
            tb = coal.Transform3s(T[b][k, :3, :3].copy(), T[b][k, :3, 3].copy())
            hit = coal.collide(bvhs()[a], ta, bvhs()[b], tb, coal.CollisionRequest(), coal.CollisionResult())
            assert not hit, f"disabled pair {pair} collides at q = {q[k].round(3).tolist()}"


# ---------------------------------------------------------------- configurations
@pytest.mark.parametrize("which", ["initial", "final"])
def test_configuration_gripper_down_inside_limits(which):
    q = config(which)
    r = robot()
    assert q.shape == (6,)
    assert np.all(q >= np.asarray(r.restrict_lower) - 1e-7) and np.all(q <= np.asarray(r.restrict_upper) + 1e-7)
    lim = np.array(list(EXPECTED_LIMITS.values()))
    assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])
    assert tilt(fk(q)["tool0"][0]) < 1e-6
    assert float(jaxplan.tool_tilt(r, q)) < 1e-3  # float32 arccos resolution
    np.testing.assert_allclose(np.asarray(getattr(r, f"q_{which}")), q, atol=1e-6)


@pytest.mark.parametrize("which", ["initial", "final"])
def test_configuration_self_collision_free_on_meshes(which):
    """All non-adjacent mesh pairs apart (coal), and all checked sphere pairs apart."""
    T = fk(config(which))
    for a, b in itertools.combinations(LINKS, 2):
        if abs(LINKS.index(a) - LINKS.index(b)) == 1:
            continue
        d = mesh_distance(a, b, T[a][0], T[b][0])
        assert d > 0.0, (a, b, d)
    assert float(np.min(np.asarray(jaxplan.collision.self_distances(robot(), config(which))))) > 0.0


def test_initial_above_workspace_and_final_in_front():
    ws = WorkspaceSpec.from_toml(DIR / "workspace.toml")
    p_init = fk(config("initial"))["tool0"][0, :3, 3]
    p_final = fk(config("final"))["tool0"][0, :3, 3]
    assert p_init[2] > ws.max[2] + 0.05 and p_init[1] < 0  # above the top layer, on the pick side
    assert p_final[0] > 0.2 and abs(p_final[1]) < 1e-6


def test_interpolation_initial_final_stays_vertical_and_free():
    qi, qf = config("initial"), config("final")
    s = np.linspace(0, 1, 21)[:, None]
    q = (1 - s) * qi + s * qf
    assert np.all(tilt(fk(q)["tool0"]) < 1e-6)
    assert float(np.min(np.asarray(jaxplan.collision.self_distances(robot(), q)))) > 0.0


# ---------------------------------------------------------------- spheres
def test_spheres_budget_and_links():
    data = tomllib.loads((DIR / "spheres.toml").read_text())["sphere"]
    assert {s["link"] for s in data} == set(meshes()) == set(LINKS)
    assert all(s["radius"] > 0 for s in data)
    assert jaxplan.load_robot("xarm6", end_effector=False).num_spheres == len(data)
    assert robot().num_spheres <= 64  # with the gripper's


def test_spheres_cover_mesh_vertices_within_1cm():
    data = tomllib.loads((DIR / "spheres.toml").read_text())["sphere"]
    for link, m in meshes().items():
        c = np.array([s["center"] for s in data if s["link"] == link])
        r = np.array([s["radius"] for s in data if s["link"] == link])
        ex = (np.linalg.norm(m.vertices[:, None] - c[None], axis=2) - r[None]).min(1)
        assert ex.max() <= 0.01, f"{link}: vertex {ex.max():.4f} m outside the spheres"


# ---------------------------------------------------------------- workspace
def test_default_workspace_mostly_reachable_gripper_down():
    """A quarter of the default grid, numeric IK from gripper-down seeds: >= 95 % reachable, tool down."""
    r = robot()
    ws = WorkspaceSpec.from_toml(DIR / "workspace.toml")
    assert ws.frame == "base_link" and ws.yaw_samples == 2 and ws.max[1] < 0  # right side (-y)
    P, Y = ws.positions(), ws.yaws()
    pos, yaw = np.repeat(P, len(Y), 0)[::4], np.tile(Y, len(P))[::4]
    T = gripper_down(pos, yaw)
    q1 = np.arctan2(pos[:, 1], pos[:, 0])
    found = np.zeros(len(T), bool)
    for q2, q3 in [(-0.6, -0.9), (0.2, -0.8), (0.7, -1.4)]:
        seed = np.stack([q1, np.full_like(q1, q2), np.full_like(q1, q3), 0 * q1, np.full_like(q1, -q2 - q3),
                         np.angle(np.exp(1j * (q1 - yaw)))], -1)
        q, ok = jaxplan.solve_ik_numeric(r, T, seed, iterations=120)
        q = np.asarray(q)
        inside = np.all((q >= np.asarray(r.restrict_lower) - 1e-6) & (q <= np.asarray(r.restrict_upper) + 1e-6), -1)
        free = np.min(np.asarray(jaxplan.collision.self_distances(r, q)), -1) > 0
        found |= np.asarray(ok) & inside & free & (tilt(fk(q)["tool0"]) < 1e-3)
    assert found.mean() >= 0.95, f"only {found.mean():.3f} of the sampled poses reachable"


# ---------------------------------------------------------------- provenance
def test_readme_states_source_commit_license():
    for readme in (DIR / "README.md", DIR / "meshes" / "README.md"):
        text = readme.read_text()
        assert "xArm-Developer/xarm_ros" in text, readme
        assert COMMIT in text, readme
        assert "BSD-3-Clause" in text, readme
    lic = (DIR / "LICENSE.xarm_ros").read_text()
    assert "UFACTORY" in lic and "Redistribution and use in source and binary forms" in lic
