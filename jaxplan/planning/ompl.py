"""Robot-agnostic sampling-based planning in a box of R^n with OMPL 2.x (Python bindings).

The caller supplies one *batched* validity function ``is_valid((K, n) float64) -> (K,) bool``.
OMPL is driven so that every motion (edge) costs exactly one call of it:

* the state validity checker (single states, sampled by the planner) calls ``is_valid`` on ``(1, n)``;
* a Python subclass of ``ompl.base.MotionValidator`` densifies each edge so that no coordinate
  moves more than ``resolution`` between checked states and calls ``is_valid`` once on all of them
  (the end state included, the start state excluded: OMPL's convention is that ``s1`` is valid).

Thesis procedure (§4.2.3.2): up to ``attempts`` attempts of ``time_limit`` seconds until one
succeeds, then the planner is run ``repeats`` times in total (the successful attempt counts as the
first) and the shortest path is kept, then the path is simplified and re-validated densely with one
``path_valid`` call; if the simplified path fails, the unsimplified one is used (which must itself
pass ``path_valid``). The simplifier (``PlannerConfig.simplifier``) is ours by default
(`jaxplan.planning.simplify`: many candidate shortcuts per ``is_valid`` call), or OMPL's ``simplifyMax``
(one call per edge); `jaxplan bench simplify` puts them side by side.

Discrete checking at ``resolution`` cannot see obstacles thinner than the step, and a segment
between two checked states may clip a corner by up to about ``resolution * sqrt(n) / 2``; the
validity function should therefore carry a small safety margin.

OMPL 2.0.1 binding notes (measured here):

* ``MotionValidator`` exposes only ``checkMotion(s1, s2) -> bool`` to Python; the C++ overload
  with ``lastValid`` forwards to it and leaves ``lastValid`` untouched (KPIECE-type planners then
  simply drop the partial motion, which is safe).
* ``geometric`` has no BiTRRT, LazyPRM, EST, SBL or STRIDE; they are left out of ``PLANNERS``.
* A ``SpaceInformation`` given a Python function as its state validity checker, and any ``SimpleSetup``, make
  Python's cyclic garbage collector read freed memory when it visits them (valgrind: an invalid read inside the
  bindings on every ``gc.collect()``; in CI, rarely, a segfault of whatever ran when the collector did). So the
  single-state check is a ``StateValidityChecker`` subclass and the problem is built without ``SimpleSetup``
  (`_build_problem`); tests/test_planning_ompl.py has a valgrind check of both.
* ``ompl.util.RNG.setSeed(seed)`` reseeds the generator of per-object seeds; objects created later
  (planner samplers, the path simplifier) are deterministic. Seed 0 is ignored by OMPL.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from jaxplan.errors import InvalidInput
from jaxplan.paths import densify, path_length, segment_points
from jaxplan.planning.simplify import shortcut_path
from jaxplan.planning.params import PLANNERS, PlannerConfig

__all__ = ["BatchValidity", "PlanResult", "StateValidator", "path_valid", "plan", "simplifier"]

# Constant name -> class table (never eval), in the order of `PLANNERS`.
_PLANNER_CLASSES: dict[str, Callable[[ob.SpaceInformation], ob.Planner]] = {
    "RRTConnect": og.RRTConnect,
    "RRT": og.RRT,
    "RRTstar": og.RRTstar,
    "KPIECE1": og.KPIECE1,
    "PRM": og.PRM,
    "BKPIECE1": og.BKPIECE1,
    "LBKPIECE1": og.LBKPIECE1,
    "BITstar": og.BITstar,
}
assert tuple(_PLANNER_CLASSES) == PLANNERS


class BatchValidity(Protocol):
    def __call__(self, states: np.ndarray) -> np.ndarray:
        """(K, n) float64 -> (K,) bool, True where the state is valid."""
        ...


@dataclasses.dataclass(frozen=True)
class PlanResult:
    path: np.ndarray | None
    """(T, n) waypoints including start and goal exactly, or None."""
    success: bool
    planning_time: float
    """Seconds, wall time of the whole ``plan`` call (all attempts, repeats, simplification)."""
    attempts: int
    """Attempts run until the first success (0 for the direct segment or a fast failure)."""
    length: float
    """Sum of Euclidean segment lengths in coordinates; inf if failed."""
    message: str
    """``"ok"``/``"direct"`` on success, otherwise the reason."""


# --------------------------------------------------------------------------------------------------
# Dense checking helpers
# --------------------------------------------------------------------------------------------------


def _call_valid(is_valid: BatchValidity, states: np.ndarray) -> np.ndarray:
    out = np.asarray(is_valid(states))
    if out.shape != (states.shape[0],):
        raise TypeError(f"is_valid returned shape {out.shape} for {states.shape[0]} states; expected ({states.shape[0]},)")
    return out.astype(bool, copy=False)


def path_valid(path: np.ndarray, is_valid: BatchValidity, resolution: float) -> bool:
    """Densify ``path`` at ``resolution`` and check all states with one batched call."""
    dense = densify(path, resolution)
    return bool(np.all(_call_valid(is_valid, dense)))


# --------------------------------------------------------------------------------------------------
# OMPL glue
# --------------------------------------------------------------------------------------------------


class _Guard:
    """Calls ``is_valid`` from OMPL callbacks; records the first exception and stops the planner.

    An exception can not usefully cross OMPL's C++ frames, so it is stored, every later check
    answers "invalid" without calling ``is_valid``, the running termination condition is
    triggered, and ``plan`` re-raises the stored exception right after ``solve`` returns.
    """

    def __init__(self, is_valid: BatchValidity, n: int) -> None:
        self.is_valid = is_valid
        self.n = n
        self.error: BaseException | None = None
        self.ptc: ob.PlannerTerminationCondition | None = None
        self.motions = 0
        """Motion (edge) checks since the counter was last reset (`_trapped` reads it)."""

    def all_valid(self, states: np.ndarray) -> bool:
        if self.error is not None:
            return False
        try:
            return bool(np.all(_call_valid(self.is_valid, states)))
        except BaseException as e:  # noqa: BLE001 - stored and re-raised by raise_pending()
            self.error = e
            if self.ptc is not None:
                self.ptc.terminate()
            return False

    def state_valid(self, state: ob.State) -> bool:
        return self.all_valid(np.array([state[0 : self.n]], dtype=np.float64))

    def raise_pending(self) -> None:
        if self.error is not None:
            err, self.error = self.error, None
            raise err


class StateValidator(ob.StateValidityChecker):
    """``check(state) -> bool`` as OMPL's state validity checker. A subclass, not a Python function given to
    ``setStateValidityChecker``: a ``SpaceInformation`` (or ``SimpleSetup``) holding a Python function makes Python's
    garbage collector read freed memory (OMPL 2.0.1's bindings; valgrind shows it on every ``gc.collect()``) and,
    rarely, crash. Use it with a ``SpaceInformation`` and a ``ProblemDefinition``, not a ``SimpleSetup``."""

    def __init__(self, si: ob.SpaceInformation, check: Callable[[ob.State], bool]) -> None:
        super().__init__(si)
        self._check = check

    def isValid(self, state: ob.State) -> bool:  # noqa: N802 - OMPL API name
        return self._check(state)


class _BatchMotionValidator(ob.MotionValidator):
    """One ``is_valid`` call per edge: all densified states after ``s1`` up to ``s2``."""

    def __init__(self, si: ob.SpaceInformation, guard: _Guard, resolution: float) -> None:
        super().__init__(si)
        self._guard = guard
        self._resolution = resolution

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:  # noqa: N802 - OMPL API name
        n = self._guard.n
        self._guard.motions += 1
        a = np.array(s1[0:n], dtype=np.float64)
        b = np.array(s2[0:n], dtype=np.float64)
        return self._guard.all_valid(segment_points(a, b, self._resolution))


def _set_state(state: ob.State, values: np.ndarray) -> None:
    state[0 : len(values)] = [float(v) for v in values]


def _path_to_numpy(path: og.PathGeometric, n: int) -> np.ndarray:
    return np.array([s[0:n] for s in path.getStates()], dtype=np.float64).reshape(-1, n)


@dataclasses.dataclass
class _Problem:
    """Per-call OMPL objects; references kept here so Python does not collect them mid-solve. Built from a
    ``SpaceInformation``, a ``ProblemDefinition`` and the planner (what ``SimpleSetup`` wraps; ``SimpleSetup`` is not
    used: see `StateValidator`)."""

    space: ob.RealVectorStateSpace
    si: ob.SpaceInformation
    guard: _Guard
    state_validator: StateValidator
    motion_validator: _BatchMotionValidator
    pdef: ob.ProblemDefinition
    planner: ob.Planner
    start_state: ob.State
    goal: object
    """``ob.GoalStates`` (every goal state kept alive here)."""
    goal_states: list
    n: int


def _build_problem(start, goals, lower, upper, is_valid, config: PlannerConfig) -> _Problem:
    """``goals (K, n)``: the planner may end at any of them (a goal region, as MoveIt's IK-branch goals)."""
    n = start.shape[0]
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    guard = _Guard(is_valid, n)
    sv = StateValidator(si, guard.state_valid)
    si.setStateValidityChecker(sv)
    mv = _BatchMotionValidator(si, guard, config.resolution)
    si.setMotionValidator(mv)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    s = si.allocState()
    _set_state(s, start)
    pdef.addStartState(s)
    goal = ob.GoalStates(si)
    kept = []
    for row in goals:
        g = si.allocState()
        _set_state(g, row)
        goal.addState(g)
        kept.append(g)
    pdef.setGoal(goal)
    planner = _PLANNER_CLASSES[config.planner](si)
    if config.range > 0 and hasattr(planner, "setRange"):
        planner.setRange(float(config.range))
    planner.setProblemDefinition(pdef)
    planner.setup()
    return _Problem(space, si, guard, sv, mv, pdef, planner, s, goal, kept, n)


def _solve_once(prob: _Problem, time_limit: float, start: np.ndarray, goals: np.ndarray,
                iterations: int | None = None) -> np.ndarray | None:
    """One planner run from scratch; exact solutions only, endpoints snapped to the start and the goal reached.

    With ``iterations``, the run also stops after that many planner iterations (OMPL polls the
    termination condition once per iteration): a budget of work, not of seconds, so the result does not
    depend on the machine's load as long as ``time_limit`` (then a safety cap) is not reached first."""
    prob.planner.clear()  # as SimpleSetup.clear: the planner's graph and the previous solutions
    prob.pdef.clearSolutionPaths()
    ptc = ob.timedPlannerTerminationCondition(float(time_limit))
    if iterations is not None:
        polls = [0]

        def spent() -> bool:
            polls[0] += 1
            return polls[0] > iterations

        budget = ob.PlannerTerminationCondition(spent)
        ptc = ob.plannerOrTerminationCondition(ptc, budget)
    prob.guard.ptc = ptc
    try:
        status = prob.planner.solve(ptc)
    finally:
        prob.guard.ptc = None
    prob.guard.raise_pending()
    if status.getStatus() != ob.PlannerStatus.EXACT_SOLUTION or not prob.pdef.hasExactSolution():
        return None
    path = _path_to_numpy(prob.pdef.getSolutionPath(), prob.n)
    reached = np.nonzero(np.all(np.abs(goals - path[-1]) <= 1e-9, axis=1))[0]
    if path.shape[0] < 2 or not np.allclose(path[0], start, atol=1e-9) or len(reached) == 0:
        return None
    path[0] = start
    path[-1] = goals[reached[0]]
    return path


def _trapped(prob: _Problem, config: PlannerConfig) -> str | None:
    """Why a failed attempt shows that more attempts would not help, or None.

    Trapped: the planner's graph holds at most ``config.trapped_ratio`` vertices per motion check of the attempt
    (and the attempt made at least `_TRAPPED_MIN_CHECKS`), i.e. nearly every extension was invalid (an end boxed
    in, e.g. a start whose every motion is blocked: its tree never grows past the start), and a new attempt from
    scratch draws the same odds."""
    checks = prob.guard.motions
    if config.trapped_ratio <= 0 or checks < _TRAPPED_MIN_CHECKS:
        return None
    data = ob.PlannerData(prob.si)
    prob.planner.getPlannerData(data)
    vertices = data.numVertices()
    if vertices > config.trapped_ratio * checks:
        return None
    return f"trapped: {vertices} graph vertices after {checks} motion checks"


_TRAPPED_MIN_CHECKS = 200
"""Fewer motion checks than this say nothing about the odds (an attempt cut short)."""


def _simplify(prob: _Problem, path: np.ndarray) -> np.ndarray | None:
    pg = og.PathGeometric(prob.si)
    for row in path:
        st = prob.si.allocState()
        _set_state(st, row)
        pg.append(st)
    simplifier = og.PathSimplifier(prob.si)
    simplifier.simplifyMax(pg)  # deterministic: no time limit that the machine's load could cut short
    prob.guard.raise_pending()
    out = _path_to_numpy(pg, prob.n)
    if out.shape[0] < 2 or not (np.allclose(out[0], path[0], atol=1e-9) and np.allclose(out[-1], path[-1], atol=1e-9)):
        return None
    out[0] = path[0]
    out[-1] = path[-1]
    return out


def _shortcut(path: np.ndarray, is_valid: BatchValidity, config: PlannerConfig) -> np.ndarray:
    out = shortcut_path(path, lambda x: _call_valid(is_valid, x), config.resolution, seed=config.seed or 0)
    out[0], out[-1] = path[0], path[-1]
    return out


def _simplified(prob: _Problem | None, path: np.ndarray, is_valid: BatchValidity,
                config: PlannerConfig) -> np.ndarray | None:
    """``path`` simplified by ``config.simplifier`` (OMPL's needs the problem's space information ``prob``)."""
    return _simplify(prob, path) if config.simplifier == "ompl" else _shortcut(path, is_valid, config)


def simplifier(start: np.ndarray, goals: np.ndarray, lower: np.ndarray, upper: np.ndarray, is_valid: BatchValidity,
               config: PlannerConfig) -> Callable[[np.ndarray], np.ndarray | None]:
    """The simplifier ``config.simplifier`` as `plan` runs it on its paths from ``start (n,)`` to one of
    ``goals (K, n)`` in the box ``[lower, upper]``: ``path (T, n)`` → a path with the same ends, or None (OMPL's
    result lost them). OMPL's problem is built here, once (the simplify benchmark times the calls alone)."""
    prob = None if config.simplifier != "ompl" else _build_problem(
        np.asarray(start, np.float64), np.atleast_2d(np.asarray(goals, np.float64)), np.asarray(lower, np.float64),
        np.asarray(upper, np.float64), is_valid, config)
    return lambda path: _simplified(prob, np.asarray(path, np.float64), is_valid, config)


class _QuietOmpl:
    """Raise OMPL's log level to WARN for the duration (restored afterwards)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.previous = None

    def __enter__(self) -> _QuietOmpl:
        if self.enabled:
            self.previous = ou.getLogLevel()
            if self.previous.value < ou.LOG_WARN.value:
                ou.setLogLevel(ou.LOG_WARN)
        return self

    def __exit__(self, *exc) -> None:
        if self.previous is not None:
            ou.setLogLevel(self.previous)


def _set_seed(seed: int) -> None:
    # OMPL logs an error when seeds were already handed out; the reseed still applies to every
    # generator created afterwards (all of ours are), so silence that message only.
    previous = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed))
    finally:
        ou.setLogLevel(previous)


def _as_vector(name: str, value, n: int | None) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise InvalidInput(f"{name} must be a 1-D array of floats, got {value!r}") from e
    if arr.ndim != 1 or arr.shape[0] < 1:
        raise InvalidInput(f"{name} must be a non-empty 1-D array, got shape {arr.shape}")
    if n is not None and arr.shape[0] != n:
        raise InvalidInput(f"{name} has shape {arr.shape}, expected ({n},) like start")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(f"{name} has non-finite values: {arr}")
    return arr


def _failure(t0: float, attempts: int, message: str) -> PlanResult:
    return PlanResult(None, False, time.perf_counter() - t0, attempts, math.inf, message)


def _success(t0: float, attempts: int, path: np.ndarray, message: str) -> PlanResult:
    return PlanResult(path, True, time.perf_counter() - t0, attempts, path_length(path), message)


def _out_of_bounds(name: str, x: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> str | None:
    bad = np.nonzero((x < lower) | (x > upper))[0]
    if bad.size == 0:
        return None
    i = int(bad[0])
    return f"{name} out of bounds: coordinate {i} = {float(x[i])!r} not in [{float(lower[i])!r}, {float(upper[i])!r}]"


def plan(
    start: Sequence[float] | np.ndarray,
    goal: Sequence[float] | np.ndarray,
    lower: Sequence[float] | np.ndarray,
    upper: Sequence[float] | np.ndarray,
    is_valid: BatchValidity,
    config: PlannerConfig = PlannerConfig(),
) -> PlanResult:
    """Plan a collision-free path from ``start`` to ``goal`` inside the box ``[lower, upper]``.

    ``goal`` is one state ``(n,)`` or several ``(K, n)`` (a goal region: the path ends at whichever is
    reached; invalid ones are dropped). Raises `JaxplanError` for malformed inputs; returns
    ``success=False`` with a message for infeasible queries (start/goal out of bounds or invalid, no
    solution). Exceptions raised by ``is_valid`` propagate (also from inside OMPL callbacks, re-raised after
    ``solve``).
    """
    t0 = time.perf_counter()
    if not isinstance(config, PlannerConfig):
        raise TypeError(f"config must be a PlannerConfig, got {type(config).__name__}")
    start_a = _as_vector("start", start, None)
    n = start_a.shape[0]
    goal_arr = np.asarray(goal, dtype=np.float64) if not isinstance(goal, np.ndarray) else goal.astype(np.float64)
    goals_a = (np.stack([_as_vector(f"goal #{k}", g, n) for k, g in enumerate(goal_arr)]) if goal_arr.ndim == 2
               else _as_vector("goal", goal, n)[None])
    lower_a = _as_vector("lower", lower, n)
    upper_a = _as_vector("upper", upper, n)
    bad = np.nonzero(lower_a >= upper_a)[0]
    if bad.size:
        i = int(bad[0])
        raise InvalidInput(f"lower must be < upper: coordinate {i} has lower={float(lower_a[i])!r} >= upper={float(upper_a[i])!r}")
    if not callable(is_valid):
        raise TypeError(f"is_valid must be callable, got {is_valid!r}")

    msg = _out_of_bounds("start", start_a, lower_a, upper_a)
    if msg is not None:
        return _failure(t0, 0, msg)
    inside = [g for g in goals_a if _out_of_bounds("goal", g, lower_a, upper_a) is None]
    if not inside:
        return _failure(t0, 0, _out_of_bounds("goal", goals_a[0], lower_a, upper_a))
    goals_a = np.stack(inside)
    ends = _call_valid(is_valid, np.concatenate([start_a[None], goals_a]))
    if not ends[0]:
        return _failure(t0, 0, "start invalid")
    if not ends[1:].any():
        return _failure(t0, 0, "goal invalid" if len(goals_a) == 1 else f"all {len(goals_a)} goals invalid")
    goals_a = goals_a[ends[1:]]

    if config.try_direct:
        for g in goals_a:  # the straight segment to any goal, nearest first (they come ordered)
            direct = np.stack([start_a, g])
            if path_valid(direct, is_valid, config.resolution):
                return _success(t0, 0, direct, "direct")

    with _QuietOmpl(not config.verbose):
        if config.seed is not None:
            _set_seed(config.seed)
        prob = _build_problem(start_a, goals_a, lower_a, upper_a, is_valid, config)

        first = None
        attempts_run = 0
        trapped = None
        for _ in range(config.attempts):
            attempts_run += 1
            prob.guard.motions = 0
            first = _solve_once(prob, config.time_limit, start_a, goals_a, config.iterations)
            if first is not None:
                break
            trapped = _trapped(prob, config)
            if trapped is not None:
                break
        if first is None:
            runs = f"{attempts_run} attempt" + ("s" if attempts_run > 1 else "")
            return _failure(t0, attempts_run, f"no solution in {runs} of {config.time_limit:g} s"
                            + (f" ({trapped})" if trapped else ""))

        best = first
        for _ in range(config.repeats - 1):
            cand = _solve_once(prob, config.time_limit, start_a, goals_a, config.iterations)
            if cand is not None and path_length(cand) < path_length(best):
                best = cand

        if config.simplify:
            simplified = _simplified(prob, best, is_valid, config)
            if simplified is not None and path_valid(simplified, is_valid, config.resolution):
                return _success(t0, attempts_run, simplified, "ok")
        if path_valid(best, is_valid, config.resolution):  # guard: planned path re-validation
            return _success(t0, attempts_run, best, "ok (unsimplified)" if config.simplify else "ok")
        return _failure(t0, attempts_run, "planned path failed dense re-validation")
