"""Goal configurations: the same analytic IK for every configuration of the thesis benchmark."""

from __future__ import annotations

import numpy as np


def goal(robot, scene, T, q_ref, lo, hi, check, chart=None) -> np.ndarray | None:
    """The IK branch nearest ``q_ref`` (max-norm) inside ``[lo, hi]`` that ``check`` accepts; on ``chart``
    (aligned to its 2π-branch, as `PickPlanner.target_config`) when one is given."""
    from jaxplan.ik import select_branch, solve_ik
    from jaxplan.planning.chart import align_to_chart
    from jaxplan.planning.checker import states_valid

    qs, valid = solve_ik(robot, T[None], q_ref)
    valid = np.asarray(valid)
    if chart is not None:
        qs, on = align_to_chart(robot, chart, qs)
        valid = valid & np.asarray(on)
    qs = np.asarray(qs, np.float32)
    free = states_valid(robot, scene, qs[0], check)[None]
    q, found = select_branch(qs, valid & free, np.asarray(q_ref, np.float32), lo, hi)
    return np.asarray(q, np.float64)[0] if bool(np.asarray(found)[0]) else None


__all__ = ["goal"]
