"""``orientation_projected``: RRTConnect on OMPL's `ProjectedStateSpace` with the tool-vertical constraint
(2 equations, analytic Jacobian), one validity call per projected state."""

from __future__ import annotations

import functools
import time

import numpy as np

from jaxplan.bench.thesis.planners import Trial


def tool_down(robot, q):
    """Constraint value and Jacobian for one ``q (6,)``: the x, y components of the tool z axis ``(2,)`` and
    their derivatives ``(2, 6)``, d z_tool / d q_i = ω_i × z_tool with ω_i the joint axis in the world."""
    import jax.numpy as jnp

    from jaxplan.kinematics import jacobian_soa

    tool, J = jacobian_soa(robot, q[:, None])
    R = tool[0]
    z = jnp.stack([R[2], R[5], R[8]])[:, 0]  # (3,)
    w = J[3:, :, 0]  # (3, dof) joint axes
    dz = jnp.cross(w.T, z[None, :]).T  # (3, dof)
    return z[:2], dz[:2]


@functools.cache
def tool_down_fj():
    """`tool_down`, jitted once per process (``fj(robot, q) -> (f, J)``)."""
    import jax

    return jax.jit(tool_down)


def tool_down_constraint(robot):
    """``ob.Constraint`` (ambient 6, co-dimension 2): tool z = world −z. f and J come from one jitted call,
    cached for the last ``x`` (OMPL's Newton projection asks for both at the same point)."""
    import jax.numpy as jnp
    from ompl import base as ob

    fj = tool_down_fj()

    class ToolDown(ob.Constraint):
        def __init__(self):
            super().__init__(6, 2)
            self._x = None
            self.calls = 0

        def _eval(self, x):
            x = np.asarray(x, np.float64)
            if self._x is None or not np.array_equal(x, self._x):
                self.calls += 1
                f, J = fj(robot, jnp.asarray(x, jnp.float32))
                self._x, self._f, self._J = x.copy(), np.asarray(f, np.float64), np.asarray(J, np.float64)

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


__all__ = ["plan_projected", "tool_down", "tool_down_constraint", "tool_down_fj"]
