"""Shared fixtures: the two shipped robots, loaded once per session."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

import jaxplan  # noqa: E402
from jaxplan.cache import enable_compilation_cache  # noqa: E402

# The persistent compilation cache is off in tests (also for the jobs they start as subprocesses): writing an
# entry crashed the CPU executable's serialisation once in CI (segfault in jax 0.10.2). JAXPLAN_TEST_CACHE=1
# turns it on (shared directory .jax_cache) for fast local re-runs.
if os.environ.get("JAXPLAN_TEST_CACHE") == "1":
    os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(Path(__file__).resolve().parent.parent / ".jax_cache"))
    enable_compilation_cache()
else:
    os.environ["JAX_ENABLE_COMPILATION_CACHE"] = "false"
    import jax  # noqa: E402

    jax.config.update("jax_enable_compilation_cache", False)

@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code():
    """Drop every compiled executable after each test module. Each one holds a few memory maps of its machine
    code; the whole suite in one process compiles ~15,000 of them and would pass the kernel's
    ``vm.max_map_count`` (65,530), after which XLA crashes inside a compilation (the segfaults CI saw)."""
    yield
    import gc

    import jax

    jax.clear_caches()
    gc.collect()


ROBOTS = tuple(jaxplan.available_robots())  # every robot in robots/ (ur10, fanuc_m20ia20m, xarm6)


@pytest.fixture(scope="session")
def ur10():
    return jaxplan.load_robot("ur10")


@pytest.fixture(scope="session")
def fanuc():
    return jaxplan.load_robot("fanuc_m20ia20m")


@pytest.fixture(scope="session", params=ROBOTS)
def robot(request):
    return jaxplan.load_robot(request.param)


from jaxplan.grid import GridParams
from jaxplan.planning.params import PlannerConfig  # noqa: E402
from jaxplan.workspace import WorkspaceSpec  # noqa: E402

SMALL = WorkspaceSpec(name="small", min=(0.35, -0.8, 0.0), max=(0.56, -0.66, 0.14), step_xy=0.07, step_z=0.14)
PARAMS = GridParams(planner=PlannerConfig(time_limit=0.5, attempts=2), seed=3)


@pytest.fixture(scope="session")
def small_grid(ur10):
    """A 48-pose UR10 grid computed once per test session."""
    from jaxplan.grid import compute_grid

    return compute_grid(ur10, SMALL, PARAMS)


def copy_robot(tmp_path, name: str, ignore=None, link_meshes: bool = False):
    """A copy of robots/<name> (and the end effectors it refers to) under tmp_path/robots/; returns its directory.
    ``link_meshes``: its meshes/ a link to the shipped ones instead of a copy (the loader checks that they exist)."""
    import shutil

    from jaxplan.description import robots_dir

    src = robots_dir()
    dst = tmp_path / "robots" / name
    if link_meshes:
        ignore = shutil.ignore_patterns("meshes")
    shutil.copytree(src / name, dst, ignore=ignore)
    if link_meshes:
        (dst / "meshes").symlink_to(src / name / "meshes", target_is_directory=True)
    if (src / "end_effectors").is_dir() and not (tmp_path / "robots" / "end_effectors").exists():
        shutil.copytree(src / "end_effectors", tmp_path / "robots" / "end_effectors")
    return dst


def edit(path, old: str, new: str) -> None:
    """Replace the one occurrence of ``old`` in the file ``path`` by ``new``."""
    text = path.read_text()
    assert text.count(old) == 1, f"{old!r} not once in {path}"
    path.write_text(text.replace(old, new))
