"""Reading the project's TOML data files with errors that name the file and the kind of file."""

from __future__ import annotations

import tomllib
from pathlib import Path


def read_toml(path: str | Path, kind: str) -> dict:
    """Parse ``path``; ``ValueError`` "<kind> file not found" / "malformed <kind> file" otherwise."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise ValueError(f"{kind} file not found: {str(p)!r}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"malformed {kind} file {str(p)!r}: {e}") from None
