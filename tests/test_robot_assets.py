"""Checks of the shipped robot assets (robots/ur10, robots/fanuc_m20ia20m): URDF, meshes, spheres, robot.toml."""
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

ROOT = Path(__file__).resolve().parents[1] / "robots"
ROBOTS = ["ur10", "fanuc_m20ia20m"]
PI = math.pi

# name: (lower, upper, velocity)
EXPECTED_LIMITS = {
    "ur10": {
        "shoulder_pan_joint": (-6.2831853, 6.2831853, 2.0943951),
        "shoulder_lift_joint": (-6.2831853, 6.2831853, 2.0943951),
        "elbow_joint": (-3.1415927, 3.1415927, 3.1415927),
        "wrist_1_joint": (-6.2831853, 6.2831853, 3.1415927),
        "wrist_2_joint": (-6.2831853, 6.2831853, 3.1415927),
        "wrist_3_joint": (-6.2831853, 6.2831853, 3.1415927),
    },
    "fanuc_m20ia20m": {
        "joint_1": (-3.2288591, 3.2288591, 3.4033920),
        "joint_2": (-1.7453293, 2.7925268, 3.0543262),
        "joint_3": (-3.2288591, 4.8101274, 3.1415927),
        "joint_4": (-3.4906585, 3.4906585, 7.0685835),
        "joint_5": (-2.4434610, 2.4434610, 7.0685835),
        "joint_6": (-7.8539816, 7.8539816, 10.7337749),
    },
}
UR_EFFORT = {"shoulder_pan_joint": 330, "shoulder_lift_joint": 330, "elbow_joint": 150,
             "wrist_1_joint": 56, "wrist_2_joint": 56, "wrist_3_joint": 56}
# links allowed below z = 0.05 (meshes) / 0.02 (spheres): base and shoulder
LOW_LINKS = {"ur10": {"base_link_inertia", "shoulder_link"}, "fanuc_m20ia20m": {"base_link", "link_1"}}


@lru_cache(None)
def robot_toml(robot):
    return tomllib.loads((ROOT / robot / "robot.toml").read_text())


@lru_cache(None)
def chain(robot):
    return pk.build_serial_chain_from_urdf((ROOT / robot / f"{robot}.urdf").read_bytes(), "tool0").to(
        dtype=torch.float64)


def fk(robot, q):
    q = torch.as_tensor(np.atleast_2d(np.asarray(q, dtype=np.float64)))
    return {k: v.get_matrix()[0].numpy() for k, v in chain(robot).forward_kinematics(q, end_only=False).items()}


@lru_cache(None)
def spheres(robot):
    data = tomllib.loads((ROOT / robot / "spheres.toml").read_text())["sphere"]
    out = {}
    for s in data:
        assert set(s) == {"link", "center", "radius"}
        out.setdefault(s["link"], []).append((s["center"], s["radius"]))
    return {k: (np.array([c for c, _ in v], float), np.array([r for _, r in v], float)) for k, v in out.items()}


@lru_cache(None)
def link_meshes(robot):
    """{link: vertices in the link frame} from the URDF <collision> elements."""
    out = {}
    for link in ET.parse(ROOT / robot / f"{robot}.urdf").getroot().findall("link"):
        col = link.find("collision")
        if col is None:
            continue
        org = col.find("origin")
        xyz = np.array([float(v) for v in org.get("xyz").split()])
        rpy = np.array([float(v) for v in org.get("rpy").split()])
        fn = col.find("geometry/mesh").get("filename")
        assert not fn.startswith("package://")
        m = trimesh.load(ROOT / robot / fn, force="mesh")
        R = Rotation.from_euler("xyz", rpy).as_matrix()  # URDF rpy = Rz Ry Rx
        out[link.get("name")] = np.asarray(m.vertices) @ R.T + xyz
    return out


def world_spheres(robot, q):
    T = fk(robot, q)
    return {l: (c @ T[l][:3, :3].T + T[l][:3, 3], r) for l, (c, r) in spheres(robot).items()}


def min_pair_clearance(robot, q):
    dis = {frozenset(p) for p in robot_toml(robot)["collision"]["disabled_pairs"]}
    ws = world_spheres(robot, q)
    best = (np.inf, None)
    for a, b in itertools.combinations(sorted(ws), 2):
        if frozenset((a, b)) in dis:
            continue
        (ca, ra), (cb, rb) = ws[a], ws[b]
        d = (np.linalg.norm(ca[:, None] - cb[None], axis=2) - ra[:, None] - rb[None]).min()
        best = min(best, (d, (a, b)))
    return best


def tilt(T):
    z = T["tool0"][:3, 2]
    return math.atan2(np.linalg.norm(z[:2]), -z[2])


