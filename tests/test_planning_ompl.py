"""OMPL adapter: toy box-obstacle problems in 2-D and 4-D, checked densely and independently."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from jaxplan.errors import JaxplanError
from jaxplan.paths import densify, path_length
from jaxplan.planning import ompl as ompl_adapter
from jaxplan.planning.ompl import path_valid, plan
from jaxplan.planning.params import PLANNERS, PlannerConfig

RES = PlannerConfig().resolution


class Boxes:
    """Valid outside a union of axis-aligned boxes (inflated by ``margin``); counts calls."""

    def __init__(self, boxes, margin: float = 0.0):
        self.boxes = [(np.asarray(lo, float), np.asarray(hi, float)) for lo, hi in boxes]
        self.margin = margin
        self.calls: list[int] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        assert isinstance(x, np.ndarray) and x.dtype == np.float64 and x.ndim == 2
        self.calls.append(x.shape[0])
        hit = np.zeros(x.shape[0], bool)
        for lo, hi in self.boxes:
            hit |= np.all((x > lo - self.margin) & (x < hi + self.margin), axis=1)
        return ~hit


def wall_with_gap(n: int, margin: float = 0.0, gap: float = 0.3) -> Boxes:
    """A wall |x0| < 0.1 across the unit box [-1, 1]^n with a square gap around x1.. = 0.5."""
    boxes = []
    for j in range(1, n):
        for lo_j, hi_j in ((-2.0, 0.5 - gap), (0.5 + gap, 2.0)):
            lo = np.full(n, -2.0)
            hi = np.full(n, 2.0)
            lo[0], hi[0] = -0.1, 0.1
            lo[j], hi[j] = lo_j, hi_j
            boxes.append((lo, hi))
    return Boxes(boxes, margin)


def problem(n: int):
    start = np.zeros(n)
    goal = np.zeros(n)
    start[0], goal[0] = -0.8, 0.8
    return start, goal, -np.ones(n), np.ones(n)


def independent_check(path, truth: Boxes, res: float) -> bool:
    return bool(np.all(truth(densify(path, res / 4))))


# --------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 4])
def test_wall_with_gap_solved_and_dense_valid(n):
    start, goal, lo, hi = problem(n)
    # Plan with a margin of one step * sqrt(n) (discrete checks can clip corners), check the truth.
    planning = wall_with_gap(n, margin=RES * math.sqrt(n))
    truth = wall_with_gap(n)
    assert not path_valid(np.stack([start, goal]), truth, RES)  # the direct segment is blocked
    res = plan(start, goal, lo, hi, planning, PlannerConfig(time_limit=2.0, seed=7))
    assert res.success, res.message
    assert res.path.shape[1] == n and res.path.shape[0] >= 3
    assert np.array_equal(res.path[0], start) and np.array_equal(res.path[-1], goal)
    assert independent_check(res.path, truth, RES)
    assert path_valid(res.path, planning, RES)
    assert math.isclose(res.length, path_length(res.path))
    assert res.attempts >= 1 and res.planning_time > 0


def test_direct_segment_shortcut():
    start, goal, lo, hi = problem(3)
    free = Boxes([])
    res = plan(start, goal, lo, hi, free)
    assert res.success and res.message == "direct" and res.attempts == 0
    assert np.array_equal(res.path, np.stack([start, goal]))
    assert res.planning_time < 0.05
    # endpoint check + one batched dense call for the segment
    assert free.calls == [2, math.ceil(1.6 / RES) + 1]
    res2 = plan(start, goal, lo, hi, free, PlannerConfig(try_direct=False, seed=3))
    assert res2.success and res2.attempts == 1 and res2.message == "ok"


def test_motion_validator_is_one_batched_call_per_edge(monkeypatch):
    n = 2
    start, goal, lo, hi = problem(n)
    checker = wall_with_gap(n, margin=0.03)
    original = ompl_adapter._BatchMotionValidator.checkMotion
    per_edge: list[tuple[int, int, float]] = []

    def counting(self, s1, s2):
        before = len(checker.calls)
        ok = original(self, s1, s2)
        a, b = np.array(s1[0:n]), np.array(s2[0:n])
        new = checker.calls[before:]
        per_edge.append((len(new), new[0] if new else 0, float(np.max(np.abs(b - a)))))
        return ok

    monkeypatch.setattr(ompl_adapter._BatchMotionValidator, "checkMotion", counting)
    res = plan(start, goal, lo, hi, checker, PlannerConfig(seed=11))
    assert res.success, res.message
    assert len(per_edge) > 10
    for n_calls, k, dist in per_edge:
        assert n_calls == 1  # exactly one is_valid call per edge ...
        assert k == max(1, math.ceil(dist / RES))  # ... holding every densified state after s1


def test_motion_validator_states_direct():
    n = 3
    seen = []

    def rec(x):
        seen.append(x.copy())
        return np.ones(len(x), bool)

    cfg = PlannerConfig(resolution=0.1)
    a, b = np.zeros(n), np.array([0.35, -0.2, 0.05])
    prob = ompl_adapter._build_problem(a, b[None], -np.ones(n), np.ones(n), rec, cfg)
    s1, s2 = prob.si.allocState(), prob.si.allocState()
    ompl_adapter._set_state(s1, a)
    ompl_adapter._set_state(s2, b)
    assert prob.si.checkMotion(s1, s2)  # C++ entry point dispatches to the Python override
    assert len(seen) == 1 and seen[0].shape == (4, n)
    assert np.array_equal(seen[0][-1], b)
    steps = np.diff(np.vstack([a, seen[0]]), axis=0)
    assert np.max(np.abs(steps)) <= 0.1 + 1e-12


def test_repeats_keep_the_shortest(monkeypatch):
    n = 2
    start, goal, lo, hi = problem(n)
    checker = wall_with_gap(n, margin=0.03)
    original = ompl_adapter._solve_once
    lengths: list[float] = []

    def recording(*args, **kwargs):
        p = original(*args, **kwargs)
        lengths.append(math.inf if p is None else path_length(p))
        return p

    monkeypatch.setattr(ompl_adapter, "_solve_once", recording)
    res = plan(start, goal, lo, hi, checker, PlannerConfig(repeats=6, simplify=False, seed=5))
    assert res.success
    assert len(lengths) == res.attempts + 5
    assert len(set(lengths)) > 1  # the runs really differ
    assert res.length == min(lengths)


def test_simplification_fallback_to_valid_unsimplified(monkeypatch):
    n = 2
    start, goal, lo, hi = problem(n)
    checker = wall_with_gap(n, margin=0.03)
    # A "simplifier" whose shortcut crosses the wall must never be returned.
    monkeypatch.setattr(ompl_adapter, "_simplify", lambda prob, path: np.stack([path[0], path[-1]]))
    monkeypatch.setattr(ompl_adapter, "_shortcut", lambda path, is_valid, config: np.stack([path[0], path[-1]]))
    for simplifier in ("shortcut", "ompl"):
        res = plan(start, goal, lo, hi, checker, PlannerConfig(seed=2, simplifier=simplifier))
        assert res.success and res.message == "ok (unsimplified)"
        assert res.path.shape[0] > 2 and path_valid(res.path, checker, RES)


def test_failure_when_even_unsimplified_path_fails(monkeypatch):
    n = 2
    start, goal, lo, hi = problem(n)
    checker = wall_with_gap(n, margin=0.03)
    through_wall = np.stack([start, np.zeros(n), goal])
    monkeypatch.setattr(ompl_adapter, "_solve_once", lambda *a, **k: through_wall.copy())
    res = plan(start, goal, lo, hi, checker, PlannerConfig(seed=2, simplify=False))
    assert not res.success and res.path is None and res.length == math.inf
    assert "re-validation" in res.message
    # (OMPL's simplifier itself repairs such a path, so stub it out as well for the simplify branch.)
    monkeypatch.setattr(ompl_adapter, "_simplify", lambda prob, path: through_wall.copy())
    monkeypatch.setattr(ompl_adapter, "_shortcut", lambda path, is_valid, config: through_wall.copy())
    for simplifier in ("shortcut", "ompl"):
        res = plan(start, goal, lo, hi, checker, PlannerConfig(seed=2, simplifier=simplifier))
        assert not res.success and "re-validation" in res.message


def test_thin_region_simplified_path_still_valid():
    """Thin slabs (thickness ~ resolution) near the shortcut: the returned path passes path_valid."""
    n = 2
    start, goal, lo, hi = problem(n)
    boxes = [
        ((-0.1, -2.0), (0.1, 0.2)),  # wall below the gap
        ((-0.1, 0.8), (0.1, 2.0)),  # wall above
        ((-0.6, -2.0), (-0.6 + 1.5 * RES, 0.3)),  # thin slabs that shortcuts like to cut
        ((0.6 - 1.5 * RES, -2.0), (0.6, 0.3)),
    ]
    checker = Boxes(boxes)
    for seed, simplifier in ((1, "shortcut"), (2, "shortcut"), (3, "shortcut"), (1, "ompl"), (2, "ompl")):
        res = plan(start, goal, lo, hi, checker, PlannerConfig(seed=seed, time_limit=1.0, simplifier=simplifier))
        assert res.success, res.message
        assert path_valid(res.path, checker, RES)


def test_unsolvable_goal_enclosed():
    n = 2
    start, goal, lo, hi = problem(n)
    shell = [
        ((0.6, -0.2), (1.0, -0.15)),
        ((0.6, 0.15), (1.0, 0.2)),
        ((0.6, -0.2), (0.65, 0.2)),
        ((0.95, -0.2), (1.0, 0.2)),
    ]
    checker = Boxes(shell)
    cfg = PlannerConfig(time_limit=0.05, attempts=3)
    res = plan(start, goal, lo, hi, checker, cfg)
    assert not res.success and res.path is None and res.length == math.inf
    assert res.attempts == 3
    assert res.message == "no solution in 3 attempts of 0.05 s"
    assert 0.15 <= res.planning_time < 0.15 + 0.25


class _Pockets(Boxes):
    """Valid only in two 0.1 x 0.1 pockets of [-1, 1]^2, around the start (-0.8, 0) and the goal (0.8, 0)."""

    def __init__(self):
        super().__init__([])

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.calls.append(x.shape[0])
        return np.any([np.all(np.abs(x - (cx, 0.0)) < 0.05, axis=1) for cx in (-0.8, 0.8)], axis=0)


def test_trapped_ends_stop_after_one_attempt():
    """Both ends boxed in: nearly every extension is invalid, so a failed attempt says a new one is hopeless."""
    start, goal, lo, hi = problem(2)
    cfg = PlannerConfig(time_limit=0.5, attempts=4)  # the default trapped_ratio (0.5 s: ≥ 200 checks on a slow machine)
    res = plan(start, goal, lo, hi, _Pockets(), cfg)
    assert not res.success and res.attempts == 1
    assert res.message.startswith("no solution in 1 attempt of 0.5 s (trapped: ")
    assert res.planning_time < 0.5 + 0.15
    res = plan(start, goal, lo, hi, _Pockets(), dataclasses.replace(cfg, trapped_ratio=0.0))  # thesis: every attempt
    assert not res.success and res.attempts == 4 and "trapped" not in res.message


def test_open_space_is_never_trapped():
    """A wall without a gap: unsolvable, but the trees grow freely on both sides, so every attempt is run."""
    start, goal, lo, hi = problem(2)
    wall = Boxes([((-0.1, -2.0), (0.1, 2.0))])
    res = plan(start, goal, lo, hi, wall, PlannerConfig(time_limit=0.2, attempts=3))
    assert not res.success and res.attempts == 3 and "trapped" not in res.message


def test_start_or_goal_invalid_fails_fast():
    n = 2
    start, goal, lo, hi = problem(n)
    checker = Boxes([((-0.9, -0.1), (-0.7, 0.1))])
    res = plan(start, goal, lo, hi, checker)
    assert not res.success and res.message == "start invalid" and res.attempts == 0
    assert res.planning_time < 0.01 and checker.calls == [2]
    checker = Boxes([((0.7, -0.1), (0.9, 0.1))])
    res = plan(start, goal, lo, hi, checker)
    assert not res.success and res.message == "goal invalid"
    res = plan(start, np.array([0.8, 1.5]), lo, hi, Boxes([]))
    assert not res.success and res.message.startswith("goal out of bounds: coordinate 1")


@pytest.mark.parametrize("name", PLANNERS)
def test_every_planner_solves_easy_2d(name):
    n = 2
    start, goal, lo, hi = problem(n)
    checker = Boxes([((-0.2, -0.3), (0.2, 0.3))], margin=0.03)
    truth = Boxes([((-0.2, -0.3), (0.2, 0.3))])
    cfg = PlannerConfig(planner=name, time_limit=0.5, attempts=2, repeats=1, try_direct=False, seed=1)
    res = plan(start, goal, lo, hi, checker, cfg)
    assert res.success, f"{name}: {res.message}"
    assert np.array_equal(res.path[0], start) and np.array_equal(res.path[-1], goal)
    assert independent_check(res.path, truth, RES)


def test_is_valid_exception_propagates_from_ompl_callbacks():
    n = 2
    start, goal, lo, hi = problem(n)
    inner = wall_with_gap(n, margin=0.03)

    class Boom(RuntimeError):
        pass

    def flaky(x):
        if len(inner.calls) >= 25:
            raise Boom("collision backend died")
        return inner(x)

    with pytest.raises(Boom, match="backend died"):
        plan(start, goal, lo, hi, flaky, PlannerConfig(time_limit=5.0))
    assert len(inner.calls) == 25  # nothing called after the failure; no 5 s wait either


def test_bad_is_valid_output_shape_raises():
    start, goal, lo, hi = problem(2)
    with pytest.raises(TypeError, match=r"is_valid returned shape \(\)"):  # a programming error, not bad input
        plan(start, goal, lo, hi, lambda x: True)


def test_seed_reproducible():
    start, goal, lo, hi = problem(2)
    cfg = PlannerConfig(seed=123)
    a = plan(start, goal, lo, hi, wall_with_gap(2, 0.03), cfg)
    b = plan(start, goal, lo, hi, wall_with_gap(2, 0.03), cfg)
    assert a.success and b.success and np.array_equal(a.path, b.path)


def test_densify_properties():
    p = np.array([[0.0, 0.0], [0.5, 0.1], [0.5, 0.1], [-0.3, 0.4]])
    d = densify(p, 0.07)
    assert np.max(np.abs(np.diff(d, axis=0))) <= 0.07 + 1e-12
    idx = [int(np.nonzero(np.all(d == w, axis=1))[0][0]) for w in p]
    assert idx == sorted(idx) and np.array_equal(d[0], p[0]) and np.array_equal(d[-1], p[-1])
    assert densify(p[:1], 0.1).shape == (1, 2)
    with pytest.raises(ValueError, match="resolution"):
        densify(p, 0.0)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(goal=[0.8, 0.0, 0.0]), r"goal has shape \(3,\)"),
        (dict(lower=[-1.0]), r"lower has shape \(1,\)"),
        (dict(upper=np.ones((2, 2))), "upper must be a non-empty 1-D array"),
        (dict(start=[np.nan, 0.0]), "start has non-finite values"),
        (dict(goal=[np.inf, 0.0]), "goal has non-finite values"),
        (dict(lower=[-1.0, 1.0]), r"coordinate 1 has lower=1.0 >= upper=1.0"),
    ],
)
def test_bad_inputs_raise(kwargs, match):
    start, goal, lo, hi = problem(2)
    args = dict(start=start, goal=goal, lower=lo, upper=hi) | kwargs
    with pytest.raises(JaxplanError, match=match):
        plan(args["start"], args["goal"], args["lower"], args["upper"], Boxes([]))


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(planner="BiTRRT"), "planner = 'BiTRRT': unknown planner"),
        (dict(planner="__import__('os')"), "unknown planner"),
        (dict(time_limit=0.0), r"time_limit = 0.0: must be a finite number > 0"),
        (dict(time_limit=-1.0), r"time_limit = -1.0: must be"),
        (dict(attempts=0), r"attempts = 0: must be an integer >= 1"),
        (dict(repeats=0), r"repeats = 0: must be"),
        (dict(resolution=0.0), r"resolution = 0.0: must be"),
        (dict(resolution=math.nan), r"resolution = nan: must be"),
        (dict(range=-0.1), r"range = -0.1: must be a finite number >= 0"),
        (dict(seed=0), r"seed = 0: must be an integer >= 1"),
        (dict(trapped_ratio=-0.1), r"trapped_ratio = -0.1: must be a finite number >= 0"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(JaxplanError, match=match):
        PlannerConfig(**kwargs)


@pytest.mark.parametrize("simplifier,name", [("ompl", "_simplify"), ("shortcut", "_shortcut")])
def test_is_valid_exception_during_simplification_propagates(monkeypatch, simplifier, name):
    n = 2
    start, goal, lo, hi = problem(n)
    inner = wall_with_gap(n, margin=0.03)
    phase = {"simplifying": False}
    original = getattr(ompl_adapter, name)

    def flagged(*args, **kwargs):
        phase["simplifying"] = True
        return original(*args, **kwargs)

    def flaky(x):
        if phase["simplifying"]:
            raise KeyError("during simplify")
        return inner(x)

    monkeypatch.setattr(ompl_adapter, name, flagged)
    with pytest.raises(KeyError, match="during simplify"):
        plan(start, goal, lo, hi, flaky, PlannerConfig(seed=9, simplifier=simplifier))


def test_goal_region_reaches_a_valid_goal():
    """Several goal states (e.g. every IK branch of a target): invalid ones are dropped, the path ends at one
    of the others; with every goal invalid the plan fails at once."""
    n = 2
    start, goal, lo, hi = problem(n)
    checker = wall_with_gap(n, margin=0.03)
    blocked = np.array([0.0, 0.0])  # inside the wall
    other = goal + np.array([0.0, 0.3])
    res = plan(start, np.stack([blocked, goal, other]), lo, hi, checker, PlannerConfig(seed=4))
    assert res.success and any(np.allclose(res.path[-1], g) for g in (goal, other))
    assert path_valid(res.path, checker, RES)
    res = plan(start, np.stack([blocked, blocked + 0.01]), lo, hi, checker, PlannerConfig(seed=4))
    assert not res.success and res.message == "all 2 goals invalid"


# -- memory safety under Python's garbage collector (valgrind) ------------------------------------------------------

_GC_SCRIPT = r"""
import gc
import numpy as np
from jaxplan.planning import ompl
from jaxplan.planning.params import PlannerConfig

