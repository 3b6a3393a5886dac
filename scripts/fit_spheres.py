#!/usr/bin/env python
"""Fit collision spheres to the robot meshes and write robots/<robot>/spheres.toml.

Usage:
    python scripts/fit_spheres.py --robot ur10
    python scripts/fit_spheres.py --robot fanuc_m20ia20m

Method (deterministic, CPU only):
  1. For every link, take the collision STL, move it into the link frame with the URDF mesh origin, and build a
     point set = all mesh vertices + area-uniform surface samples (fixed seed, ~1 sample per SAMPLE_SPACING^2).
     For the FANUC /20M link_4 the surface of the 20M forearm capsule (robots.md section 5) is added, so the
     spheres cover both the standard M-20iA forearm mesh and the longer 20M forearm.
  2. Initialise K spheres by slicing the points along their principal axis into K equal-count slices (k-means
     seeded with the slice means, a few Lloyd iterations).
  3. Minimise   sum_k r_k^3  +  mu * sum_i relu(min_k(|p_i - c_k| - r_k) - tol)^2   with L-BFGS (torch, float64)
     for increasing mu (small total volume subject to coverage).
  4. Repair: every point is assigned to the sphere with the smallest excess and that sphere's radius is grown until
     the point is within `tol` -- so coverage holds exactly, by construction, for every vertex and sample.
  5. Several initialisations (principal-axis slicing and k-means++ with fixed seeds) are tried; the smallest
     total volume wins. Radii are rounded *up* and centres rounded to 1e-4 m.
The sphere budget per link is fixed in LINK_COUNTS below (<= 48 per robot).
Runtime on 2 CPU cores: ur10 ~1 min, fanuc_m20ia20m ~8 min (dense 5 mm sampling of the 20M forearm capsule).

Coverage criterion checked afterwards: for every mesh vertex v of a link, min_k(|v - c_k| - r_k) <= COVER_TOL (1 cm).
"""
from __future__ import annotations

import argparse
import datetime
import math
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import torch
import trimesh
from scipy.spatial.transform import Rotation

ROOT = Path(__file__).resolve().parents[1]
COVER_TOL = 0.01      # acceptance: every vertex within 1 cm of the sphere union
FIT_TOL = 0.009       # what the optimiser enforces (margin for rounding)
SAMPLE_SPACING = 0.012  # m, surface sample spacing
MAX_SPHERES = 48
CAPSULE_SPACING = 0.005  # m, sample spacing on the 20M forearm capsule

# sphere budget per link (link names as in the URDF)
LINK_COUNTS = {
    "ur10": {
        "base_link_inertia": 2,
        "shoulder_link": 4,
        "upper_arm_link": 11,
        "forearm_link": 9,
        "wrist_1_link": 4,
        "wrist_2_link": 4,
        "wrist_3_link": 2,
    },
    "fanuc_m20ia20m": {
        "base_link": 4,
        "link_1": 6,
        "link_2": 8,
        "link_3": 7,
        "link_4": 10,
        "link_5": 4,
        "link_6": 2,
    },
}

# Extra geometric constraint: spheres of a link whose centre has x > x_min (in link frame) must satisfy
# radial distance from the link z axis (= its joint axis) + r <= max_radial.  For the UR10 upper arm this applies to
# the shoulder-housing spheres that are not on the tube side (the tube runs along -x): they then stay above
# z = 0.1273 - 0.0770 = 0.0503 m for every shoulder_lift angle (the housing mesh itself reaches z = 0.052).
LINK_CONSTRAINTS = {
    "ur10": {"upper_arm_link": {"max_radial": 0.0770, "x_min": -0.04}},
}

# 20M forearm capsule in link_4 (robots.md section 5): p0, p1, r
FANUC_20M_FOREARM_CAPSULE = (np.array([0.271, 0.0, 0.004]), np.array([0.862, -0.018, 0.002]), 0.106)