# ---------------------------------------------------------------- URDF
@pytest.mark.parametrize("robot", ROBOTS)
def test_urdf_parses_and_limits(robot):
    ch = chain(robot)
    names = ch.get_joint_parameter_names()
    assert len(names) == 6
    assert names == list(EXPECTED_LIMITS[robot])
    joints = {j.get("name"): j for j in ET.parse(ROOT / robot / f"{robot}.urdf").getroot().findall("joint")}
    for name, (lo, hi, vel) in EXPECTED_LIMITS[robot].items():
        lim = joints[name].find("limit")
        assert float(lim.get("lower")) == pytest.approx(lo, abs=1e-7)
        assert float(lim.get("upper")) == pytest.approx(hi, abs=1e-7)
        assert float(lim.get("velocity")) == pytest.approx(vel, abs=1e-7)
        eff = float(lim.get("effort"))
        if robot == "ur10":
            assert eff == UR_EFFORT[name]
        else:
            assert eff >= 1000.0
    lo, hi = (np.asarray(t, dtype=float) for t in ch.get_joint_limits())
    exp = np.array(list(EXPECTED_LIMITS[robot].values()))
    np.testing.assert_allclose(lo, exp[:, 0], atol=1e-6)
    np.testing.assert_allclose(hi, exp[:, 1], atol=1e-6)
    for link in ("base_link", "tool0", "flange", "base"):
        assert link in {l.get("name") for l in ET.parse(ROOT / robot / f"{robot}.urdf").getroot().findall("link")}


def test_ur10_tool0_at_zero():
    T = fk("ur10", np.zeros(6))
    np.testing.assert_allclose(T["tool0"][:3, 3], [1.1843, 0.256141, 0.0116], atol=1e-6)
    # UR "base" frame: (-1.1843, -0.256141, 0.0116)
    Tb = np.linalg.inv(np.eye(4) @ np.diag([-1, -1, 1, 1])) @ T["tool0"]
    np.testing.assert_allclose(Tb[:3, 3], [-1.1843, -0.256141, 0.0116], atol=1e-6)


def test_fanuc_wrist_and_flange_at_zero():
    T = fk("fanuc_m20ia20m", np.zeros(6))
    np.testing.assert_allclose(T["link_5"][:3, 3], [1.010, 0, 1.465], atol=1e-9)
    np.testing.assert_allclose(T["flange"][:3, 3], [1.110, 0, 1.465], atol=1e-9)
    np.testing.assert_allclose(T["tool0"][:3, 2], [1, 0, 0], atol=1e-6)  # tool0 z out of the flange


# ---------------------------------------------------------------- spheres
@lru_cache(None)
def sphere_bound(robot):
    return tomllib.loads((ROOT / robot / "spheres.toml").read_text())["coverage_bound_m"]


def gripper_spheres(robot):
    """Spheres of the end effector whose budget robot.toml [sphere_fit] reserves (0 if none)."""
    ee = robot_toml(robot).get("sphere_fit", {}).get("end_effector")
    if ee is None:
        return 0
    ee_dir = (ROOT / robot / ee).resolve()
    ee_toml = tomllib.loads((ee_dir / "end_effector.toml").read_text())
    return len(tomllib.loads((ee_dir / ee_toml["spheres"]).read_text())["sphere"])


@pytest.mark.parametrize("robot", ROBOTS)
def test_sphere_budget_and_links(robot):
    S = spheres(robot)
    assert sum(len(r) for _, r in S.values()) + gripper_spheres(robot) <= 64
    assert set(S) == set(link_meshes(robot)), "every link with a mesh (and only those) has spheres"
    for c, r in S.values():
        assert np.all(r > 0)


@pytest.mark.parametrize("robot", ROBOTS)
def test_spheres_cover_mesh_vertices(robot):
    """Every mesh vertex (and, tests/test_spheres.py, every surface point) within the stated bound."""
    S = spheres(robot)
    bound = sphere_bound(robot)
    assert 0.0 <= bound <= 0.005
    for link, v in link_meshes(robot).items():
        c, r = S[link]
        ex = (np.linalg.norm(v[:, None] - c[None], axis=2) - r[None]).min(1)
        assert ex.max() <= bound + 1e-9, f"{robot}/{link}: vertex {ex.max():.4f} m outside the spheres"


