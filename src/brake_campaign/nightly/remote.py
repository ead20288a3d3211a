"""The functions the nightly's driver hands its executor, by name, to run on a worker.

Each calls its namesake in :mod:`brake_campaign.nightly.worker`, which a worker has imported
already (its fork server did, :mod:`brake_campaign.nightly.preload`; a Dask worker does with its
first task) and the driver never imports: a function goes to a worker pickled by its module and
name, which the driver must import, so these live in a module of their own that imports the
worker's code only when called.
"""

from __future__ import annotations

from brake_campaign.nightly.task import RunReport, RunTask


def run_task(task: RunTask) -> RunReport:
    """Redo one run, on a worker (:func:`brake_campaign.nightly.worker.run_task`). Never
    raises."""
    # start-up: +423 ms CPU if at the top (the worker's code, which the driver never runs)
    from brake_campaign.nightly.worker import run_task as run

    return run(task)


def context_problem(campaign: tuple[str, str]) -> str:
    """Why the campaign (folder, campaign key) cannot be run, or ``""``, on a worker
    (:func:`brake_campaign.nightly.worker.context_problem`)."""
    # start-up: +423 ms CPU if at the top (the worker's code, which the driver never runs)
    from brake_campaign.nightly.worker import context_problem as problem

    return problem(*campaign)
