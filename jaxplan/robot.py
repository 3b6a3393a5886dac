"""The `Robot` pytree: a serial 6-DoF arm as the batched kinematics, collision checks and planners see it.

Kinematic layout. Fixed joints are folded away at load time (`jaxplan.description`). Every actuated joint
``i`` gets an *internal frame* ``F_i`` whose z axis is the joint axis, so the forward kinematics is one
constant transform plus one rotation about z per joint (``F_i = F_{i-1} · C_i · Rz(q_i)``), which keeps the
batched FK in `jaxplan.kinematics` short elementwise math. ``F_0`` is the URDF root link (the world frame).
URDF link poses and sphere centres are stored relative to their internal frame. The *tool* is the tool
centre point (TCP): the end effector's TCP when one is mounted, otherwise the URDF tool link.
"""

from __future__ import annotations

import dataclasses
import hashlib
from typing import Any

import jax.numpy as jnp

from jaxplan._pytree import pytree_dataclass, static, tree_fingerprint


HELD_OBJECT_REACH = 0.25
"""[m] how far a held object may extend from the tool centre point (bounds its motion between samples)."""


@pytree_dataclass
class Robot:
    """A serial arm. Arrays are leaves; names and topology are static pytree metadata."""

    name: str = static()
    """Robot name (``ur10``, ``fanuc_m20ia20m``, or the URDF's name)."""
    joint_names: tuple[str, ...] = static()
    """Actuated joints, base to tool."""
    link_names: tuple[str, ...] = static()
    """URDF links on the base→tool path, base first (plus the end effector, when mounted)."""
    link_frame: tuple[int, ...] = static()
    """Internal frame index (0 = root) each link is rigidly attached to."""
    sphere_frame: tuple[int, ...] = static()
    """Internal frame index of each collision sphere."""
    sphere_link: tuple[int, ...] = static()
    """Index into ``link_names`` of each collision sphere."""
    self_pairs: tuple[tuple[int, ...], tuple[int, ...]] = static()
    """Sphere index pairs (a, b) checked for self-collision: links neither adjacent nor disabled."""
    base_link: str = static()
    tool_link: str = static()
    """URDF link the tool (TCP) is fixed to."""
    ik_family: str = static()
    """``ur``, ``opw`` or ``numeric`` (no closed form known)."""
    model_hash: str = static()
    """SHA-256 of every file of the description (URDF, robot.toml, spheres, end effector); stored grids
    refuse a robot whose hash differs."""
    C_pattern: tuple[tuple[int, ...], ...] = static()
    """Per joint, 12 codes for the entries of (C_R row-major, C_p): 0 zero, ±1 exactly ±1, 2 general.
    The sparsity of the constant transforms is topology: the FK skips the zero and unit terms."""
    link_pattern: tuple[tuple[int, ...], ...] = static()
    """The same 12 codes for each ``T_frame_link`` (its top 3 rows)."""
    sphere_pattern: tuple[tuple[int, ...], ...] = static()
    """Per sphere, 3 codes (0 or 2) for its centre coordinates."""
    urdf_path: str = static()
    """The URDF the robot was read from (meshes for recordings and the exact coal re-check)."""
    end_effector: str = static()
    """Name of the mounted end effector, ``""`` for the bare flange."""
    end_effector_mesh: str = static()
    """Its collision mesh (in the frame of link ``link_names[-2]``), ``""`` if none."""
    grasp_symmetry: int = static()
    """How often the tool grasps the same per turn about its axis (2: parallel gripper, 0: any yaw)."""
    coupled_wide_joints: tuple[int, ...] = static()
    """Joints with more than 2π of range that a coupled limit involves: their 2π-equivalents are not alike."""
    grasp_depth: float = static()
    """How far a grasped object's top sits above the TCP [m] (between the fingers; 0 for the bare flange)."""

    C_R: jnp.ndarray
    """(dof, 3, 3) rotation of the constant transform F_{i-1} → joint i (before its z rotation)."""
    C_p: jnp.ndarray
    """(dof, 3) translation of that transform."""
    T_frame_link: jnp.ndarray
    """(num_links, 4, 4) link pose in its internal frame."""
    T_frame_tool: jnp.ndarray
    """(4, 4) tool (TCP) pose in the last internal frame."""
    sphere_center: jnp.ndarray
    """(num_spheres, 3) sphere centres in their internal frames [m]."""
    sphere_radius: jnp.ndarray
    """(num_spheres,) radii [m]."""
    lower: jnp.ndarray
    """(dof,) joint position limits [rad]."""
    upper: jnp.ndarray
    coupled_A: jnp.ndarray
    """(K, dof) coupled joint limits ``coupled_lower ≤ coupled_A · q ≤ coupled_upper`` (e.g. the FANUC
    J2/J3 stroke, measured against the ground); K = 0 when there are none."""
    coupled_lower: jnp.ndarray
    """(K,) [rad]."""
    coupled_upper: jnp.ndarray
    """(K,) [rad]."""
    velocity: jnp.ndarray
    """(dof,) joint velocity limits [rad/s]."""
    acceleration: jnp.ndarray
    """(dof,) joint acceleration limits [rad/s²] (robot.toml; makers publish none)."""
    jerk: jnp.ndarray
    """(dof,) joint jerk limits [rad/s³]; ``inf`` where the description gives none."""
    restrict_lower: jnp.ndarray
    """(dof,) joint-range restrictions of the pick task (thesis §4.2.3.2), within the limits."""
    restrict_upper: jnp.ndarray
    q_initial: jnp.ndarray
    """(dof,) folded, transport-safe initial configuration (thesis §4.2.1)."""
    q_final: jnp.ndarray
    """(dof,) place-ready final configuration (thesis §4.2.1)."""
    sphere_bound: jnp.ndarray
    """() [m] every surface point of the link (and end-effector) meshes lies within this distance of the
    sphere union (0 for full coverage); the check margin must exceed it (`jaxplan.description`)."""
    margin: jnp.ndarray
    """() [m] the robot's clearance margin against obstacles, derived from ``sphere_bound``."""
    joint_reach: jnp.ndarray
    """(dof,) [m] an upper bound on the distance of any collision sphere's centre, and of a held object
    (within `HELD_OBJECT_REACH` of the tool), from each joint's axis: a joint turning by Δ moves no sphere
    by more than ``joint_reach · Δ``. From the chain's offsets by the triangle inequality."""
    ik_params: Any
    """Parameters of the analytic IK (`URParams`, `OPWParams`) or None."""
    T_world_ikbase: jnp.ndarray
    """(4, 4) pose of the IK solver's base frame in the world (root link) frame."""
    T_iktip_tool: jnp.ndarray
    """(4, 4) tool pose in the IK solver's tip frame."""

    @property
    def dof(self) -> int:
        return len(self.joint_names)

    @property
    def num_spheres(self) -> int:
        return len(self.sphere_frame)


