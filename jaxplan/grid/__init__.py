"""Cell grids (thesis §4.2): computed offline (`compute`), verified (`verify`), stored (`store`).

Modules: `params` (`GridParams`), `compute` (the pipeline), `fill` (OMPL fill-in, resumable), `neighbours`
(cells served by their neighbours' motions), `shortcut` (stored motions shortened offline),
`worker` / `executors` / `ray_executor` (where the fill-in and grid tiles run), `tiles` (a grid computed in
workspace blocks, each block's whole pipeline one task), `verify` (verification and re-validation
against a new scene), `store` (`CellGrid`: orbax storage with checksums and the robot-model check).
"""

from jaxplan.grid.compute import compute_grid as compute_grid
from jaxplan.grid.compute import load_or_compute as load_or_compute
from jaxplan.grid.params import GridParams as GridParams
from jaxplan.grid.store import OK as OK
from jaxplan.grid.store import SOURCE as SOURCE
from jaxplan.grid.store import STATUS as STATUS
from jaxplan.grid.store import CellGrid as CellGrid
from jaxplan.grid.verify import revalidate as revalidate
from jaxplan.grid.verify import verify as verify

__all__ = ["OK", "SOURCE", "STATUS", "CellGrid", "GridParams", "compute_grid", "load_or_compute", "revalidate", "verify"]
