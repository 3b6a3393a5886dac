"""Smoke test of `jaxplan bench thesis` (jaxplan/bench/thesis/): 2 trials per configuration with short
time limits on the small session grid; JSON structure, tilt figures, figure and table files; the projected
constraint's analytic Jacobian against finite differences."""

import argparse
import json

import numpy as np

import jaxplan
from jaxplan.bench import thesis as bench_thesis
from jaxplan.bench.thesis.projected import host_chain, tool_down
from jaxplan.workspace import gripper_down


def test_tool_down_jacobian_matches_finite_differences(robot):
    """The projected peer's constraint (host NumPy FK) against the package's FK (`jaxplan.tool_pose`): its value, and
    its Jacobian against central differences, on every robot; zero on the gripper-down initial configuration."""
    chain = host_chain(robot)
    rng = np.random.default_rng(0)
    z = lambda x: np.asarray(jaxplan.tool_pose(robot, np.asarray(x, np.float32)[None]), np.float64)[0, :2, 2]  # noqa: E731
    for q in rng.uniform(robot.restrict_lower, robot.restrict_upper, (3, robot.dof)):
        f, J = tool_down(chain, q)
        assert f.shape == (2,) and J.shape == (2, robot.dof)
        np.testing.assert_allclose(f, z(q), atol=1e-5)
        eps = 1e-3
        Jn = np.stack([(z(q + eps * e) - z(q - eps * e)) / (2 * eps) for e in np.eye(robot.dof)], 1)
        np.testing.assert_allclose(J, Jn, atol=2e-3)
    f0, _ = tool_down(chain, np.asarray(robot.q_initial, np.float64))
    assert np.abs(f0).max() < 1e-5


def test_thesis_benchmark_smoke(ur10, small_grid, tmp_path):
    c = int(np.nonzero(small_grid.ok)[0][3])
    p = small_grid.poses[c, :3, 3].astype(float) + [0.02, -0.02, 0.03]
    T = gripper_down(p[None], np.array([0.6]))[0]
    out = tmp_path / "thesis.json"
    args = argparse.Namespace(trials=2, seed=0, targets=0, obstacles=10, json=out)
    fig = bench_thesis.run(args, grid=small_grid, time_limit=0.3, target=T, warm_up=False)
    json.dumps(fig)  # serialisable
    assert set(fig) >= {"configs", "thesis", "target", "command", "multi"}
    assert fig["multi"] is False and args.json == out
    assert list(fig["configs"]) == list(bench_thesis.CONFIGS)
    for name, cfg in fig["configs"].items():
        assert cfg["trials"] == 2, name
        assert cfg["paths_collision_free"] <= cfg["successes"] <= cfg["trials"], (name, cfg)
        for k in ("time_p50_s", "time_p25_s", "time_p75_s", "path_length_p50", "max_tilt_deg", "tilt_ok"):
            assert k in cfg, (name, k)
        if cfg["successes"]:
            assert cfg["time_p25_s"] <= cfg["time_p50_s"] <= cfg["time_p75_s"]
            assert np.isfinite(cfg["max_tilt_deg"]) and cfg["tilt_ok"] == (cfg["max_tilt_deg"] <= 1.0)
    # The methods that keep the tool vertical do so on every returned path.
    for name in ("precomputed", "constrained_by_construction"):
        cfg = fig["configs"][name]
        assert cfg["successes"] == 2, name
        assert cfg["max_tilt_deg"] <= 1.0 and cfg["paths_collision_free"] == 2
    assert (tmp_path / "thesis_fig5_2.png").stat().st_size > 1000
    table = (tmp_path / "thesis_table5_1.md").read_text()
    assert "| `precomputed` | 2/2 | 47 |" in table and "python scripts/benchmark.py thesis" in table