def urdf_rpy_matrix(rpy):
    # URDF: R = Rz(yaw) Ry(pitch) Rx(roll) == scipy extrinsic 'xyz'
    return Rotation.from_euler("xyz", rpy).as_matrix()


def link_meshes(robot: str):
    """Yield (link_name, vertices_in_link_frame, trimesh mesh in link frame) from the URDF collision elements."""
    rdir = ROOT / "robots" / robot
    tree = ET.parse(rdir / f"{robot}.urdf")
    out = {}
    for link in tree.getroot().findall("link"):
        col = link.find("collision")
        if col is None:
            continue
        org = col.find("origin")
        xyz = np.array([float(x) for x in org.get("xyz", "0 0 0").split()]) if org is not None else np.zeros(3)
        rpy = np.array([float(x) for x in org.get("rpy", "0 0 0").split()]) if org is not None else np.zeros(3)
        fn = col.find("geometry/mesh").get("filename")
        mesh = trimesh.load(rdir / fn, force="mesh")
        T = np.eye(4)
        T[:3, :3] = urdf_rpy_matrix(rpy)
        T[:3, 3] = xyz
        mesh = mesh.copy()
        mesh.apply_transform(T)
        out[link.get("name")] = mesh
    return out


def sample_surface(mesh: trimesh.Trimesh, spacing: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = int(math.ceil(mesh.area / spacing**2))
    tri = mesh.triangles
    w = mesh.area_faces / mesh.area_faces.sum()
    idx = rng.choice(len(tri), size=n, p=w)
    u = rng.random((n, 2))
    flip = u.sum(1) > 1
    u[flip] = 1 - u[flip]
    t = tri[idx]
    return t[:, 0] + u[:, :1] * (t[:, 1] - t[:, 0]) + u[:, 1:] * (t[:, 2] - t[:, 0])


def sample_capsule(p0, p1, r, spacing: float) -> np.ndarray:
    axis = p1 - p0
    L = np.linalg.norm(axis)
    a = axis / L
    tmp = np.array([0.0, 0.0, 1.0]) if abs(a[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = np.cross(a, tmp)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(a, e1)
    pts = []
    nphi = max(8, int(2 * math.pi * r / spacing))
    phis = np.linspace(0, 2 * math.pi, nphi, endpoint=False)
    for s in np.linspace(0, L, max(2, int(L / spacing) + 1)):
        for ph in phis:
            pts.append(p0 + s * a + r * (math.cos(ph) * e1 + math.sin(ph) * e2))
    # hemispherical caps (fibonacci points on the full sphere, keep the outward half)
    m = max(50, int(4 * math.pi * r * r / spacing**2))
    k = np.arange(m) + 0.5
    th = np.arccos(1 - 2 * k / m)
    ph = math.pi * (1 + 5**0.5) * k
    d = np.stack([np.cos(ph) * np.sin(th), np.sin(ph) * np.sin(th), np.cos(th)], 1)
    for c, sgn in ((p0, -1.0), (p1, 1.0)):
        dd = d[(d @ a) * sgn >= 0]
        pts.extend(c + r * dd)
    return np.asarray(pts)


def link_points(robot: str):
    """Return {link: (vertices, all_points)} in link frames."""
    res = {}
    for i, (name, mesh) in enumerate(sorted(link_meshes(robot).items())):
        v = np.asarray(mesh.vertices, dtype=np.float64)
        s = sample_surface(mesh, SAMPLE_SPACING, seed=1234 + i)
        pts = [v, s]
        if robot == "fanuc_m20ia20m" and name == "link_4":
            p0, p1, r = FANUC_20M_FOREARM_CAPSULE
            cap = sample_capsule(p0, p1, r, CAPSULE_SPACING)
            pts.append(cap)
            v = np.concatenate([v, cap])  # treat capsule points as "must cover" like vertices
        res[name] = (v, np.concatenate(pts))
    return res


def excess(points: np.ndarray, centers: np.ndarray, radii: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(points[:, None, :] - centers[None, :, :], axis=2) - radii[None, :]
    return d.min(1)


def repair(points, c, r, tol):
    d = np.linalg.norm(points[:, None, :] - c[None], axis=2) - r[None]
    k = d.argmin(1)
    r = r.copy()
    for j in range(len(r)):
        m = k == j
        if m.any():
            r[j] = max(r[j], (np.linalg.norm(points[m] - c[j], axis=1) - tol).max())
    return r


def lloyd_init(points, centers, iters=10):
    c = centers.copy()
    for _ in range(iters):
        k = np.linalg.norm(points[:, None] - c[None], axis=2).argmin(1)
        for j in range(len(c)):
            if (k == j).any():
                c[j] = points[k == j].mean(0)
    k = np.linalg.norm(points[:, None] - c[None], axis=2).argmin(1)
    r = np.zeros(len(c))
    for j in range(len(c)):
        if (k == j).any():
            r[j] = np.linalg.norm(points[k == j] - c[j], axis=1).max()
    return c, r


def init_slices(points, K):
    mu = points.mean(0)
    _, _, vt = np.linalg.svd(points - mu, full_matrices=False)
    t = (points - mu) @ vt[0]
    order = np.argsort(t, kind="stable")
    c = np.stack([points[chunk].mean(0) for chunk in np.array_split(order, K)])
    return lloyd_init(points, c)


def init_kmeanspp(points, K, seed):
    rng = np.random.default_rng(seed)
    c = [points[rng.integers(len(points))]]
    for _ in range(K - 1):
        d2 = np.min(np.linalg.norm(points[:, None] - np.asarray(c)[None], axis=2) ** 2, axis=1)
        c.append(points[rng.choice(len(points), p=d2 / d2.sum())])
    return lloyd_init(points, np.asarray(c))


def optimise(points, c0, r0, tol, constraint=None):
    P = torch.tensor(points, dtype=torch.float64)
    c = torch.tensor(c0, dtype=torch.float64, requires_grad=True)
    r = torch.tensor(np.maximum(r0 - tol, 1e-3), dtype=torch.float64, requires_grad=True)
    scale = float(np.ptp(points, axis=0).max())
    for mu in (1e1, 1e2, 1e3, 1e4):
        opt = torch.optim.LBFGS([c, r], lr=1.0, max_iter=300, line_search_fn="strong_wolfe",
                                tolerance_grad=1e-12, tolerance_change=1e-14)

        def closure():
            opt.zero_grad()
            d = torch.linalg.norm(P[:, None, :] - c[None], dim=2) - r[None]
            e = torch.relu(d.min(1).values - tol) / scale
            loss = (torch.relu(r) ** 3).sum() / scale**3 + mu * (e**2).sum()
            if constraint is not None:
                rad = torch.linalg.norm(c[:, :2], dim=1)
                near = (c[:, 0] > constraint["x_min"]).to(rad.dtype)
                viol = torch.relu(rad + r - constraint["max_radial"] + 1e-3) * near / scale
                loss = loss + 10 * mu * (viol**2).sum()
            loss.backward()
            return loss

        opt.step(closure)
    c = c.detach().numpy()
    r = np.abs(r.detach().numpy())
    return c, r


def constraint_violation(c, r, constraint):
    if constraint is None:
        return 0.0
    rad = np.linalg.norm(c[:, :2], axis=1)
    v = (rad + r - constraint["max_radial"])[c[:, 0] > constraint["x_min"]]
    return float(max(0.0, v.max())) if len(v) else 0.0


def fit_link(points, K, tol=FIT_TOL, constraint=None):
    inits = [init_slices(points, K)] + [init_kmeanspp(points, K, seed) for seed in (0, 1, 2)]
    best = None
    for c0, r0 in inits:
        c, r = optimise(points, c0, r0, tol, constraint)
        c = np.round(c, 4)
        r = repair(points, c, r, tol)
        r = np.ceil(r * 1e4) / 1e4
        vol = float((4 / 3 * math.pi * r**3).sum()) + 1e3 * constraint_violation(c, r, constraint)
        if best is None or vol < best[2]:
            best = (c, r, vol)
    c, r, _ = best
    # drop spheres that are redundant (the others already cover everything)
    keep = list(range(len(r)))
    for j in range(len(r)):
        rest = [i for i in keep if i != j]
        if rest and (excess(points, c[rest], r[rest]) <= tol + 1e-9).all():
            keep = rest
    c, r = c[keep], r[keep]
    order = np.lexsort((c[:, 2], c[:, 1], c[:, 0]))
    return c[order], r[order]


def write_toml(robot, spheres, stats):
    path = ROOT / "robots" / robot / "spheres.toml"
    lines = [
        f"# Collision spheres for {robot}, in each link's frame (metres).",
        f"# Generated by: python scripts/fit_spheres.py --robot {robot}",
        f"# Date: {datetime.date.today().isoformat()}",
        f"# Source meshes: robots/{robot}/meshes/*.stl placed with the URDF <collision> origins.",
        f"# Coverage tolerance: every mesh vertex v satisfies min_k(|v - c_k| - r_k) <= {COVER_TOL} m",
        f"# (fit enforces {FIT_TOL} m on vertices and on surface samples every ~{SAMPLE_SPACING} m).",
    ]
    if robot == "fanuc_m20ia20m":
        lines.append("# link_4 additionally covers the 20M forearm capsule p0 (0.271,0,0.004) p1 (0.862,-0.018,0.002) "
                     "r 0.106 (robots.md section 5).")
    lines.append("# Per link: count, max vertex excess [m], total volume [m^3]")
    for link, (n, ex, vol) in stats.items():
        lines.append(f"#   {link:20s} {n:3d}  {ex:+.4f}  {vol:.5f}")
    lines.append(f"# Total spheres: {sum(s[0] for s in stats.values())}")
    lines.append("")
    for link, (c, r) in spheres.items():
        for ci, ri in zip(c, r):
            lines += ["[[sphere]]", f'link = "{link}"',
                      f"center = [{ci[0]:.4f}, {ci[1]:.4f}, {ci[2]:.4f}]", f"radius = {ri:.4f}", ""]
    path.write_text("\n".join(lines))
    return path


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", required=True, choices=sorted(LINK_COUNTS))
    args = ap.parse_args(argv)
    torch.set_num_threads(max(1, torch.get_num_threads()))
    counts = LINK_COUNTS[args.robot]
    assert sum(counts.values()) <= MAX_SPHERES
    pts = link_points(args.robot)
    spheres, stats = {}, {}
    for link in counts:
        verts, allp = pts[link]
        cons = LINK_CONSTRAINTS.get(args.robot, {}).get(link)
        c, r = fit_link(allp, counts[link], constraint=cons)
        if cons is not None:
            print(f"  {link}: axis-clearance constraint violation = {constraint_violation(c, r, cons):.5f} m")
        ex = float(excess(verts, c, r).max())
        vol = float((4 / 3 * math.pi * r**3).sum())
        spheres[link], stats[link] = (c, r), (len(r), ex, vol)
        print(f"{link:20s} spheres={len(r):3d}  max_vertex_excess={ex:+.4f} m  "
              f"max_sample_excess={excess(allp, c, r).max():+.4f} m  volume={vol:.5f} m^3", flush=True)
    missing = set(pts) - set(counts)
    if missing:
        print("WARNING: links with meshes but no spheres:", missing, file=sys.stderr)
    total = sum(s[0] for s in stats.values())
    path = write_toml(args.robot, spheres, stats)
    print(f"total spheres={total}  max vertex excess={max(s[1] for s in stats.values()):+.4f} m  -> {path}")
    assert total <= MAX_SPHERES
    assert all(s[1] <= COVER_TOL for s in stats.values())


if __name__ == "__main__":
    main()
