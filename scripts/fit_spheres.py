"""Fit collision spheres that provably cover every surface point of each link mesh, and report their quality.

    python scripts/fit_spheres.py --robot ur10                      # or fanuc_m20ia20m, or any robots/<dir>
    python scripts/fit_spheres.py --robot robots/end_effectors/parallel_gripper
    python scripts/fit_spheres.py --robot ur10 --report-only --json /tmp/ur10.json   # metrics, no refit

Writes ``<dir>/spheres.toml`` (``[[sphere]]`` tables in each link's frame, plus ``coverage_bound_m``) and
``<dir>/spheres_report.json`` (the metrics below; ``scripts/sphere_tables.py`` turns it into README tables).
Deterministic (fixed seeds, numpy/scipy/coal on the CPU); a whole robot takes 6-9 min on 2 busy cores.

Guarantee (checked before anything is written). Every mesh triangle is split by longest-edge bisection until
each edge is <= ``edge`` (l, default 3 mm); every surface point is then within h = l/sqrt(3) of a vertex of
the split (proof: `sphere_geometry.COVER_FACTOR`). The fit makes every such vertex v lie inside some sphere
with depth ``r_k - |v - c_k| >= h - b``, so every surface point x satisfies ``|x - c_k| <= r_k + b``: the
surface is inside the union grown by b, the stated bound (``coverage_bound_m``, default b = 0: inside the
union itself). The clearance margin the sphere model needs is derived from it: ``margin >= b + 5 mm``
(`MARGIN_ALLOWANCE`: for the meshes' own deviation from the real castings); the planner's default 1 cm
exceeds it for both shipped robots.

Fit, per link (link frame, metres):
  1. Candidate centres: area-uniform surface samples moved along the face normal by 2 mm ... half the link
     size (geometric steps), kept if inside the mesh (generalized winding number); each has an inner
     distance d(c) to the surface (coal).
  2. Budget: for a protrusion level e, a sphere at candidate c gets r = d(c) + e, which cannot stick out of
     the mesh by more than e (the signed distance is 1-Lipschitz). Greedy set cover of a coarse split of the
     surface with such spheres gives the count n_link(e). One e for all links is found by bisection so that
     sum n_link(e) fills the budget: ``total`` (64) minus the end effector's spheres minus fixed per-link
     budgets. So links get spheres in proportion to how hard they are to cover tightly.
  3. Refinement (scipy L-BFGS-B, from the greedy covers for n, n+1 and n+2 spheres): minimise the
     area-weighted mean-square distance of the union's boundary (48 fixed directions per sphere, those
     inside no other sphere) to the mesh surface, + mu * sum_v max(0, h - b - depth(v))^2 over a medium
     split (plus the fine points a first round misses), for increasing mu.
  4. Repair on the fine split (grow the sphere that needs the least growth until every vertex has its
     depth), shrink each sphere to what the others leave uncovered (dropping spheres nothing needs), round
     centres to 0.1 mm and radii up to 0.1 mm, repair again, and verify. Of the finished greedy cover and
     the refined solutions with <= n spheres, the one with the smallest p95 protrusion (fit-seed samples)
     is kept. Budget that shrinking freed goes, one sphere at a time, to the link with the largest p95
     protrusion while that lowers it.

Metrics (`sphere_geometry.link_metrics`, cuRobo's definitions; N = 20,000 fresh samples per link, seed
independent of the fit):
  coverage            share of area-uniform mesh-surface samples inside the union of the link's spheres;
  max / p95 gap       distance to the union of the uncovered samples [mm] (0 if none);
  p95 protrusion      95th percentile over area-uniform samples of the union's boundary of
                      max(0, signed distance to the mesh) [mm] (exact closest point, winding-number sign);
  spheres             count.

Optional fit settings: a ``[sphere_fit]`` table in robot.toml / end_effector.toml (the robot loader ignores
it), e.g. ::

    [sphere_fit]
    total = 64                                   # spheres of the robot INCLUDING its end effector
    end_effector = "../end_effectors/parallel_gripper"   # its spheres count against `total`
    budget = { link_1 = 6 }                      # fixed counts for some links; the rest share the remainder
    edge = 0.003                                 # l [m]
    bound = 0.0                                  # b [m]
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import trimesh
from scipy.optimize import minimize
from jaxplan.errors import InvalidInput, RobotDescriptionError
from sphere_geometry import (
    COVER_FACTOR,
    MeshQuery,
    Part,
    certificate_points,
    link_metrics,
    load_part,
    read_spheres,
    resolve_part,
    sample_surface,
    sample_union_surface,
    union_excess,
    winding_number,
)

TOTAL = 64
EDGE = 0.003
BOUND = 0.0
MARGIN_ALLOWANCE = 0.005
COARSE_POINTS = 6000  # greedy cover / budget split
MEDIUM_POINTS = 8000  # L-BFGS refinement
CANDIDATE_SAMPLES = 1200
FIT_SEED = 12345
REPORT_SEED = 987654  # independent of the fit
ROUND = 1e-4
POWER = 2  # exponent of the boundary-distance term of the refinement
MAX_EXTRA = 4  # refits that hand unused budget to the worst link
TOL = 1e-7  # depth kept above the requirement inside the fit (floating-point rounding)


@dataclasses.dataclass
class Args:
    robot: str
    """Robot or end-effector directory, or a name in robots/ (``ur10``, ``parallel_gripper``)."""
    report_only: bool = False
    """Compute the metrics of the shipped spheres file; do not refit."""
    json: Path | None = None
    """Where to write the report (default: <dir>/spheres_report.json)."""
    samples: int = 20000
    """Fresh surface samples per link for the metrics."""
    edge: float | None = None
    """Longest edge l of the certificate split [m] (default: [sphere_fit] edge, else 0.003)."""
    bound: float | None = None
    """Stated coverage bound b [m] (default: [sphere_fit] bound, else 0)."""


# --------------------------------------------------------------------------------------------------
# One link


def _fibonacci(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    th = np.arccos(1 - 2 * k / n)
    ph = math.pi * (1 + math.sqrt(5.0)) * k
    return np.stack([np.cos(ph) * np.sin(th), np.sin(ph) * np.sin(th), np.cos(th)], 1)


_DIRS = _fibonacci(48)


def _distances(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``(len(a), len(b))`` Euclidean distances (expanded form, one matrix product)."""
    d2 = (a * a).sum(1)[:, None] + (b * b).sum(1)[None] - 2.0 * (a @ b.T)
    return np.sqrt(np.maximum(d2, 0.0))


