"""``orientation_projected``: RRTConnect on OMPL's `ProjectedStateSpace` with the tool-vertical constraint
(2 equations, analytic Jacobian), one validity call per projected state."""

from __future__ import annotations

import math
import time

import numpy as np

from jaxplan.bench.thesis.planners import Trial


def host_chain(robot) -> tuple[np.ndarray, np.ndarray]:
    """The rotations of the robot's chain to the tool in float64 NumPy: ``C_R (dof, 3, 3)`` (each joint's fixed
    rotation, before its own about z) and the tool's ``T_frame_link (4, 4)``. Translations do not turn the tool."""
    tool = len(robot.link_names) - 1
    n = robot.link_frame[tool]
    return np.asarray(robot.C_R, np.float64)[:n], np.asarray(robot.T_frame_link[tool], np.float64)


def tool_down(chain: tuple[np.ndarray, np.ndarray], q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Constraint value and Jacobian for one ``q (dof,)`` on the host (`host_chain`): the x, y components of the
    tool z axis ``(2,)`` and their derivatives ``(2, dof)``, d z_tool / d q_i = ω_i × z_tool with ω_i the joint axis
    in the world. NumPy, not JAX: OMPL asks for both at every Newton step of every projection; 45 µs here against
    ~0.1 ms for a JAX call, overhead of ours that slowed the peer, not its method."""
    C_R, T_tool = chain
    R = np.eye(3)
    axes = np.empty((len(C_R), 3))
    for i in range(len(C_R)):
        R = R @ C_R[i]
        axes[i] = R[:, 2]
        c, s = math.cos(q[i]), math.sin(q[i])
        x, y = R[:, 0].copy(), R[:, 1]
        R[:, 0] = c * x + s * y  # R @ Rz(q_i), column by column
        R[:, 1] = c * y - s * x
    z = R @ T_tool[:3, 2]
    J = np.empty((2, len(C_R)))
    J[0] = axes[:, 1] * z[2] - axes[:, 2] * z[1]  # (ω_i × z) x and y
    J[1] = axes[:, 2] * z[0] - axes[:, 0] * z[2]
    return z[:2].copy(), J


def tool_down_constraint(robot):
    """``ob.Constraint`` (ambient 6, co-dimension 2): tool z = world −z. f and J come from one `tool_down` call,
    cached for the last ``x`` (OMPL's Newton projection asks for both at the same point)."""
    from ompl import base as ob

    chain = host_chain(robot)

    class ToolDown(ob.Constraint):
        def __init__(self):
            super().__init__(6, 2)
            self._x = None
            self.calls = 0

        def _eval(self, x):
            x = np.asarray(x, np.float64)
            if self._x is None or not np.array_equal(x, self._x):
                self.calls += 1
                self._x = x.copy()
                self._f, self._J = tool_down(chain, self._x)

        def function(self, x, out):  # noqa: D102 - OMPL API
            self._eval(x)
            out[:] = self._f

        def jacobian(self, x, out):  # noqa: D102 - OMPL API
            self._eval(x)
            out[:, :] = self._J

    return ToolDown()


def plan_projected(robot, scene, q0, qg, check, time_limit, seed) -> Trial:
    """RRTConnect on OMPL's `ProjectedStateSpace` (6-D joints, tool-vertical constraint), one validity call
    per state; the solution is interpolated on the manifold (`PathGeometric.interpolate`)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    from jaxplan.planning.checker import states_valid
    from jaxplan.planning.ompl import StateValidator

    previous = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)  # the reseed logs an error once seeds were handed out; it still applies
    try:
        ou.RNG.setSeed(int(seed))
    finally:
        ou.setLogLevel(ou.LOG_WARN)
    try:
        rvss = ob.RealVectorStateSpace(6)
        b = ob.RealVectorBounds(6)
        for i in range(6):
            b.setLow(i, float(robot.lower[i]))
            b.setHigh(i, float(robot.upper[i]))
        rvss.setBounds(b)
        con = tool_down_constraint(robot)
        css = ob.ProjectedStateSpace(rvss, con)
        csi = ob.ConstrainedSpaceInformation(css)

        def valid(state) -> bool:
            q = np.array([[state[i] for i in range(6)]], np.float32)
            return bool(states_valid(robot, scene, q, check)[0])

        svc = StateValidator(csi, valid)  # no SimpleSetup, no Python function as checker: see StateValidator
        csi.setStateValidityChecker(svc)
        csi.setup()
        s, g = css.allocState(), css.allocState()
        s.copy([float(v) for v in q0])
        g.copy([float(v) for v in qg])
        if not (con.isSatisfied(np.asarray(q0, np.float64)) and con.isSatisfied(np.asarray(qg, np.float64))):
            return Trial(False, 0.0, None, "start or goal violates the constraint")
        pdef = ob.ProblemDefinition(csi)
        pdef.setStartAndGoalStates(s, g)
        planner = og.RRTConnect(csi)
        planner.setProblemDefinition(pdef)
        planner.setup()
        t = time.perf_counter()
        status = planner.solve(float(time_limit))
        ok = status.getStatus() == ob.PlannerStatus.EXACT_SOLUTION and pdef.hasExactSolution()
        path = None
        if ok:
            pg = pdef.getSolutionPath()
            pg.interpolate()
            path = np.array([[st[i] for i in range(6)] for st in pg.getStates()], np.float64)
        dt = time.perf_counter() - t
        return Trial(bool(ok), dt, path, "ok" if ok else f"no solution in {time_limit:g} s", con.calls)
    finally:
        ou.setLogLevel(previous)


__all__ = ["host_chain", "plan_projected", "tool_down", "tool_down_constraint"]
