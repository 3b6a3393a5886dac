"""Batched shortcutting (`jaxplan.planning.simplify`): it keeps the ends, never accepts a shortcut through an
obstacle (also one thinner than the coarse stride skips), comes near the shortest path, is deterministic, needs
few validity calls; `plan` uses it by default and OMPL's simplifier on request."""

import numpy as np
import pytest

from jaxplan.errors import InvalidInput
from jaxplan.paths import densify
from jaxplan.planning.ompl import plan, simplifier
from jaxplan.planning.params import PlannerConfig
from jaxplan.planning.simplify import shortcut_path

RES = 0.01


def box_free(lo, hi):
    """Validity outside the open box ``lo < x < hi`` (2-D), counting the calls."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)

    def valid(x):
        valid.calls += 1
        x = np.asarray(x, float)
        return ~np.all((x > lo) & (x < hi), axis=1)

    valid.calls = 0
    return valid


def wiggly(rng, via, n=40, amp=0.05):
    """A valid detour through the points ``via``, with small wiggles (what a sampling planner returns)."""
    pts = [via[0]]
    for a, b in zip(via[:-1], via[1:]):
        for t in np.linspace(0, 1, n)[1:]:
            pts.append(a + t * (b - a))
    P = np.array(pts)
    P[1:-1] += rng.uniform(-amp, amp, P[1:-1].shape) * np.array([0.0, 1.0])
    return P


def length(P):
    return float(np.linalg.norm(np.diff(P, axis=0), axis=1).sum())


def test_around_a_box_near_the_shortest_path():
    valid = box_free([1.5, -1.0], [2.5, 1.0])
    via = np.array([[0.0, 0.0], [0.5, 1.6], [3.5, 1.6], [4.0, 0.0]])
    P = wiggly(np.random.default_rng(0), via)
    assert valid(densify(P, RES)).all()
    out = shortcut_path(P, valid, RES, seed=3)
    np.testing.assert_array_equal(out[0], P[0])
    np.testing.assert_allclose(out[-1], P[-1], atol=1e-12)
    assert valid(densify(out, RES)).all()
    best = 2 * np.hypot(1.5, 1.0) + 1.0  # over the box's two top corners
    assert length(out) <= 1.05 * best < length(P)
    assert len(out) <= 6


def test_never_through_a_thin_wall():
    # A wall 3 mm thick: coarse samples (every 8th state, 8 cm apart) step over it; only the fine check sees it.
    valid = box_free([1.999, -1.0], [2.002, 1.0])
    via = np.array([[0.0, 0.0], [1.0, 1.3], [3.0, 1.3], [4.0, 0.0]])
    P = wiggly(np.random.default_rng(1), via, amp=0.02)
    assert valid(densify(P, RES)).all()
    for seed in range(4):
        out = shortcut_path(P, valid, RES, seed=seed)
        assert valid(densify(out, RES)).all()
        assert length(out) < length(P)


def test_deterministic_and_few_calls():
    valid = box_free([1.5, -1.0], [2.5, 1.0])
    P = wiggly(np.random.default_rng(2), np.array([[0.0, 0.0], [0.5, 1.6], [3.5, 1.6], [4.0, 0.0]]))
    a = shortcut_path(P, valid, RES, seed=5, rounds=10)
    calls = valid.calls
    b = shortcut_path(P, valid, RES, seed=5, rounds=10)
    np.testing.assert_array_equal(a, b)
    assert 0 < calls <= 2 * (10 + 2 * 4)  # two per round: random rounds + vertex passes before and after


def test_straight_path_is_kept():
    valid = box_free([5.0, 5.0], [6.0, 6.0])
    P = np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]])  # collinear: one straight segment
    out = shortcut_path(P, valid, RES)
    np.testing.assert_array_equal(out, P[[0, 2]])


@pytest.mark.parametrize("simplifier", ["shortcut", "ompl"])
def test_plan_simplifies_with_either(simplifier):
    valid = box_free([1.5, -1.0], [2.5, 1.0])
    cfg = PlannerConfig(time_limit=1.0, attempts=3, repeats=1, resolution=RES, seed=7, simplifier=simplifier)
    res = plan([0.0, 0.0], [4.0, 0.0], [-1.0, -3.0], [5.0, 3.0], valid, cfg)
    assert res.success and res.message == "ok"
    assert valid(densify(res.path, RES)).all()
    assert res.length <= 1.3 * (2 * np.hypot(1.5, 1.0) + 1.0)


def test_unknown_simplifier_is_named():
    with pytest.raises(InvalidInput, match="simplifier"):
        PlannerConfig(simplifier="spline")


@pytest.mark.parametrize("name", ["shortcut", "ompl"])
def test_simplifier_as_plan_runs_it(name):
    valid = box_free([1.5, -1.0], [2.5, 1.0])
    P = wiggly(np.random.default_rng(4), np.array([[0.0, 0.0], [0.5, 1.6], [3.5, 1.6], [4.0, 0.0]]))
    simplify = simplifier(P[0], P[-1][None], [-1.0, -3.0], [5.0, 3.0], valid,
                          PlannerConfig(resolution=RES, seed=3, simplifier=name))
    out = simplify(P)
    np.testing.assert_array_equal(out[[0, -1]], P[[0, -1]])
    assert valid(densify(out, RES)).all() and length(out) < 0.9 * length(P)