def test_fanuc_meshes_match_20m_kinematics():
    """link_3/link_4 meshes are the /20M ones: the J4 housing's flat front face is centred on the 20M J4 axis
    (z = 0.150 in link_3, was 0.250) and the forearm's J5 end reaches 0.075 past the 20M wrist (x = 0.860,
    was 0.835), i.e. the derived meshes (scripts/make_fanuc_20m_meshes.py) are what the URDF loads."""
    meshes = ROOT / "fanuc_m20ia20m" / "meshes"
    v3 = link_meshes("fanuc_m20ia20m")["link_3"]
    front = v3[v3[:, 0] > v3[:, 0].max() - 0.003]
    assert 0.5 * (front[:, 2].min() + front[:, 2].max()) == pytest.approx(0.150, abs=0.003)
    std3 = trimesh.load(meshes / "m20ia_standard" / "link_3.stl").vertices
    sf = std3[std3[:, 0] > std3[:, 0].max() - 0.003]
    assert 0.5 * (sf[:, 2].min() + sf[:, 2].max()) == pytest.approx(0.250, abs=0.003)
    v4 = link_meshes("fanuc_m20ia20m")["link_4"]
    std4 = trimesh.load(meshes / "m20ia_standard" / "link_4.stl").vertices
    assert v4[:, 0].max() - 0.860 == pytest.approx(std4[:, 0].max() - 0.835, abs=1e-6)
    assert v4[:, 0].min() == pytest.approx(std4[:, 0].min(), abs=1e-9)


def test_fanuc_derived_meshes_reproduce():
    import sys
    sys.path.insert(0, str(ROOT.parent / "scripts"))
    import make_fanuc_20m_meshes as mk

    meshes = ROOT / "fanuc_m20ia20m" / "meshes"
    for name, fn in (("link_3", mk.map_link_3), ("link_4", mk.map_link_4)):
        src = trimesh.load(meshes / "m20ia_standard" / f"{name}.stl", force="mesh")
        new = trimesh.load(meshes / f"{name}_20m.stl", force="mesh")
        expect = trimesh.Trimesh(fn(np.asarray(src.vertices, float)), src.faces)
        np.testing.assert_allclose(np.sort(new.vertices, axis=0), np.sort(expect.vertices, axis=0), atol=1e-6)
        assert new.is_watertight


# ---------------------------------------------------------------- configurations
@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("which", ["initial", "final"])
def test_configuration(robot, which):
    cfg = robot_toml(robot)
    q = np.array(cfg["configurations"][which], float)
    assert q.shape == (6,)
    names = list(EXPECTED_LIMITS[robot])
    lim = np.array(list(EXPECTED_LIMITS[robot].values()))
    assert np.all(q >= lim[:, 0]) and np.all(q <= lim[:, 1])
    for jn, (lo, hi) in cfg["restrictions"].items():
        assert lo <= q[names.index(jn)] <= hi, (jn, q[names.index(jn)])
    T = fk(robot, q)
    assert tilt(T) < 1e-6
    d, pair = min_pair_clearance(robot, q)
    assert d > 0.0, f"sphere self-collision {pair} ({d:.4f})"
    # everything except base and shoulder: meshes above z = 0.05, spheres above z = 0.02 (a floor at z = 0 stays
    # clear with the planner's 1 cm default margin and 1 cm to spare; the spheres cover the meshes, so they reach
    # a few mm below them)
    ws = world_spheres(robot, q)
    for link, v in link_meshes(robot).items():
        if link in LOW_LINKS[robot]:
            continue
        vw = v @ T[link][:3, :3].T + T[link][:3, 3]
        assert vw[:, 2].min() > 0.05, link
        c, r = ws[link]
        assert (c[:, 2] - r).min() > 0.02, link
    if robot == "fanuc_m20ia20m":
        # ground-referenced FANUC J3 stroke: -185 deg <= q3 - q2 <= 275.6 deg
        assert math.radians(-185) <= q[2] - q[1] <= math.radians(275.6)


def test_ur10_same_gripper_down_branch():
    cfg = robot_toml("ur10")["configurations"]
    qi, qf = np.array(cfg["initial"]), np.array(cfg["final"])
    assert qi[4] == qf[4] and qi[4] in (-PI / 2, PI / 2)
    assert abs((qi[1] + qi[2] + qi[3]) - (qf[1] + qf[2] + qf[3])) < 1e-12
    # straight joint-space interpolation keeps the tool vertical
    for t in np.linspace(0, 1, 11):
        assert tilt(fk("ur10", (1 - t) * qi + t * qf)) < 1e-6


@pytest.mark.parametrize("robot", ROBOTS)
def test_interpolation_initial_final_collision_free(robot):
    cfg = robot_toml(robot)["configurations"]
    qi, qf = np.array(cfg["initial"]), np.array(cfg["final"])
    for t in np.linspace(0, 1, 21):
        q = (1 - t) * qi + t * qf
        assert min_pair_clearance(robot, q)[0] > 0
        assert tilt(fk(robot, q)) < 1e-6


