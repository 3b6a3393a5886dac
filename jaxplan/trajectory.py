"""Joint trajectories shaped like a control_msgs/FollowJointTrajectory goal, and labelled path pieces.

A :class:`JointTrajectory` holds points with positions, velocities, accelerations and
``time_from_start`` (``(N, dof)`` / ``(N,)`` arrays) plus the provenance of each point (which input
segment, e.g. ``stored`` or ``online``, it belongs to). Between two points the motion is along the
straight chord with constant path acceleration; :meth:`JointTrajectory.sample` evaluates that model,
:meth:`JointTrajectory.to_dict` / :meth:`JointTrajectory.to_json` write the goal.
:func:`concatenate_paths` joins labelled waypoint pieces into one path with segment starts.

The time parameterisation that produces these trajectories lives in :mod:`jaxplan.timing`.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Sequence

import numpy as np

from jaxplan._files import atomic_write

__all__ = ["GAP_TOL", "JointTrajectory", "check_waypoints", "concatenate_paths"]

GAP_TOL = 1e-6
"""Largest per-joint gap [rad] between pieces that :func:`concatenate_paths` treats as meeting."""


@dataclasses.dataclass(frozen=True)
class JointTrajectory:
    """A time-parameterised joint trajectory (a FollowJointTrajectory goal plus provenance)."""

    joint_names: tuple[str, ...]
    """(dof,) joint names, in column order."""
    positions: np.ndarray
    """(N, dof) joint positions [rad]; every point lies on the input polyline."""
    velocities: np.ndarray
    """(N, dof) joint velocities [rad/s]; zero at the first and last point."""
    accelerations: np.ndarray
    """(N, dof) joint accelerations [rad/s²] of the interval starting at each point; last point 0 (not written
    to the controller JSON by default: `to_dict`)."""
    time_from_start: np.ndarray
    """(N,) seconds, strictly increasing, starts at 0."""
    segment: np.ndarray
    """(N,) index into ``segment_labels`` of the input segment each point belongs to (a join point
    belongs to the segment that starts there)."""
    segment_labels: tuple[str, ...]
    """Label of each input segment, e.g. ``("stored", "online")``."""

    @property
    def duration(self) -> float:
        """Time of the last point [s]."""
        return float(self.time_from_start[-1])

    def __len__(self) -> int:
        return len(self.time_from_start)

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Positions ``t.shape + (dof,)`` at times ``t`` [s] (clipped to ``[0, duration]``).

        Between two points the motion is along the straight chord; the fraction covered is the cubic
        Hermite in time with the path speeds ``|velocity|`` at both points (so the speed is continuous).
        For intervals timed by the constant-acceleration model (``Δt = 2ℓ / (σ0 + σ1)``) this cubic is
        that model's quadratic, i.e. constant path acceleration.
        """
        t = np.asarray(t, dtype=np.float64)
        P = self.positions
        if len(P) == 1:
            return np.broadcast_to(P[0], t.shape + P.shape[1:]).copy()
        T = self.time_from_start
        tc = np.clip(t, 0.0, T[-1])
        i = np.clip(np.searchsorted(T, tc, side="right") - 1, 0, len(T) - 2)
        dt = T[i + 1] - T[i]
        u = (tc - T[i]) / dt
        sig = np.linalg.norm(self.velocities, axis=-1)
        ell = np.linalg.norm(P[1:] - P[:-1], axis=-1)[i]
        m0, m1 = sig[i] * dt / ell, sig[i + 1] * dt / ell  # end slopes of the fraction in unit time
        frac = (u**3 - 2 * u**2 + u) * m0 + (3 - 2 * u) * u**2 + (u**3 - u**2) * m1
        frac = np.clip(frac, 0.0, 1.0)[..., None]
        return P[i] + frac * (P[i + 1] - P[i])

    def controller_accelerations(self) -> np.ndarray:
        """``(N − 1, 2, dof)`` joint accelerations [rad/s²] at the start and the end of each interval of the cubic
        through its end positions and velocities: what a controller given positions and velocities (the JSON of
        `to_dict`) executes; linear in time in between, so these are its peaks. The time parameterization keeps
        them within the acceleration limits (`jaxplan.timing`)."""
        if len(self) < 2:
            return np.zeros((0, 2) + self.positions.shape[1:])
        q, v, h = self.positions, self.velocities, np.diff(self.time_from_start)[:, None]
        dq = q[1:] - q[:-1]
        start = (6 * dq - (4 * v[:-1] + 2 * v[1:]) * h) / h**2
        end = (-6 * dq + (2 * v[:-1] + 4 * v[1:]) * h) / h**2
        return np.stack([start, end], axis=1)

    def jerks(self) -> np.ndarray:
        """``(N, dof)`` joint jerks [rad/s³]: the slopes of the acceleration profile that passes through
        each interval's acceleration at the interval's midpoint and through 0 at both ends (at rest).

        Row ``0`` is the slope from ``t = 0`` to the first midpoint, row ``i`` the slope between the
        midpoints of intervals ``i − 1`` and ``i``, the last row the slope from the last midpoint to the
        end. This is the jerk a limit refers to in :func:`jaxplan.timing.parameterize`.
        """
        if len(self) < 2:
            return np.zeros_like(self.positions)
        dt = np.diff(self.time_from_start)
        nodes_t = np.concatenate([[0.0], self.time_from_start[:-1] + dt / 2, self.time_from_start[-1:]])
        zero = np.zeros((1, self.positions.shape[1]))
        nodes_a = np.concatenate([zero, self.accelerations[:-1], zero])
        return np.diff(nodes_a, axis=0) / np.diff(nodes_t)[:, None]

    def to_dict(self, accelerations: bool = False) -> dict:
        """A dict shaped like a control_msgs/FollowJointTrajectory goal, plus ``segments``.

        The points' ``accelerations`` are empty unless ``accelerations``: a controller that interpolates each
        interval from the positions and velocities at its ends (ros2_control's joint_trajectory_controller: a cubic
        when the accelerations are empty) then follows this trajectory's constant-acceleration intervals exactly on
        straight motions, and within the limits everywhere (`controller_accelerations`). Given one acceleration per
        point it fits quintics through them, and the interval accelerations jump at points, so those quintics
        overshoot: measured on 32 UR10 approaches, peak acceleration 1.74× the limit at the median.
        ``accelerations=True`` writes the interval accelerations (`accelerations`) for a consumer that knows what
        they are."""
        points = []
        columns = (self.positions, self.velocities, self.accelerations, self.time_from_start)
        for q, v, a, t in zip(*(c.tolist() for c in columns)):
            sec = math.floor(t)
            nanosec = int(round((t - sec) * 1e9))
            if nanosec >= 1_000_000_000:
                sec, nanosec = sec + 1, nanosec - 1_000_000_000
            points.append(
                {
                    "positions": q,
                    "velocities": v,
                    "accelerations": a if accelerations else [],
                    "time_from_start": {"sec": int(sec), "nanosec": nanosec},
                }
            )
        segments = []
        for k, label in enumerate(self.segment_labels):
            idx = np.flatnonzero(self.segment == k)
            first = int(idx[0]) if len(idx) else -1
            segments.append(
                {
                    "label": label,
                    "first_point": first,
                    "num_points": int(len(idx)),
                    "start_time": float(self.time_from_start[first]) if len(idx) else None,
                }
            )
        return {
            "trajectory": {"joint_names": list(self.joint_names), "points": points},
            "segments": segments,
        }

    @classmethod
    def from_dict(cls, d: dict) -> JointTrajectory:
        """Inverse of :meth:`to_dict` (times to the nanosecond; empty accelerations are the interval ones,
        ``(v_{i+1} − v_i) / Δt_i``)."""
        tr = d["trajectory"]
        pts = tr["points"]
        names = tuple(tr["joint_names"])
        dof = len(names)

        def col(key):
            return np.asarray([p[key] for p in pts], dtype=np.float64).reshape(len(pts), dof)

        t = np.asarray([p["time_from_start"]["sec"] + p["time_from_start"]["nanosec"] * 1e-9 for p in pts])
        seg = np.zeros(len(pts), dtype=np.int64)
        labels = []
        for k, s in enumerate(d.get("segments", [])):
            labels.append(s["label"])
            if s["num_points"] > 0:
                seg[s["first_point"] : s["first_point"] + s["num_points"]] = k
        V = col("velocities")
        if all(len(p.get("accelerations", [])) == 0 for p in pts):
            A = np.zeros_like(V)
            A[:-1] = np.diff(V, axis=0) / np.diff(t)[:, None]
        else:
            A = col("accelerations")
        return cls(names, col("positions"), V, A, t, seg, tuple(labels) or ("path",))

    def to_json(self, path: str | os.PathLike, accelerations: bool = False) -> None:
        """Write :meth:`to_dict` as JSON atomically (temporary file in the same directory, then rename)."""
        with atomic_write(path) as f:
            json.dump(self.to_dict(accelerations), f)


