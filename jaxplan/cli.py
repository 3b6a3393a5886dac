"""The command line: ``jaxplan <job> …`` (`main`, the console script) and the scripts' entry point (`run`).

Both parse tyro flags into a job's ``Args`` and call its ``main``; bad input (`JaxplanError`) → one clear
line ``error: …`` on stderr and exit 2. Only input errors are caught: any other exception (a programming
error) keeps its traceback. The jobs are the modules named in `jaxplan.commands.COMMANDS`.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Sequence
from typing import Annotated, Callable, TypeVar, Union

from jaxplan.errors import JaxplanError

A = TypeVar("A")


def _guarded(main: Callable[[A], int], args: A, interrupted: str | None) -> None:
    try:
        sys.exit(main(args))
    except JaxplanError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        if interrupted is None:
            raise
        print(f"\n{interrupted}", file=sys.stderr)
        sys.exit(130)


def run(main: Callable[[A], int], args_type: type[A], interrupted: str | None = None) -> None:
    """``sys.exit(main(tyro.cli(args_type)))``; `JaxplanError` → ``error: …`` on stderr and exit 2,
    Ctrl-C → ``interrupted`` (when given) and exit 130."""
    import tyro

    _guarded(main, tyro.cli(args_type), interrupted)


def main(argv: Sequence[str] | None = None) -> None:
    """``jaxplan <job> [flags]``: one subcommand per module in `jaxplan.commands.COMMANDS` (``jaxplan --help``
    lists them, ``jaxplan <job> --help`` their flags)."""
    import tyro

    from jaxplan.commands import COMMANDS

    mods = {name: importlib.import_module(module) for name, module in COMMANDS.items()}
    subcommands = tuple(Annotated[m.Args, tyro.conf.subcommand(name, description=_summary(m))]
                        for name, m in mods.items())
    args = tyro.cli(Union[subcommands], args=argv, prog="jaxplan",  # type: ignore[valid-type]
                    description="Batched, GPU-free motion planning for 6-DoF arms: gripper-down pick grids.")
    job = next(m for m in mods.values() if type(args) is m.Args)
    _guarded(job.main, args, getattr(job, "INTERRUPTED", None))


def _summary(module) -> str:
    """The first line of a job module's docstring."""
    return (module.__doc__ or "").strip().splitlines()[0] if module.__doc__ else ""


__all__ = ["main", "run"]