# ---------------------------------------------------------------- robot.toml
@pytest.mark.parametrize("robot", ROBOTS)
def test_robot_toml_keys(robot):
    cfg = robot_toml(robot)
    for k in ("name", "urdf", "spheres", "base_link", "tool_link"):
        assert k in cfg
    assert cfg["name"] == robot
    assert (ROOT / robot / cfg["urdf"]).is_file() and (ROOT / robot / cfg["spheres"]).is_file()
    assert cfg["base_link"] == "base_link" and cfg["tool_link"] == "tool0"
    ik = cfg["ik"]
    if robot == "ur10":
        assert ik["family"] == "ur"
        for k, v in dict(d1=0.1273, a2=-0.612, a3=-0.5723, d4=0.163941, d5=0.1157, d6=0.0922).items():
            assert ik[k] == pytest.approx(v)
        assert set(cfg["restrictions"]) == {"shoulder_lift_joint", "elbow_joint", "wrist_2_joint"}
    else:
        assert ik["family"] == "opw"
        for k, v in dict(a1=0.15, a2=-0.15, b=0.0, c1=0.525, c2=0.79, c3=0.86, c4=0.10).items():
            assert ik[k] == pytest.approx(v)
        np.testing.assert_allclose(ik["joint_offsets"], [0, 0, -PI / 2, 0, 0, PI])
        assert list(ik["joint_sign_corrections"]) == [1, 1, -1, -1, -1, -1]
        assert cfg["restrictions"]["joint_4"] == pytest.approx([-1.5707963, 1.5707963])
    names = list(EXPECTED_LIMITS[robot])
    for jn, (lo, hi) in cfg["restrictions"].items():
        assert jn in names and lo < hi
    assert len(cfg["configurations"]["initial"]) == 6 and len(cfg["configurations"]["final"]) == 6
    acc = cfg["limits"]["acceleration"]
    assert len(acc) == 6 and all(a > 0 for a in acc)
    links = set(link_meshes(robot))
    pairs = cfg["collision"]["disabled_pairs"]
    assert all(len(p) == 2 and set(p) <= links for p in pairs)
    # every adjacent (parent-child through a movable joint) mesh-link pair is disabled
    ch = chain(robot)
    T0 = fk(robot, np.zeros(6))
    parent = {j.find("child").get("link"): j.find("parent").get("link")
              for j in ET.parse(ROOT / robot / f"{robot}.urdf").getroot().findall("joint")}
    dis = {frozenset(p) for p in pairs}
    for child in links:
        p = parent.get(child)
        while p is not None and p not in links:
            p = parent.get(p)
        if p is not None:
            assert frozenset((p, child)) in dis, (p, child)
    assert ch is not None and T0 is not None


@pytest.mark.parametrize("robot", ROBOTS)
@pytest.mark.parametrize("which", ["initial", "final"])
def test_configuration_mesh_clearance_coal(robot, which):
    """Meshes of non-adjacent links do not touch (coal distance > 0)."""
    coal = pytest.importorskip("coal")
    q = np.array(robot_toml(robot)["configurations"][which], float)
    T = fk(robot, q)
    meshes = {}
    for link, v in link_meshes(robot).items():
        m = trimesh.load(ROOT / robot / ET.parse(ROOT / robot / f"{robot}.urdf").getroot()
                         .find(f"link[@name='{link}']/collision/geometry/mesh").get("filename"), force="mesh")
        bvh = coal.BVHModelOBBRSS()
        bvh.beginModel(len(m.faces), len(v))
        bvh.addVertices(np.asarray(v, dtype=np.float64))
        bvh.addTriangles(np.asarray(m.faces, dtype=np.int64))
        bvh.endModel()
        meshes[link] = bvh
    parent = {j.find("child").get("link"): j.find("parent").get("link")
              for j in ET.parse(ROOT / robot / f"{robot}.urdf").getroot().findall("joint")}

    def mesh_parent(l):
        p = parent.get(l)
        while p is not None and p not in meshes:
            p = parent.get(p)
        return p

    for a, b in itertools.combinations(sorted(meshes), 2):
        if mesh_parent(a) == b or mesh_parent(b) == a:
            continue
        ta = coal.Transform3s(T[a][:3, :3].copy(), T[a][:3, 3].copy())
        tb = coal.Transform3s(T[b][:3, :3].copy(), T[b][:3, 3].copy())
        d = coal.distance(meshes[a], ta, meshes[b], tb, coal.DistanceRequest(), coal.DistanceResult())
        assert d > 0.0, (a, b, d)
