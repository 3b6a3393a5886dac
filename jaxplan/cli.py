"""The scripts' entry point: tyro flags in; bad input (`JaxplanError`) → one clear line and exit 2.

Only input errors are caught: any other exception (a programming error) keeps its traceback.
"""

from __future__ import annotations

import sys
from typing import Callable, TypeVar

from jaxplan.errors import JaxplanError

A = TypeVar("A")


def run(main: Callable[[A], int], args_type: type[A], interrupted: str | None = None) -> None:
    """``sys.exit(main(tyro.cli(args_type)))``; `JaxplanError` → ``error: …`` on stderr and exit 2,
    Ctrl-C → ``interrupted`` (when given) and exit 130."""
    import tyro

    try:
        sys.exit(main(tyro.cli(args_type)))
    except JaxplanError as e:
        print(f"error: {e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        if interrupted is None:
            raise
        print(f"\n{interrupted}", file=sys.stderr)
        sys.exit(130)
