"""Reading a TOML file given by the user (a campaign, a search), with errors that say how."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from asterisk_logs.errors import AsteriskError, ParameterError

__all__ = ["read_toml"]


def read_toml(path: str | Path, error: type[AsteriskError] = ParameterError) -> dict[str, Any]:
    """The table of the TOML file ``path``; ``error`` (naming the file and the fix) if it
    cannot be read or is not TOML."""
    p = Path(path)
    try:
        return tomllib.loads(p.read_text())
    except OSError as err:
        raise error(f"cannot read {p} ({err.strerror})", "give a spec file") from err
    except tomllib.TOMLDecodeError as err:
        raise error(f"{p} is not TOML ({err})", "fix the file") from err