def valid(x):  # a wall |x0| < 0.1 with a gap around x1 = 0.5
    return ~((np.abs(x[:, 0]) < 0.1) & (np.abs(x[:, 1] - 0.5) > 0.3))

start, goal, lo, hi = np.array([-0.8, 0.0]), np.array([0.8, 0.0]), -np.ones(2), np.ones(2)
for seed, simplifier in ((1, "ompl"), (2, "shortcut")):
    res = ompl.plan(start, goal, lo, hi, valid, PlannerConfig(seed=seed, simplifier=simplifier, time_limit=20.0))
    assert res.success, res.message
    gc.collect()
held = ompl._build_problem(start, goal[None], lo, hi, valid, PlannerConfig())  # live OMPL objects, visited
assert ompl._solve_once(held, 20.0, start, goal[None]) is not None
gc.collect()
print("done")
"""


def _errors_in(log: str, library: str) -> list[str]:
    """valgrind's memory error records (``==pid==`` lines, separated by empty ones) whose stack runs through
    ``library``."""
    blocks, current = [], []
    for line in log.splitlines():
        body = line.split("== ", 1)[-1] if line.startswith("==") else line
        if not body.strip():
            if current:
                blocks.append("\n".join(current))
            current = []
        else:
            current.append(body)
    if current:
        blocks.append("\n".join(current))
    return [b for b in blocks if b.startswith(("Invalid", "Conditional", "Use of uninit", "Mismatched")) and library in b]


def test_ompl_objects_are_safe_under_the_garbage_collector():
    """The bindings' flaw (a ``SimpleSetup``, or a Python function as state validity checker, read freed memory
    whenever the collector visits them: a rare segfault in CI) stays out of `plan`: valgrind finds no invalid access
    inside OMPL's extension module while plans run and ``gc.collect()`` visits live and dead problems."""
    import os
    import shutil
    import subprocess
    import sys

    valgrind = shutil.which("valgrind")
    if valgrind is None:
        pytest.skip("valgrind is not installed (make install installs it with apt-get where it can)")
    env = {**os.environ, "PYTHONMALLOC": "malloc", "JAX_PLATFORMS": "cpu"}
    r = subprocess.run([valgrind, "--tool=memcheck", "--error-limit=no", "--num-callers=30", "--log-fd=2",
                        sys.executable, "-c", _GC_SCRIPT], capture_output=True, text=True, timeout=900, env=env)
    assert r.returncode == 0 and "done" in r.stdout, r.stderr[-3000:]
    bad = _errors_in(r.stderr, "ompl/_ompl")
    assert not bad, f"{len(bad)} memory errors inside OMPL's bindings, the first:\n{bad[0]}"