def check_waypoints(path, name: str = "path") -> np.ndarray:
    """``path`` as float64 ``(T, dof)`` waypoints, ``T >= 1``, all finite (else a ``ValueError`` naming ``name``)."""
    W = np.asarray(path, dtype=np.float64)
    if W.ndim != 2 or W.shape[0] < 1 or W.shape[1] < 1:
        raise ValueError(f"{name} must have shape (T, dof) with T >= 1, got shape {W.shape}")
    bad = np.argwhere(~np.isfinite(W))
    if len(bad):
        i, j = bad[0]
        raise ValueError(f"{name} has a non-finite value at waypoint {i}, joint {j}: {W[i, j]}")
    return W


def concatenate_paths(pieces: Sequence[tuple[np.ndarray, str]]) -> tuple[np.ndarray, list[tuple[int, str]]]:
    """Join labelled pieces ``[(waypoints (T_i, dof), label), ...]`` into one path.

    Each piece must start where the previous one ends (per-joint gap ≤ 1e-6 rad); the duplicated join
    waypoint is dropped. Returns the path and ``segments`` for :func:`jaxplan.timing.parameterize`: ``(start waypoint
    index, label)`` per piece, the start being the join waypoint.
    """
    pieces = list(pieces)
    if not pieces:
        raise ValueError("pieces must not be empty")
    parts, segments = [], []
    dof = None
    n = 0
    prev = None
    for k, item in enumerate(pieces):
        try:
            W, label = item
        except (TypeError, ValueError):
            raise ValueError(f"pieces[{k}] must be a (waypoints, label) pair") from None
        W = check_waypoints(W, f"pieces[{k}] ({label!r})")
        if dof is None:
            dof = W.shape[1]
        elif W.shape[1] != dof:
            raise ValueError(f"pieces[{k}] ({label!r}) has {W.shape[1]} joints, pieces[0] has {dof}")
        if prev is None:
            parts.append(W)
            segments.append((0, label))
            n = len(W)
        else:
            gap = np.abs(W[0] - prev[1])
            j = int(np.argmax(gap))
            if gap[j] > GAP_TOL:
                raise ValueError(
                    f"pieces[{k - 1}] ({prev[0]!r}) and pieces[{k}] ({label!r}) do not meet: gap {gap[j]:.3g} rad "
                    f"at joint {j} (tolerance {GAP_TOL:g})"
                )
            parts.append(W[1:])
            segments.append((n - 1, label))
            n += len(W) - 1
        prev = (label, W[-1])
    return np.concatenate(parts, axis=0), segments
