"""Stored motions warped onto a nearby target: the short online motion folded into the stored one.

A stored approach ends at its cell's configuration ``q_c``; the pick wants ``q_t`` a few centimetres and a few
degrees of yaw away. Instead of stopping at ``q_c`` and moving on to ``q_t`` (a second rest-to-rest motion
bound by the joints' accelerations, ~1 s for a 20° wrist turn on the UR10), the offset is spread over the whole
stored motion in chart coordinates: ``u'(s) = u(s) + w(s) (u_t − u_c)`` with ``w`` rising from 0 at the start
to 1 at the end in proportion to the motion's time (each edge's slowest joint). The motion keeps the stored
shape (its way around the cell's fixed environment) and ends at the target; on a linear chart (UR) it stays
exactly on the chart, on the others it is mapped back through the chart, so the tool is vertical by
construction. A retract is warped the same way at its start. Warped motions are new motions: the pick planner
checks every one densely (collision, self-collision, tilt, limits) like any online motion.
"""

from __future__ import annotations

import numpy as np

from jaxplan.planning.chart import VerticalChart, chart_from_joints, chart_to_joints
from jaxplan.robot import Robot

END_TOL = 1e-3
"""A warped motion must end (start) within this of the requested configuration [rad], else it is dropped (a
non-linear chart maps the offset end onto another 2π-branch of the wrist)."""


def progress(paths: np.ndarray, lengths: np.ndarray, vmax: np.ndarray) -> np.ndarray:
    """Share of each padded motion ``(R, T, dof)`` done at each waypoint, by the time its edges take at the
    slowest joint's speed: ``(R, T)``, 0 at the first waypoint, 1 from the last one on."""
    P = np.asarray(paths, np.float64)
    step = np.abs(np.diff(P, axis=1) / np.asarray(vmax, np.float64)).max(-1)  # (R, T-1)
    live = np.arange(P.shape[1] - 1)[None] < (np.asarray(lengths)[:, None] - 1)
    cum = np.concatenate([np.zeros((len(P), 1)), np.cumsum(np.where(live, step, 0.0), 1)], 1)
    total = cum[:, -1:]
    even = np.minimum(np.arange(P.shape[1])[None] / np.maximum(np.asarray(lengths)[:, None] - 1, 1), 1.0)
    return np.where(total > 1e-12, cum / np.maximum(total, 1e-12), even)


def warp(robot: Robot, chart: VerticalChart, paths: np.ndarray, lengths: np.ndarray, q_new: np.ndarray,
         at_end: bool, vmax: np.ndarray, in_joints: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Motions ``paths (R, T, dof)`` (real length ``lengths (R,)``, padded with their last waypoint) moved so
    that they end (``at_end``, an approach) or start (a retract) at ``q_new (R, dof)`` instead, the other end
    kept: ``(warped (R, T, dof), ok (R,))``; ``ok`` False where the chart could not map a waypoint or the
    moved end misses ``q_new`` (by more than `END_TOL`).

    ``in_joints``: spread the offset in joint coordinates instead (the same motion on a linear chart; on another
    chart its first-order estimate, off the chart, e.g. to rank warps by their time before mapping the few that
    are checked)."""
    P = np.asarray(paths, np.float64)
    R, T, dof = P.shape
    if R == 0:
        return P.copy(), np.zeros(0, bool)
    L = np.asarray(lengths, np.int64)
    rows = np.arange(R)
    inside = (np.arange(T)[None] < L[:, None])[..., None]  # padding repeats the last real waypoint
    P = np.where(inside, P, P[rows, L - 1][:, None])
    q_new = np.asarray(q_new, np.float64)
    w = progress(P, L, vmax)
    w = w if at_end else 1.0 - w
    k = L - 1 if at_end else np.zeros(R, np.int64)
    if chart.linear or in_joints:  # joint space is the chart (up to a constant): exact on a linear chart
        W = P + w[..., None] * (q_new - P[rows, k])[:, None]
        ok = np.ones(R, bool)
    else:
        U = chart_from_joints(robot, chart, P.reshape(-1, dof)).reshape(R, T, 4).astype(np.float64)
        u_new = chart_from_joints(robot, chart, q_new).astype(np.float64)
        W = chart_to_joints(robot, chart, (U + w[..., None] * (u_new - U[rows, k])[:, None]).reshape(-1, 4))
        W = W.reshape(R, T, dof).astype(np.float64)
        ok = np.all(np.isfinite(W), axis=(1, 2)) & (np.abs(W[rows, k] - q_new).max(-1) <= END_TOL)
        kept = 0 if at_end else L - 1  # the unmoved end exactly as stored
        W[rows, kept] = P[rows, kept]
    W[rows, k] = q_new
    W = np.where(inside, W, W[rows, L - 1][:, None])
    return W, ok


__all__ = ["END_TOL", "progress", "warp"]
