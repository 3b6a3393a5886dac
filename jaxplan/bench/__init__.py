"""The benchmarks behind ``jaxplan bench`` (``scripts/benchmark.py``): one module per benchmark, each with
``run(args) -> dict`` of figures; peers run in the same process, medians, a table on stdout, and the
dispatcher (`jaxplan.commands.bench`) writes the figures with the machine and commit as JSON.

Their extra peers (matplotlib, py-opw-kinematics, toppra, ruckig; Ray for ``scaling``) are imported where
they are used: ``pip install 'jaxplan[bench]'``.
"""

BENCHMARKS = ("kinematics", "grid", "online", "cycle", "cell", "gripper", "thesis", "scaling", "timing", "density")
"""The modules ``jaxplan.bench.<name>``."""

__all__ = ["BENCHMARKS"]
