"""The package people install: the wheel carries every robot file and every module, installs into a fresh
virtual environment (non-editable, from the local wheel plus the registries), and from a directory outside
the checkout its ``jaxplan`` command computes a small grid and the library API plans a pick on it; the
build and the installs print no deprecation warning; an editable install finds the same robots.

Set ``JAXPLAN_SKIP_PACKAGE_TEST=1`` to skip the wheel test (it builds and installs, a few minutes the first
time on a machine, when pip's cache is empty). The fast checks here run always.
"""

import json
import os
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
JOBS = ("grid", "view", "pick-demo", "bench", "setup")
NOT_BUILT = {".git", ".venv", "build", "grids", "out", "benchmarks", ".jax_cache", ".pytest_cache"}
"""Top-level entries of the checkout that the build does not need (copied without them)."""
DEPRECATION = ("deprecat", "SetuptoolsDeprecationWarning", "BuildBackendWarning", "SetuptoolsWarning")


def _files(d: Path) -> set[str]:
    return {p.relative_to(d).as_posix() for p in d.rglob("*") if p.is_file() and "__pycache__" not in p.parts}


def _env() -> dict:
    """The environment of the installed package's processes: not this checkout (no PYTHONPATH), CPU JAX, the
    checkout's compilation cache (compiled code does not depend on where jaxplan is installed)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["JAX_PLATFORMS"] = "cpu"
    env.setdefault("JAX_COMPILATION_CACHE_DIR", str(ROOT / ".jax_cache"))
    return env


def _run(cmd, cwd: Path, timeout: float = 900) -> subprocess.CompletedProcess:
    r = subprocess.run([str(c) for c in cmd], cwd=cwd, env=_env(), capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))} -> {r.returncode}\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


def _no_deprecation(r: subprocess.CompletedProcess, what: str) -> None:
    out = r.stdout + r.stderr
    bad = [line for line in out.splitlines() if any(w.lower() in line.lower() for w in DEPRECATION)]
    assert not bad, f"{what} warns:\n" + "\n".join(bad)


# ------------------------------------------------------------------------------------------ fast checks


def test_pyproject_lists_every_package():
    """`[tool.setuptools] packages` is explicit (robots/ is mapped into the package): a new package of
    jaxplan/ must be listed, or the wheel would silently lack it."""
    conf = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "jaxplan").rglob("__init__.py")}
    listed = set(conf["packages"]) - {"jaxplan.robots"}
    assert listed == on_disk, f"add to / remove from pyproject.toml [tool.setuptools] packages: {on_disk ^ listed}"
    assert conf["package-dir"] == {"jaxplan.robots": "robots"}


def test_command_lists_the_jobs_and_rejects_bad_input(tmp_path):
    """``python -m jaxplan`` is the console script ``jaxplan``: its help lists every job; bad input is one
    ``error:`` line and exit 2, before any work."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    r = subprocess.run([sys.executable, "-m", "jaxplan", "--help"], cwd=tmp_path, env=env, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    for job in JOBS:
        assert job in r.stdout, (job, r.stdout)
    r = subprocess.run([sys.executable, "-m", "jaxplan", "grid", "--robot", "ur10", "--step-xy", "0", "--out",
                        str(tmp_path / "g")], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert r.stderr.startswith("error: ") and "step_xy must be > 0, got 0.0" in r.stderr
    assert not (tmp_path / "g").exists()


def test_scripts_run_the_commands_code():
    """Each job's script is a thin wrapper around the module of `jaxplan.commands`."""
    from jaxplan.commands import COMMANDS

    scripts = {"grid": "compute_grid.py", "view": "view_grid.py", "pick-demo": "pick_demo.py", "bench": "benchmark.py",
               "setup": "setup_cell.py"}
    assert set(scripts) == set(COMMANDS) >= set(JOBS)
    for job, script in scripts.items():
        text = (ROOT / "scripts" / script).read_text()
        assert f"from {COMMANDS[job]} import" in text and "run(main, Args" in text, script
        assert len(text.splitlines()) <= 12, f"{script} is more than a wrapper"


def test_robots_dir_is_the_package_data_or_the_checkout(monkeypatch, tmp_path):
    from jaxplan.description import available_robots, robots_dir

    monkeypatch.delenv("JAXPLAN_ROBOTS", raising=False)
    assert robots_dir() == ROOT / "robots"  # a checkout: no jaxplan/robots, the top-level robots/
    assert set(available_robots()) == {p.parent.name for p in (ROOT / "robots").glob("*/robot.toml")}
    monkeypatch.setenv("JAXPLAN_ROBOTS", str(tmp_path))  # a user's own robots
    assert robots_dir() == tmp_path and available_robots() == []


# ------------------------------------------------------------------------------------------ the wheel


@pytest.fixture
def scratch(tmp_path):
    """``tmp_path``, emptied afterwards (the virtual environment takes ~3 GB)."""
    yield tmp_path
    shutil.rmtree(tmp_path, ignore_errors=True)


@pytest.mark.skipif(os.environ.get("JAXPLAN_SKIP_PACKAGE_TEST") == "1", reason="JAXPLAN_SKIP_PACKAGE_TEST=1")
def test_wheel_installs_and_plans_outside_the_checkout(scratch):
    tmp_path = scratch
    # Build from a copy of the checkout, so that the build leaves nothing in it.
    src = tmp_path / "src"
    shutil.copytree(ROOT, src, ignore=lambda d, names: NOT_BUILT & set(names) if Path(d) == ROOT else
                    {n for n in names if n == "__pycache__" or n.endswith(".egg-info")})
    dist = tmp_path / "dist"
    _no_deprecation(_run([sys.executable, "-m", "pip", "wheel", src, "--no-deps", "-w", dist], cwd=tmp_path),
                    "pip wheel .")
    (wheel,) = dist.glob("jaxplan-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    in_wheel = {n.removeprefix("jaxplan/robots/") for n in names if n.startswith("jaxplan/robots/")}
    missing = sorted(_files(ROOT / "robots") - in_wheel)
    assert not missing, f"robot files missing from the wheel: {missing}"
    modules = {f"jaxplan/{p}" for p in _files(ROOT / "jaxplan")}
    assert not sorted(modules - names), f"package files missing from the wheel: {sorted(modules - names)}"

    # A fresh virtual environment: CPU torch from this machine's disk first, then the wheel (the rest from the
    # registries and pip's cache).
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", venv], cwd=tmp_path)
    py, bin_ = venv / "bin" / "python", venv / "bin"
    _run([py, "-m", "pip", "install", "-q", "torch==2.13.0"], cwd=tmp_path)
    _no_deprecation(_run([py, "-m", "pip", "install", wheel], cwd=tmp_path), "pip install <wheel>")

    # From a directory outside the checkout: the command, then the library API.
    work = tmp_path / "elsewhere"
    work.mkdir()
    r = _run([bin_ / "jaxplan", "--help"], cwd=work)
    for job in JOBS:
        assert job in r.stdout, (job, r.stdout)
    out = work / "tiny"
    _run([bin_ / "jaxplan", "grid", "--robot", "ur10", "--name", "tiny", "--min", "0.35", "-0.8", "0.0", "--max", "0.42",
          "-0.8", "0.0", "--out", out, "--workers", "1"], cwd=work)
    assert (out / "manifest.json").is_file()
    snippet = f"""
import json, numpy as np, jaxplan
from jaxplan.workspace import gripper_down
robot = jaxplan.load_robot("ur10")
grid = jaxplan.CellGrid.load({str(out)!r}, robot)
c = int(np.nonzero(grid.ok)[0][0])
T = gripper_down((grid.poses[c, :3, 3] + [0.02, -0.02, 0.03])[None], np.array([0.1]))[0]
res = jaxplan.PickPlanner(robot, grid).plan_approach(T)
print(json.dumps({{"file": jaxplan.__file__, "robots": jaxplan.available_robots(), "success": bool(res.success),
                  "mode": res.mode, "reason": res.reason, "points": len(res.trajectory.positions) if res.success else 0}}))
"""
    got = json.loads(_run([py, "-c", snippet], cwd=work).stdout.strip().splitlines()[-1])
    assert Path(got["file"]).is_relative_to(venv), got["file"]  # the installed package, not this checkout
    assert set(got["robots"]) == {p.parent.name for p in (ROOT / "robots").glob("*/robot.toml")}
    assert got["success"] and got["mode"] in ("grid", "direct") and got["points"] > 1, got

    # An editable install of the same checkout (copy) finds the robots in robots/, and warns about nothing.
    _no_deprecation(_run([py, "-m", "pip", "install", "--no-deps", "-e", src], cwd=tmp_path), "pip install -e .")
    r = _run([py, "-c", "import jaxplan, jaxplan.description as d; print(jaxplan.__file__); print(d.robots_dir())"],
             cwd=work)
    file_, robots = r.stdout.strip().splitlines()[-2:]
    assert Path(file_).is_relative_to(src) and Path(robots) == src / "robots", r.stdout
