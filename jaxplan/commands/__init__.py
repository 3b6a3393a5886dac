"""The jobs of the ``jaxplan`` command, one module each: a tyro ``Args`` dataclass and ``main(args) -> int``
(exit code), optionally an ``INTERRUPTED`` message for Ctrl-C. `jaxplan.cli.main` builds the subcommands
from `COMMANDS`; the scripts in ``scripts/`` call the same ``main`` through `jaxplan.cli.run`.

Adding a job is its module plus one line here.
"""

COMMANDS: dict[str, str] = {
    "grid": "jaxplan.commands.grid",
    "view": "jaxplan.commands.view",
    "pick-demo": "jaxplan.commands.pick_demo",
    "bench": "jaxplan.commands.bench",
    "setup": "jaxplan.commands.setup",
}
"""Subcommand name → module."""

__all__ = ["COMMANDS"]
