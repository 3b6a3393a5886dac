"""`jaxplan bench thesis` (`scripts/benchmark.py thesis`): thesis Table 5.1 and Fig 5.2 (§5.1) reproduced,
and taken further.

    python scripts/benchmark.py thesis --json benchmarks/thesis.json [--trials 50] [--seed 0]
    python scripts/benchmark.py thesis --targets 200 --obstacles 10 --json benchmarks/thesis.json

Single case (default, ``--targets 0``), as in the thesis: UR10, start = the initial configuration, one
gripper-down target between the lattice points of the default workspace (so it matches no grid pose), no
obstacles, ``--trials`` trials per configuration, RRTConnect, 2.0 s allowed, one attempt per trial. Seven
configurations run side by side in one process (interleaved per trial, so machine load hits all alike):

* ``precomputed`` — `PickPlanner.plan_approach` with the default UR10 grid (thesis §4.4);
* ``joint_constraints`` — RRTConnect in 6-D joint space inside the thesis' joint restrictions (§4.2.3.2),
  collision checks only;
* ``unconstrained`` — the same inside the joint limits;
* ``orientation_rejection`` — as ``unconstrained``, but states with tilt > 1° are invalid (what MoveIt's
  path constraints amount to: sample, then reject);
* ``orientation_projected`` — OMPL's `ProjectedStateSpace` with the tool-vertical constraint (2 equations,
  analytic Jacobian), one validity call per projected state;
* ``constrained_by_construction`` — `plan_motion` on the tool-vertical chart, as the grid's fill-in uses
  it (straight chart segment first); ``constrained_by_construction_rrt`` — the same without the straight
  segment, so that RRTConnect itself is measured.

Every configuration gets the same target; the goal configuration comes from the same analytic IK
(`solve_ik`) with the branch nearest the start that is collision-free and inside that configuration's
bounds (on the tool-vertical chart for the chart planner, as `PickPlanner` selects it). Trial ``i`` uses
OMPL seed ``1 + seed + i`` (OMPL ignores seed 0). Wall time is measured around each planning call,
overruns of the time limit included. Every returned path is densified (≤ 1° joint steps) and its maximum
tool tilt and its collision status (sphere model, no margin) are measured.

Multi-target (``--targets N --obstacles K``): N random gripper-down targets in the default workspace
(random yaw), each with K random boxes clear of the target's column and of the start (and of the target's
chart configuration), one trial per target and configuration; ``orientation_projected`` runs on the first
min(N, 20) targets only (it spends its whole time limit and more on each). File names get the suffix
``_targets{N}_obstacles{K}`` (the JSON too: `run` re-points ``args.json``, which the dispatcher writes).

Outputs next to the JSON: ``thesis_fig5_2[suffix].png`` (planning-time box plot per configuration over
successful trials, log axis, like thesis Fig 5.2) and ``thesis_table5_1[suffix].md``.

Modules: `configs` (what is compared), `cases`, `goals`, `planners` and `projected` (the planners under test),
`compare` (the interleaved trials), `stats`, `report` (figure and table), `benchmark` (`run`, the entry point).
"""

from jaxplan.bench.thesis.benchmark import run as run
from jaxplan.bench.thesis.compare import compare as compare
from jaxplan.bench.thesis.configs import CONFIGS as CONFIGS
from jaxplan.bench.thesis.configs import THESIS as THESIS

__all__ = ["CONFIGS", "THESIS", "compare", "run"]
