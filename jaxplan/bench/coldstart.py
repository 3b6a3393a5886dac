"""`jaxplan bench coldstart`: seconds from a new planner process's launch to its first answered pick, with JAX's
persistent compilation cache filled by a first process (`jaxplan.bench.online.cold_start`), the median of
``--runs`` processes. Its own benchmark, so that start-up work can be measured without re-running the online one.

    jaxplan bench coldstart [--robot ur10] [--runs 5] --json benchmarks/coldstart.json
"""

from __future__ import annotations


def run(args) -> dict:
    """The dispatcher's entry point: ``args.robot``, ``args.runs`` (processes after the one that fills the cache)."""
    from jaxplan.bench.online import cold_start, default_grid

    robot, _, _ = default_grid(args.robot)  # computed here if missing, not in the timed processes
    runs = getattr(args, "runs", None) or 5
    median, each = cold_start(args.robot, runs)
    print(f"{'cold_start_s':28s} {median:.3f} (runs {' / '.join(f'{x:.2f}' for x in each)})")
    return {"robot": robot.name, "cold_start_s": median, "cold_start_runs_s": each}


__all__ = ["run"]
