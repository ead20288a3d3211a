"""A user's TOML file read with the project's errors: the file named, and what it was for."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from brake_campaign.errors import ConfigError, describe


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The table of the TOML file at ``path``; ``what`` names it in the error (``"campaign
    config"``, ``"the pipeline file"``, ...).

    Raises
    ------
    ConfigError
        ``<path>: cannot read <what>: <reason>``, or ``<path>: not valid TOML: <reason>``.
    """
    try:
        with path.open("rb") as fh:
            return tomllib.load(fh)
    except OSError as err:
        raise ConfigError(describe(f"cannot read {what}: {err.strerror}", file=path)) from err
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ConfigError(describe(f"not valid TOML: {err}", file=path)) from err
