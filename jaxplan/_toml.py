"""Reading the project's TOML data files with errors that name the file and the kind of file."""

from __future__ import annotations

import tomllib
from pathlib import Path

from jaxplan.errors import JaxplanError


def read_toml(path: str | Path, kind: str, error: type[JaxplanError] = JaxplanError) -> dict:
    """Parse ``path``; ``error`` "<kind> file not found" / "malformed <kind> file" otherwise."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except FileNotFoundError:
        raise error(f"{kind} file not found: {str(p)!r}") from None
    except IsADirectoryError:
        raise error(f"{kind} file {str(p)!r} is a directory") from None
    except UnicodeDecodeError as e:
        raise error(f"malformed {kind} file {str(p)!r}: not UTF-8 text ({e})") from None
    except tomllib.TOMLDecodeError as e:
        raise error(f"malformed {kind} file {str(p)!r}: {e}") from None
