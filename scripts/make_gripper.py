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
from jaxplan.errors import RobotDescriptionError, finite_number, finite_numbers, is_number, where

ROOT = Path(__file__).resolve().parent.parent


@dataclasses.dataclass
class Args:
    gripper: Path = ROOT / "robots" / "end_effectors" / "parallel_gripper"
    """End effector directory (holds end_effector.toml)."""


def _box(lo, hi) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


LENGTHS = ("adapter_diameter", "adapter_height", "opening", "pad_height")
"""The ``[dimensions]`` lengths of the parallel gripper [m] (each > 0)."""
BOXES = ("body", "jaw", "finger")
"""Its boxes: x, y, z sizes [m] (each > 0)."""
OPTIONAL = ("stroke_per_jaw", "cylinder_sections")


def gripper_dimensions(path: Path, table: object) -> dict:
    """The ``[dimensions]`` table of the end-effector file ``path``, checked (`LENGTHS`, `BOXES` required, positive
    numbers; ``cylinder_sections`` an integer >= 3): a `RobotDescriptionError` names the file, field and value."""
    if not isinstance(table, dict):
        raise RobotDescriptionError(f"{where(path, 'dimensions')}: expected a [dimensions] table, got {table!r}")
    for key in table:
        if key not in LENGTHS + BOXES + OPTIONAL:
            raise RobotDescriptionError(f"{where(path, 'dimensions.' + key)}: unknown key (known: "
                                        f"{', '.join(LENGTHS + BOXES + OPTIONAL)})")
    out = dict(table)
    for key in LENGTHS + BOXES:
        if key not in table:
            raise RobotDescriptionError(f"{where(path, 'dimensions')} lacks the key {key!r}")
        at = where(path, "dimensions." + key)
        v = finite_numbers(RobotDescriptionError, at, table[key], 3) if key in BOXES else \
            [finite_number(RobotDescriptionError, at, table[key])]
        if min(v) <= 0:
            raise RobotDescriptionError(f"{at} = {table[key]!r}: lengths must be > 0 [m]")
        out[key] = v if key in BOXES else v[0]
    if "stroke_per_jaw" in table:
        out["stroke_per_jaw"] = finite_number(RobotDescriptionError, where(path, "dimensions.stroke_per_jaw"),
                                              table["stroke_per_jaw"])
    n = table.get("cylinder_sections", 32)
    if not (is_number(n) and float(n).is_integer() and n >= 3):
        raise RobotDescriptionError(f"{where(path, 'dimensions.cylinder_sections')} = {n!r}: expected an integer >= 3")
    out["cylinder_sections"] = int(n)
    return out


def parallel_gripper_mesh(dim: dict) -> tuple[trimesh.Trimesh, float]:
    """The mesh and the pad-centre height (TCP z) for the ``[dimensions]`` table."""
    ha, hb = dim["adapter_height"], dim["body"][2]
    bx, by, _ = dim["body"]
    jx, jy, jz = dim["jaw"]
    fx, fy, fz = dim["finger"]
    half = dim["opening"] / 2
    if not (0 < dim["pad_height"] <= fz and 0 < half and jx >= fx):
        raise RobotDescriptionError(f"parallel gripper [dimensions]: need 0 < pad_height <= finger z and jaw x >= "
                                    f"finger x, got pad_height {dim['pad_height']}, finger {dim['finger']}, jaw "
                                    f"{dim['jaw']}")
    z1 = ha + hb          # housing bottom
    z2 = z1 + jz          # jaw bottom
    z3 = z2 + fz          # fingertips
    adapter = trimesh.creation.cylinder(radius=dim["adapter_diameter"] / 2, height=ha,
                                        sections=dim["cylinder_sections"],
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
    file = args.gripper / "end_effector.toml"
    cfg = read_toml(file, "end effector", RobotDescriptionError)
    mesh, tcp_z = parallel_gripper_mesh(gripper_dimensions(file, cfg.get("dimensions")))
    tcp = finite_numbers(RobotDescriptionError, where(file, "tcp.xyz"), cfg.get("tcp", {}).get("xyz"), 3)
    if not (abs(tcp[0]) < 1e-12 and abs(tcp[1]) < 1e-12 and math.isclose(tcp[2], tcp_z, abs_tol=1e-9)):
        raise RobotDescriptionError(f"{where(file, 'tcp.xyz')} = {tcp}: does not match the dimensions (pad centre "
                                    f"at [0, 0, {tcp_z:.4f}])")
    if not isinstance(cfg.get("mesh"), str):
        raise RobotDescriptionError(f"{where(file, 'mesh')} = {cfg.get('mesh')!r}: expected a file name")
    path = args.gripper / cfg["mesh"]
    mesh.export(path)
    lo, hi = mesh.bounds
    print(f"wrote {path}: {len(mesh.faces)} faces, bounds {np.round(lo, 4).tolist()} .. {np.round(hi, 4).tolist()}, "
          f"TCP z = {tcp_z:.4f} m")
    return 0


if __name__ == "__main__":
    from jaxplan.cli import run

    run(main, Args)
