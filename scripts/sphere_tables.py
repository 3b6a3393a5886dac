"""Markdown tables of the collision-sphere metrics, made from the ``spheres_report.json`` that
``scripts/fit_spheres.py`` writes next to every ``spheres.toml`` (no figure is typed by hand).

    python scripts/sphere_tables.py                 # print one table per robot / end effector
    python scripts/sphere_tables.py --update        # rewrite the <!-- table:spheres --> block of each README.md
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

ROBOTS = Path(__file__).resolve().parent.parent / "robots"


def reports() -> list[Path]:
    return sorted(ROBOTS.glob("*/spheres_report.json")) + sorted(ROBOTS.glob("end_effectors/*/spheres_report.json"))


def table(rep: dict) -> str:
    out = ["| link | spheres | coverage | max gap [mm] | p95 gap [mm] | p95 protrusion [mm] | max protrusion [mm] |",
           "|---|---|---|---|---|---|---|"]
    for name, m in rep["links"].items():
        out.append(f"| {name} | {m['spheres']} | {m['coverage'] * 100:.2f} % | {m['max_gap_mm']:.2f} | "
                   f"{m['p95_gap_mm']:.2f} | {m['p95_protrusion_mm']:.1f} | {m['max_protrusion_mm']:.1f} |")
    ee = rep["spheres_with_end_effector"] - rep["spheres"]
    total = f"**{rep['spheres']}**" + (f" (+ {ee} gripper = {rep['spheres_with_end_effector']})" if ee else "")
    out.append(f"| **total** | {total} | | | | | |")
    bound = rep["coverage_bound_m"]
    out.append("")
    out.append(f"Stated bound b = {bound * 1e3:g} mm (every surface point within b of its link's spheres; certified "
               f"for all links by the split at l = {rep['edge_m'] * 1e3:g} mm, h = {rep['h_m'] * 1e3:.2f} mm), "
               f"derived minimum clearance margin b + 5 mm = {rep['margin_min_m'] * 1e3:g} mm. "
               f"{rep['samples_per_link']:,} fresh samples per link (seed {rep['report_seed']}).")
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n", 1)[0].replace("\n", " "))
    ap.add_argument("--update", action="store_true",
                    help="rewrite the <!-- table:spheres --> block of the README.md beside each report instead of "
                         "printing the tables")
    update = ap.parse_args(argv).update
    for path in reports():
        rep = json.loads(path.read_text())
        t = table(rep)
        if not update:
            print(f"## {rep['name']}\n\n{t}\n")
            continue
        readme = path.parent / "README.md"
        text = readme.read_text()
        pat = re.compile(r"(<!-- table:spheres -->\n).*?(<!-- /table -->)", re.DOTALL)
        if not pat.search(text):
            print(f"{readme}: no <!-- table:spheres --> block, skipped", file=sys.stderr)
            continue
        readme.write_text(pat.sub(lambda m, t=t: m.group(1) + t + "\n" + m.group(2), text))
        print(f"updated {readme}")


if __name__ == "__main__":
    main()
