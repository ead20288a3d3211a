"""Loading a DBC: the one place that turns cantools' failures into a named error."""

from __future__ import annotations

from os import PathLike
from typing import TYPE_CHECKING

from brake_campaign.errors import ConfigError, describe

if TYPE_CHECKING:
    from cantools.database.can import Database


def load_dbc(path: str | PathLike[str], *, strict: bool = True) -> Database:
    """Load a DBC file as a cantools CAN database.

    Parameters
    ----------
    path : path-like
        The ``.dbc`` file.
    strict : bool
        cantools' strict mode: signals that overlap or leave their message are errors. The
        campaign's own DBC is loaded strictly; a foreign DBC read by
        :func:`brake_campaign.read_recording` is not.

    Raises
    ------
    ConfigError
        The file cannot be read or is not a CAN database; the message names it.
    """
    import cantools

    try:
        db = cantools.database.load_file(str(path), database_format="dbc", strict=strict)
    except (OSError, cantools.database.UnsupportedDatabaseFormatError) as err:
        raise ConfigError(describe(f"cannot load DBC: {err}", file=path)) from err
    if not isinstance(db, cantools.database.can.Database):
        raise ConfigError(describe("not a CAN database", file=path))
    return db
