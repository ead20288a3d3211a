"""One exception hierarchy for everything brake_campaign reports about its input.

Every error names what a test engineer needs to act on: the file, the run, the channel, and
what was expected against what was found. Build messages with :func:`describe` so they all
read the same way.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from os import PathLike


class BrakeCampaignError(Exception):
    """Base class of every error brake_campaign raises about data, config or state."""


class InputFileError(BrakeCampaignError):
    """A raw file that cannot be read: missing, empty, truncated or of the wrong format."""


class MissingChannelError(InputFileError):
    """A file lacks a channel that the channel map requires."""


class SignalError(BrakeCampaignError):
    """Signals that were read but are unusable: non-monotonic time, NaN bursts, no pulses."""


class AlignmentError(SignalError):
    """Two clocks could not be aligned (sync pulses missing or not pairing)."""


class ConfigError(BrakeCampaignError):
    """A campaign.toml, pipeline or channel-map file that breaks its schema."""


class CampaignLayoutError(BrakeCampaignError):
    """A campaign folder that breaks the contract (run ids, run sheet rows, files)."""


class WarehouseError(BrakeCampaignError):
    """The warehouse cannot be read or written (locked, unwritable, inconsistent)."""


class ProcessingError(BrakeCampaignError):
    """A run whose signals were read but whose metrics cannot be computed."""


class RunFailure(BrakeCampaignError):
    """A run that could not be ingested; ``file`` is the file at fault, relative to the campaign."""

    def __init__(self, message: str, *, file: str = "", step: str = "ingest"):
        super().__init__(message)
        self.file = file
        self.step = step


class StatisticsError(BrakeCampaignError):
    """A runs table that cannot be compared: too few runs or strategies, unknown columns."""


class ReportError(BrakeCampaignError):
    """A report that cannot be rendered or written."""


class NightlyError(BrakeCampaignError):
    """Nothing could run: no campaign under the root, or the root is not a folder."""


class WarehouseLockedError(WarehouseError):
    """Another nightly holds the warehouse."""


class SchedulerError(BrakeCampaignError):
    """The Dask scheduler cannot be reached."""


class WorkerDiedError(BrakeCampaignError):
    """The worker process running a task died."""


class WorkerMismatchError(BrakeCampaignError):
    """A worker whose code differs from the driver's."""


class WeatherCoverageWarning(UserWarning):
    """A time at which the weather log has no valid sample within the tolerance."""


def describe(
    problem: str,
    *,
    file: str | PathLike[str] | None = None,
    run_id: str | None = None,
    channel: str | None = None,
    expected: str | None = None,
    found: str | None = None,
) -> str:
    """Compose an error message in the project's one format.

    ``describe("missing channel", file="a.mf4", run_id="r01", channel="v_correvit")``
    gives ``"a.mf4 (run r01, channel v_correvit): missing channel"``.
    """
    where = []
    if run_id is not None:
        where.append(f"run {run_id}")
    if channel is not None:
        where.append(f"channel {channel}")
    head = str(file) if file is not None else ""
    if where:
        head = f"{head} ({', '.join(where)})" if head else ", ".join(where)
    msg = f"{head}: {problem}" if head else problem
    if expected is not None:
        msg += f"; expected {expected}"
    if found is not None:
        msg += f", found {found}" if expected is not None else f"; found {found}"
    return msg


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest candidate, or ``""`` when none is close."""
    close = difflib.get_close_matches(name, list(candidates), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""
