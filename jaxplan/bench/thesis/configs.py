"""What the thesis benchmark compares: the seven configurations, the tilt tolerance, and the thesis'
own figures (Table 5.1) it is set against."""

CONFIGS = (
    "precomputed",
    "joint_constraints",
    "unconstrained",
    "orientation_rejection",
    "orientation_projected",
    "constrained_by_construction",
    "constrained_by_construction_rrt",
)
"""The configurations, in the order of the table and the figure (see `jaxplan.bench.thesis`)."""
THESIS = {
    "source": "thesis Table 5.1 (UR10, one target, no obstacles, 50 trials, MoveIt RRTConnect, 2.0 s, 1 attempt)",
    "trials": 50,
    "precomputed": 47,
    "joint_constraints": 48,
    "unconstrained": 46,
    "orientation_constraint": 6,
    "orientation_constraint_note": "all 6 successes used the full 2.0 s; mapped to orientation_rejection here",
}
"""Thesis Table 5.1, as recorded in the JSON."""
THESIS_ROW = {"precomputed": 47, "joint_constraints": 48, "unconstrained": 46, "orientation_rejection": 6}
"""Thesis successes out of 50 per configuration of ours (the table's thesis column)."""
TILT_TOL_DEG = 1.0
"""Largest tool tilt [deg] a path may have to count as gripper-down."""
PROJECTED_MAX_TARGETS = 20
"""``orientation_projected`` runs on the first this many random targets only (time budget)."""

__all__ = ["CONFIGS", "PROJECTED_MAX_TARGETS", "THESIS", "THESIS_ROW", "TILT_TOL_DEG"]