def _split_with_about(mesh: trimesh.Trimesh, n: int, edge: float, n_edge: int) -> np.ndarray:
    """A certificate split with about ``n`` points (the count scales like 1 / edge^2)."""
    if n_edge <= n:
        return certificate_points(mesh, edge)
    e = edge * math.sqrt(n_edge / n)
    for _ in range(5):
        pts = certificate_points(mesh, e)
        if 0.7 * n <= len(pts) <= 1.3 * n:
            break
        e = max(edge, e * math.sqrt(len(pts) / n))
    return pts


class LinkFit:
    """Point sets, candidates and the fitting steps of one link mesh."""

    def __init__(self, name: str, mesh: trimesh.Trimesh, edge: float, bound: float, seed: int):
        self.name, self.mesh = name, mesh
        self.query = MeshQuery(mesh)
        self.need = COVER_FACTOR * edge - bound  # required depth of every certificate point
        self.fine = certificate_points(mesh, edge)
        self.coarse = _split_with_about(mesh, COARSE_POINTS, edge, len(self.fine))
        self.medium = _split_with_about(mesh, MEDIUM_POINTS, edge, len(self.fine))
        self.rng = np.random.default_rng(seed)
        self._candidates()
        self._counts: dict[float, tuple[int, list[int]]] = {}
        self._eps: dict[int, float] = {}

    def _candidates(self) -> None:
        s, n = sample_surface(self.mesh, CANDIDATE_SAMPLES, self.rng)
        size = float(np.ptp(self.mesh.vertices, axis=0).max())
        depths = 0.002 * 1.3 ** np.arange(40)
        depths = depths[depths <= 0.5 * size]
        c = np.concatenate([s[None] + sg * depths[:, None, None] * n[None] for sg in (-1.0, 1.0)]).reshape(-1, 3)
        q = max(0.002, size / 80)
        _, keep = np.unique(np.floor(c / q).astype(np.int64), axis=0, return_index=True)
        c = c[np.sort(keep)]
        c = c[np.abs(winding_number(c, self.query.triangles)) >= 0.5]
        d, _ = self.query.closest(c)
        ok = d > 1e-4
        self.cand, self.cand_d = c[ok], d[ok]
        self.D = _distances(self.cand, self.coarse).astype(np.float32)

    def greedy(self, eps: float, cap: int = 64) -> tuple[int, list[int]]:
        """(count, candidate indices) of the greedy cover of the coarse points at protrusion level ``eps``;
        count = a large number if ``eps`` cannot cover them within ``cap`` spheres."""
        key = round(eps, 7)
        if key in self._counts:
            return self._counts[key]
        thr = (self.cand_d + eps - self.need).astype(np.float32)
        A = (self.D <= thr[:, None]).astype(np.float32)
        if not A.any(0).all():
            out = (10_000, [])
        else:
            unc = np.ones(A.shape[1], np.float32)
            chosen: list[int] = []
            while unc.any() and len(chosen) < cap:
                m = int(np.argmax(A @ unc))
                chosen.append(m)
                unc[A[m] > 0] = 0.0
            out = (len(chosen), chosen) if not unc.any() else (10_000, [])
        self._counts[key] = out
        return out

    def eps_for(self, k: int) -> float:
        """Smallest protrusion level whose greedy cover needs <= k spheres."""
        if k not in self._eps:
            lo, hi = self.need, float(np.ptp(self.mesh.vertices, axis=0).max())
            for _ in range(20):
                mid = 0.5 * (lo + hi)
                lo, hi = (lo, mid) if self.greedy(mid)[0] <= k else (mid, hi)
            self._eps[k] = hi
        return self._eps[k]

    def clusters(self, K: int, seed: int = 0, iters: int = 15) -> tuple[np.ndarray, np.ndarray]:
        """K spheres by minimax-protrusion clustering of the coarse points: k-means++ seeds, then alternately
        (a) each cluster's centre = the candidate minimising (max distance to the cluster's points - d(c)),
        i.e. the protrusion bound of the sphere that covers the cluster, and (b) each point joins the sphere
        it lies deepest in."""
        rng = np.random.default_rng(seed)
        P = self.coarse
        seeds = [int(rng.integers(len(P)))]
        d2 = ((P - P[seeds[0]]) ** 2).sum(1)
        for _ in range(K - 1):
            seeds.append(int(rng.choice(len(P), p=d2 / d2.sum())))
            d2 = np.minimum(d2, ((P - P[seeds[-1]]) ** 2).sum(1))
        lab = _distances(P, P[seeds]).argmin(1)
        D = self.D
        for _ in range(iters):
            m_of = np.empty(K, np.int64)
            for k in range(K):
                pts = np.nonzero(lab == k)[0]
                if not len(pts):
                    pts = np.array([int(rng.integers(len(P)))])
                m_of[k] = int(np.argmin(D[:, pts].max(1) - self.cand_d))
            c = self.cand[m_of]
            r = np.array([D[m_of[k], lab == k].max() if (lab == k).any() else 0.0 for k in range(K)]) + self.need
            new = (r[None] - _distances(P, c)).argmax(1)
            if np.array_equal(new, lab):
                break
            lab = new
        return c, r

    # ---- continuous refinement
    def _sd(self, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d, q = self.query.closest(c)
        s = np.where(np.abs(winding_number(c, self.query.triangles)) >= 0.5, -1.0, 1.0)
        g = (c - q) / np.maximum(d, 1e-12)[:, None] * s[:, None]
        return s * d, g

    def refine(self, c0: np.ndarray, r0: np.ndarray, stages=(10.0, 100.0, 1000.0),
               P: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """L-BFGS-B on  sum_kj r_k^2 [x_kj exposed] dist(x_kj, mesh)^2  +  mu * sum_p max(0, need - depth_p)^2.

        x_kj = c_k + r_k d_j are fixed-direction samples of each sphere's surface; "exposed" = inside no
        other sphere (the mask is held fixed per evaluation), so the first term is a discretised mean-square
        distance of the union's boundary to the mesh surface: protrusion outside, and holes of the union inside the mesh are pushed out too. The second
        term is the coverage requirement on the medium split (plus the fine points it misses).
        """
        P = self.medium if P is None else P
        K = len(r0)
        J = len(_DIRS)
        need = self.need + 2e-4
        scale = float(np.ptp(self.mesh.vertices, axis=0).max())
        idx = np.arange(len(P))
        own = np.repeat(np.arange(K), J)

        def f(x, mu):
            c, r = x[: 3 * K].reshape(K, 3), x[3 * K:]
            dist = _distances(P, c)
            depth = r[None] - dist
            k = depth.argmax(1)
            dk = dist[idx, k]
            g = np.maximum(need - (r[k] - dk), 0.0)
            # union-boundary samples
            X = (c[:, None, :] + r[:, None, None] * _DIRS[None]).reshape(-1, 3)
            ex = _distances(X, c) - r[None]
            ex[np.arange(len(X)), own] = np.inf
            exposed = ex.min(1) > 0
            dq, q = self.query.closest(X)
            w = (r[own] ** 2) * exposed
            J1 = (w * dq**POWER).sum() * scale ** (2 - POWER)
            gx = POWER * (w * dq ** (POWER - 1))[:, None] * (X - q) / np.maximum(dq, 1e-12)[:, None]  # d J1 / d X
            gx *= scale ** (2 - POWER)
            gc = gx.reshape(K, J, 3).sum(1)
            gr = (gx.reshape(K, J, 3) * _DIRS[None]).sum((1, 2)) + np.bincount(
                own, weights=2 * r[own] * exposed * dq**POWER * scale ** (2 - POWER), minlength=K)
            # coverage
            gw = 2 * mu * g
            unit = (P - c[k]) / np.maximum(dk, 1e-12)[:, None]
            gr = gr - np.bincount(k, weights=gw, minlength=K)
            for a in range(3):
                gc[:, a] -= np.bincount(k, weights=gw * unit[:, a], minlength=K)
            Jt = J1 + mu * (g**2).sum()
            return Jt / scale**4, np.concatenate([gc.ravel(), gr]) / scale**4

        x = np.concatenate([c0.ravel(), r0])
        bounds = [(None, None)] * (3 * K) + [(1e-3, None)] * K
        base = float((r0**2).sum()) * J / len(self.medium)
        for mu in stages:
            x = minimize(f, x, args=(mu * base,), jac=True, method="L-BFGS-B", bounds=bounds,
                         options={"maxiter": 80, "maxcor": 20}).x
        return x[: 3 * K].reshape(K, 3), x[3 * K:]

    # ---- exact coverage on the fine points
    def _depth(self, c: np.ndarray, r: np.ndarray, P: np.ndarray | None = None) -> np.ndarray:
        P = self.fine if P is None else P
        return -union_excess(P, c, r)

    def repair(self, c: np.ndarray, r: np.ndarray) -> np.ndarray:
        """Grow radii until every fine point has depth >= need + TOL (each point by its cheapest sphere)."""
        r = r.copy()
        P = self.fine
        step = max(1, 4_000_000 // len(r))
        for s in range(0, len(P), step):
            p = P[s:s + step]
            dist = np.linalg.norm(p[:, None] - c[None], axis=2)
            k = (r[None] - dist).argmax(1)
            req = dist[np.arange(len(p)), k] + self.need + TOL
            np.maximum.at(r, k, req)
        return r

    def shrink(self, c: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Each sphere in turn (largest first) down to what the others leave; spheres nothing needs go."""
        r = r.copy()
        P = self.fine
        dist = np.linalg.norm(P[:, None] - c[None], axis=2).astype(np.float64)
        alive = np.ones(len(r), bool)
        for k in np.argsort(-r, kind="stable"):
            others = np.where(alive, r, -np.inf)
            others[k] = -np.inf
            dep = (others[None] - dist).max(1)
            mine = dep < self.need + TOL / 2
            if not mine.any():
                alive[k] = False
                continue
            r[k] = (dist[mine, k] + self.need + TOL).max()
        return c[alive], r[alive]

    def finish(self, c: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = self.repair(c, r)
        c, r = self.shrink(c, r)
        c = np.round(c / ROUND) * ROUND
        r = self.repair(c, r)
        r = np.ceil(r / ROUND - 1e-9) * ROUND
        r = np.round(r, 4)
        c = np.round(c, 4)
        assert self._depth(c, r).min() >= self.need - 1e-12, self.name
        order = np.lexsort((c[:, 2], c[:, 1], c[:, 0]))
        return c[order], r[order]

    def protrusion_p95(self, c: np.ndarray, r: np.ndarray, n: int = 3000) -> float:
        u = sample_union_surface(c, r, n, np.random.default_rng(FIT_SEED + 1))
        return float(np.percentile(np.maximum(self.query.signed(u), 0.0), 95))

    def _refined(self, c0: np.ndarray, r0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        c, r = self.refine(c0, r0)
        miss = self.fine[self._depth(c, r) < self.need + 1e-4]
        if len(miss):  # the fine points the refined spheres miss join the medium ones for one more round
            P = np.concatenate([self.medium, miss[:: max(1, len(miss) // 5000)]])
            c, r = self.refine(c, r, stages=(1000.0,), P=P)
        return self.finish(c, r)

    def fit(self, n: int, starts: int = 3) -> tuple[np.ndarray, np.ndarray, dict]:
        """At most ``n`` spheres: the greedy cover for n (finished as is, and refined) and the refined greedy
        covers for n+1 .. n+starts-1 (refinement and shrinking often drop a sphere); the smallest p95
        protrusion on fit-seed samples among those with <= n spheres wins."""
        results = {}
        for k in range(n, n + starts):
            eps = self.eps_for(k)
            _, chosen = self.greedy(eps)
            c0, r0 = self.cand[chosen], self.cand_d[chosen] + eps
            if k == n:
                c, r = self.finish(c0, r0)
                results["greedy"] = (c, r, self.protrusion_p95(c, r))
            c, r = self._refined(c0, r0)
            if len(r) <= n:
                results[f"refined_{k}"] = (c, r, self.protrusion_p95(c, r))
        best = min(results, key=lambda k: (results[k][2], len(results[k][1])))
        c, r, p = results[best]
        info = {"chosen": best, "target": n, "spheres": len(r), "p95_fit_mm": p * 1e3,
                "p95_fit_all_mm": {k: round(v[2] * 1e3, 2) for k, v in results.items()}}
        return c, r, info


# --------------------------------------------------------------------------------------------------
# A part (robot or end effector)


def _settings(part: Part, args: Args) -> tuple[float, float, int, dict[str, int], int]:
    s = part.settings
    edge = args.edge if args.edge is not None else s.get("edge", EDGE)  # (the table's: `fit_settings` checked them)
    bound = args.bound if args.bound is not None else s.get("bound", BOUND)
    if not (edge > 0 and bound >= 0):
        raise InvalidInput(f"need --edge > 0 and --bound >= 0, got --edge {edge}, --bound {bound}")
    total = s.get("total", TOTAL)
    fixed = s.get("budget", {})
    for k in fixed:
        if k not in part.meshes:
            raise RobotDescriptionError(f"{part.name}: [sphere_fit] budget names {k!r}, not a link with a mesh "
                                        f"{sorted(part.meshes)}")
    ee = 0
    if "end_effector" in s:
        ee_dir = resolve_part(part.directory / s["end_effector"])
        ee_part = load_part(ee_dir)
        if ee_part.spheres_path.is_file():
            ee = sum(len(r) for _, r in read_spheres(ee_part.spheres_path)[0].values())
        else:
            ee = int(ee_part.settings.get("total", 0))
    return edge, bound, total, fixed, ee


def fit_part(part: Part, args: Args) -> tuple[dict, dict]:
    edge, bound, total, fixed, ee = _settings(part, args)
    free = total - ee - sum(fixed.values())
    shared = [n for n in part.meshes if n not in fixed]
    if free < len(shared):  # (before the certificate sets: those take a while)
        raise RobotDescriptionError(f"{part.name}: [sphere_fit] total {total} leaves {free} spheres for "
                                    f"{len(shared)} links")
    t0 = time.time()
    links = {name: LinkFit(name, m, edge, bound, FIT_SEED + i) for i, (name, m) in enumerate(part.meshes.items())}
    print(f"{part.name}: {len(links)} links, certificate points "
          f"{sum(len(L.fine) for L in links.values()):,} (edge {edge * 1e3:.1f} mm, h {COVER_FACTOR * edge * 1e3:.2f} mm, "
          f"bound {bound * 1e3:.1f} mm), budget {total} - end effector {ee} = {total - ee}  [{time.time() - t0:.0f} s]",
          flush=True)
    # one protrusion level for the links without a fixed count
    lo, hi = 0.0, max(float(np.ptp(links[n].mesh.vertices, axis=0).max()) for n in shared) if shared else 0.0
    if shared:
        for _ in range(20):
            mid = 0.5 * (lo + hi)
            n = sum(links[k].greedy(mid)[0] for k in shared)
            lo, hi = (lo, mid) if n <= free else (mid, hi)
    target = {k: links[k].greedy(hi)[0] for k in shared} | dict(fixed)
    spheres, info = {}, {}
    for name, L in links.items():
        c, r, inf = L.fit(target[name])
        spheres[name], info[name] = (c, r), inf
        _progress(name, inf, t0)
    # Refinement and shrinking can leave budget unused: hand it, one sphere at a time, to the shared link with
    # the largest p95 protrusion, as long as that lowers it (at most MAX_EXTRA refits).
    open_links = set(shared)
    for _ in range(MAX_EXTRA):
        used = sum(len(spheres[k][1]) for k in shared)
        if used >= free or not open_links:
            break
        name = max(open_links, key=lambda k: info[k]["p95_fit_mm"])
        n_new = min(len(spheres[name][1]) + free - used, target[name] + 1)
        c, r, inf = links[name].fit(n_new)
        if inf["p95_fit_mm"] >= info[name]["p95_fit_mm"]:
            open_links.discard(name)
            print(f"  {name:20s} with up to {n_new}: p95 {inf['p95_fit_mm']:.1f} mm, not better", flush=True)
            continue
        target[name] = n_new
        spheres[name], info[name] = (c, r), inf
        _progress(name, inf, t0)
    n = sum(len(r) for _, r in spheres.values())
    if n + ee > total:
        raise ValueError(f"{part.name}: {n} spheres + {ee} end effector > budget {total}")
    settings = {"edge_m": edge, "bound_m": bound, "total_budget": total, "end_effector_spheres": ee,
                "fixed_budgets": fixed, "fit_seconds": round(time.time() - t0, 1)}
    return spheres, {"settings": settings, "fit": info}


def _progress(name: str, inf: dict, t0: float) -> None:
    print(f"  {name:20s} spheres {inf['spheres']:3d} of {inf['target']:2d}, p95 protrusion (fit samples) "
          f"{inf['p95_fit_mm']:.1f} mm from {inf['chosen']} {inf['p95_fit_all_mm']}  [{time.time() - t0:.0f} s]",
          flush=True)


def write_spheres(part: Part, spheres: dict, bound: float, edge: float) -> None:
    lines = [
        f"# Collision spheres for {part.name}, in each link's frame (metres).",
        f"# Generated by: python scripts/fit_spheres.py --robot {_rel(part.directory)}   (method: that script's docstring)",
        "# Guarantee: every point of every link's collision mesh surface lies within coverage_bound_m of the",
        f"# union of that link's spheres (certificate: all triangles split to edges <= {edge * 1e3:g} mm, every split",
        f"# vertex inside a sphere with depth >= {COVER_FACTOR * edge * 1e3:.3f} mm - coverage_bound_m). Clearance margin",
        f"# needed: coverage_bound_m + {MARGIN_ALLOWANCE * 1e3:g} mm. Metrics: spheres_report.json.",
        "# Per link: spheres",
    ]
    for link, (_, r) in spheres.items():
        lines.append(f"#   {link:20s} {len(r):3d}")
    lines += [f"# Total spheres: {sum(len(r) for _, r in spheres.values())}", "", f"coverage_bound_m = {bound!r}", ""]
    for link, (c, r) in spheres.items():
        for ci, ri in zip(c, r):
            lines += ["[[sphere]]", f'link = "{link}"', f"center = [{ci[0]:.4f}, {ci[1]:.4f}, {ci[2]:.4f}]",
                      f"radius = {ri:.4f}", ""]
    part.spheres_path.write_text("\n".join(lines))


def _rel(p: Path) -> str:
    try:
        return str(p.resolve().relative_to(Path(__file__).resolve().parent.parent))
    except ValueError:
        return str(p)


def report(part: Part, spheres: dict, bound: float | None, edge: float, samples: int, extra: dict) -> dict:
    """Metrics of every link from fresh samples, and the certificate check at ``edge``."""
    links = {}
    for i, (name, mesh) in enumerate(part.meshes.items()):
        if name not in spheres:
            links[name] = {"spheres": 0, "coverage": 0.0}
            continue
        c, r = spheres[name]
        m = link_metrics(mesh, c, r, samples, REPORT_SEED + i)
        cert = certificate_points(mesh, edge)
        depth = -union_excess(cert, c, r)
        # every surface point is within (h - min depth) of the union: the certified bound of this link
        m["certified_bound_mm"] = float(max(0.0, COVER_FACTOR * edge - depth.min()) * 1e3)
        m["certificate_points"] = len(cert)
        m["mesh"] = part.mesh_files[name]
        links[name] = m
    n = sum(len(r) for _, r in spheres.values())
    ee = extra.get("settings", {}).get("end_effector_spheres", 0)
    certified = max(v.get("certified_bound_mm", math.inf) for v in links.values()) / 1e3
    out = {
        "name": part.name,
        "kind": part.kind,
        "spheres_file": _rel(part.spheres_path),
        "coverage_bound_m": bound,
        "certified_bound_m": certified,
        "bound_holds": bound is not None and certified <= bound + 1e-12,
        "margin_min_m": (bound if bound is not None else certified) + MARGIN_ALLOWANCE,
        "edge_m": edge,
        "h_m": COVER_FACTOR * edge,
        "samples_per_link": samples,
        "report_seed": REPORT_SEED,
        "spheres": n,
        "spheres_with_end_effector": n + ee,
        "links": links,
        **extra,
    }
    return out


def main(args: Args) -> int:
    part = load_part(args.robot)
    edge, bound, *_ = _settings(part, args)
    if args.report_only:
        if not part.spheres_path.is_file():
            raise RobotDescriptionError(f"no sphere file {str(part.spheres_path)!r} to report on")
        spheres, file_bound = read_spheres(part.spheres_path)
        _, _, _, _, ee = _settings(part, args)
        rep = report(part, spheres, file_bound, edge, args.samples,
                     {"settings": {"end_effector_spheres": ee, "report_only": True}})
    else:
        spheres, extra = fit_part(part, args)
        write_spheres(part, spheres, bound, edge)
        print(f"wrote {part.spheres_path}")
        rep = report(part, spheres, bound, edge, args.samples, extra)
        if not rep["bound_holds"]:
            raise RuntimeError(f"certificate failed: bound {rep['certified_bound_m']} > {bound}")
    path = args.json or part.directory / "spheres_report.json"
    path.write_text(json.dumps(rep, indent=1) + "\n")
    print(f"wrote {path}")
    print(f"{'link':20s} {'n':>3s} {'coverage':>9s} {'max gap':>8s} {'p95 gap':>8s} {'p95 prot':>9s} {'cert. bound':>11s}")
    for name, m in rep["links"].items():
        print(f"{name:20s} {m['spheres']:3d} {m['coverage'] * 100:8.2f}% {m.get('max_gap_mm', 0):6.2f}mm "
              f"{m.get('p95_gap_mm', 0):6.2f}mm {m.get('p95_protrusion_mm', 0):7.1f}mm {m.get('certified_bound_mm', 0):9.2f}mm")
    print(f"total {rep['spheres']} (+ end effector: {rep['spheres_with_end_effector']}), stated bound "
          f"{rep['coverage_bound_m']}, certified {rep['certified_bound_m']:.4g} m, margin >= {rep['margin_min_m']:.4f} m")
    return 0


if __name__ == "__main__":
    from jaxplan.cli import run

    sys.setrecursionlimit(10000)
    run(main, Args)
