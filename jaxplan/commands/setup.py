"""Guided set-up of a work cell in the browser: robot, constraints, configurations, workspace, planner test, grid.

    jaxplan setup [--cell FILE] [--task NAME] [--robot NAME] [--out DIR] [--host 127.0.0.1] [--port 8080]
    python scripts/setup_cell.py ...   (the same, from a checkout)

Open the printed address in a browser. Everything the set-up writes (the cell file, the grid and its
recording, a draft used for checking) goes into ``--out``; it refuses file names outside it. The server listens
on localhost only unless ``--host`` says otherwise. Needs viser (``pip install 'jaxplan[gui]'``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated

from jaxplan.commands.common import integer, plain_warnings


@dataclasses.dataclass
class Args:
    """Guided set-up of a work cell in the browser: robot, constraints, configurations, workspace, planner test, grid."""

    cell: Path | None = None
    """A cell file (or a shipped cell, ur10/thesis_cell) to start from (default: a new cell for ``--robot``)."""
    task: str | None = None
    """The task of ``--cell`` to edit (default: its first)."""
    robot: str = "ur10"
    """Robot of a new cell: a shipped name or a robot.toml."""
    out: Path | None = None
    """Output directory (default: setup_out/ of the checkout, else of the current directory)."""
    host: str = "127.0.0.1"
    """Address to listen on (localhost by default; 0.0.0.0 exposes the app to the network)."""
    port: Annotated[int, integer("--port", 0, 65535)] = 8080
    """Port (0: any free port; the address is printed)."""


@plain_warnings()
def main(args: Args) -> int:
    from jaxplan.errors import InvalidInput
    from jaxplan.workdir import workdir

    try:
        from jaxplan.setup_app.app import serve
    except ImportError as e:
        raise InvalidInput(f"the set-up app needs viser: pip install 'jaxplan[gui]' ({e})") from None
    if not 0 <= args.port <= 65535:
        raise InvalidInput(f"--port {args.port}: must be in 0..65535")
    serve(args.cell, args.out or workdir() / "setup_out", args.host, args.port, task=args.task, robot=args.robot)
    return 0


__all__ = ["Args", "main"]
