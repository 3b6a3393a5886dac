"""Guided set-up of a work cell (thesis §5.3): a local web app (viser) that walks through the robot, its joint
constraints, the initial and final configurations, the pick workspace, a test of the planner and the
generation of the cell file and its grid.

The GUI is thin: the cell being edited is plain data (`state`), every step is checked through the library
(`validate`, `preview`, `trial`, `generate`), and only `scene_view`, `steps` and `app` import viser, so
``import jaxplan`` and ``import jaxplan.setup_app`` load no GUI. Start it with ``jaxplan setup`` or
``scripts/setup_cell.py``, or from Python with `serve`.
"""

from __future__ import annotations

import os


def serve(cell: str | os.PathLike | None = None, out_dir: str | os.PathLike = "setup_out", host: str = "127.0.0.1",
          port: int = 8080, **kwargs):
    """Start the set-up app (`jaxplan.setup_app.app.serve`; blocks until interrupted)."""
    from jaxplan.setup_app.app import serve as _serve

    return _serve(cell=cell, out_dir=out_dir, host=host, port=port, **kwargs)


__all__ = ["serve"]