def with_model_hash(robot: Robot) -> Robot:
    """``robot`` with ``model_hash`` = a digest of everything the planner uses: not of file bytes (a comment
    in a file does not invalidate grids) and not of paths (a wheel and a checkout agree)."""
    h = hashlib.sha256(tree_fingerprint(dataclasses.replace(robot, urdf_path="", end_effector_mesh="", model_hash="")).encode())
    return dataclasses.replace(robot, model_hash=h.hexdigest())


def replace(robot: Robot, **changes: Any) -> Robot:
    """A copy of ``robot`` with some fields replaced (e.g. a task's restrictions or configurations); the
    model hash follows the change (unless ``model_hash`` itself is given)."""
    out = dataclasses.replace(robot, **changes)
    return out if "model_hash" in changes else with_model_hash(out)


def limit_violation(robot: Robot, q, tol: float) -> tuple[str, int, float, float, float] | None:
    """The first limit configuration ``q (dof,)`` breaks, beyond ``tol``, in NumPy (for input checks and displays,
    not batches: `jaxplan.ik.within_limits`): ``("joint", j, q_j, lower_j, upper_j)``, ``("coupled", k,
    (A q)_k, lower_k, upper_k)``, or None."""
    import numpy as np

    q = np.asarray(q, np.float64)
    lo, hi = np.asarray(robot.lower, np.float64), np.asarray(robot.upper, np.float64)
    out = np.nonzero((q < lo - tol) | (q > hi + tol))[0]
    if len(out):
        j = int(out[0])
        return "joint", j, float(q[j]), float(lo[j]), float(hi[j])
    s = np.asarray(robot.coupled_A, np.float64) @ q
    cl, cu = np.asarray(robot.coupled_lower, np.float64), np.asarray(robot.coupled_upper, np.float64)
    out = np.nonzero((s < cl - tol) | (s > cu + tol))[0]
    if len(out):
        k = int(out[0])
        return "coupled", k, float(s[k]), float(cl[k]), float(cu[k])
    return None


__all__ = ["HELD_OBJECT_REACH", "Robot", "limit_violation", "replace", "with_model_hash"]
