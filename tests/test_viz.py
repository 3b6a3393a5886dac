"""The Rerun recording of a grid, read back with rerun's chunk reader: entities and point counts."""

import subprocess
import sys
from pathlib import Path

import numpy as np

from jaxplan.grid import STATUS
from jaxplan.viz import record_grid

ROOT = Path(__file__).resolve().parent.parent


def _entities(path):
    from rerun.chunk import RrdReader

    rows, points = {}, {}
    for ch in RrdReader(str(path)).store().stream():
        rows[ch.entity_path] = rows.get(ch.entity_path, 0) + ch.num_rows
        rb = ch.to_record_batch()
        if "Points3D:positions" in rb.schema.names:
            col = rb.column("Points3D:positions")
            points[ch.entity_path] = points.get(ch.entity_path, 0) + sum(len(x) for x in col.to_pylist() if x)
    return rows, points


def test_recording_has_robot_grid_and_trajectories(tmp_path, ur10, small_grid):
    out = record_grid(ur10, small_grid, tmp_path / "g.rrd", n_trajectories=3, animate=1)
    rows, points = _entities(out)
    for s, i in zip(STATUS, range(len(STATUS))):
        n = int((small_grid.status == i).sum())
        if n:
            assert points[f"/world/grid/{s}"] == n
    assert "/world/robot/upper_arm_link/mesh" in rows
    assert rows["/world/robot/forearm_link"] > 10  # animated on the step timeline
    traj = [e for e in rows if e.startswith("/world/trajectories/")]
    assert len(traj) == 6  # 3 cells x approach/retract
    assert not list(tmp_path.glob("*.tmp"))


def test_view_grid_script(tmp_path, small_grid):
    g = small_grid.save(tmp_path / "small")
    r = subprocess.run([sys.executable, str(ROOT / "scripts/view_grid.py"), str(g), "--trajectories", "2"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows, points = _entities(tmp_path / "small.rrd")
    assert points["/world/grid/ok"] == int(np.sum(small_grid.ok))
