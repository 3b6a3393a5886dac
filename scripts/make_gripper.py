"""Write an end effector's collision mesh from the ``[dimensions]`` of its ``end_effector.toml``.

    python scripts/make_gripper.py [--gripper robots/end_effectors/parallel_gripper]

The parallel gripper is an adapter cylinder on the flange, a housing box, and per side a jaw box and a
finger box, stacked along the mount frame's z axis (away from the flange) and drawn fully open. Each part is
a closed box/cylinder shell; the shells touch but are not merged (no mesh boolean), which the sphere fit and
coal treat like one solid. Deterministic: the same TOML gives the same bytes.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import trimesh

from jaxplan._toml import read_toml

ROOT = Path(__file__).resolve().parent.parent


@dataclasses.dataclass
class Args:
    gripper: Path = ROOT / "robots" / "end_effectors" / "parallel_gripper"
    """End effector directory (holds end_effector.toml)."""


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def parallel_gripper_mesh(dim: dict) -> tuple[trimesh.Trimesh, float]:
    """The mesh and the pad-centre height (TCP z) for the ``[dimensions]`` table."""
    ha, hb = dim["adapter_height"], dim["body"][2]
    bx, by, _ = dim["body"]
    jx, jy, jz = dim["jaw"]
    fx, fy, fz = dim["finger"]
    half = dim["opening"] / 2
    if not (0 < dim["pad_height"] <= fz and 0 < half and jx >= fx):
        raise ValueError("parallel gripper: need 0 < pad_height <= finger length, opening > 0, jaw x >= finger x")
    z1 = ha + hb          # housing bottom
    z2 = z1 + jz          # jaw bottom
    z3 = z2 + fz          # fingertips
    adapter = trimesh.creation.cylinder(radius=dim["adapter_diameter"] / 2, height=ha,
                                        sections=int(dim.get("cylinder_sections", 32)),
                                        transform=trimesh.transformations.translation_matrix([0, 0, ha / 2]))
    parts = [adapter, _box([-bx / 2, -by / 2, ha], [bx / 2, by / 2, z1])]
    for s in (1.0, -1.0):
        outer = half + fx
        xs = sorted([s * (outer - jx), s * outer])
        parts.append(_box([xs[0], -jy / 2, z1], [xs[1], jy / 2, z2]))
        xs = sorted([s * half, s * outer])
        parts.append(_box([xs[0], -fy / 2, z2], [xs[1], fy / 2, z3]))
    mesh = trimesh.util.concatenate(parts)
    return mesh, z3 - dim["pad_height"] / 2


def main(args: Args) -> int:
    cfg = read_toml(args.gripper / "end_effector.toml", "end effector")
    mesh, tcp_z = parallel_gripper_mesh(cfg["dimensions"])
    tcp = cfg["tcp"]["xyz"]
    if not (abs(tcp[0]) < 1e-12 and abs(tcp[1]) < 1e-12 and math.isclose(tcp[2], tcp_z, abs_tol=1e-9)):
        raise ValueError(f"[tcp] xyz {tcp} does not match the dimensions (pad centre at z = {tcp_z:.4f})")
    path = args.gripper / cfg["mesh"]
    mesh.export(path)
    lo, hi = mesh.bounds
    print(f"wrote {path}: {len(mesh.faces)} faces, bounds {np.round(lo, 4).tolist()} .. {np.round(hi, 4).tolist()}, "
          f"TCP z = {tcp_z:.4f} m")
    return 0


if __name__ == "__main__":
    from jaxplan.cli import run

    run(main, Args)
