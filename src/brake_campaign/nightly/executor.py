"""Where the per-run work runs: a local process pool, or a Dask distributed cluster.

Both map the same picklable function over the runs to redo and hand back each run's result
as soon as it is done, in whatever order the runs finish:

* :class:`LocalExecutor` (the default, ``--jobs N``): a ``ProcessPoolExecutor`` of N worker
  processes started from a fork server that has already imported the ingest code and paid
  its first-use costs (:mod:`brake_campaign.nightly.preload`); they die with the nightly (a
  killed nightly leaves no worker behind). :meth:`LocalExecutor.start` starts them as soon as
  the nightly knows there is work, so that their start-up runs while the driver prepares
  the campaigns. A worker
  that dies (a crash in a native library, the kernel's OOM killer) breaks the pool; the runs
  that were still open are then redone one at a time, each in a fresh worker, so that the run
  that kills its worker is named and the others complete.
* :class:`DaskExecutor` (``--scheduler ADDRESS``): ``distributed.Client(ADDRESS)``; the
  workers, on any machine, must see the campaign folders and the warehouse under the same
  paths as the nightly (a shared folder) and run the same brake_campaign (checked per run).
  Dask retries a task whose worker died and gives up with ``KilledWorker``. A scheduler that
  goes away during the night (its machine stops, the network fails) cancels every run not yet
  back: the results stop with :class:`~brake_campaign.errors.SchedulerError`, and the nightly
  keeps what came back before.

The campaign steps after the runs (statistics, report, index page) run on a
:class:`StepPool` of local processes of their own, forked from the same fork server, which
import the statistics and the report code while the runs run: so the steps of different
campaigns run side by side and beside the runs of others, and the driver only records them.
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
from collections.abc import Callable, Generator, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, Protocol, TypeVar

from brake_campaign.errors import BrakeCampaignError, SchedulerError, WorkerDiedError, describe

T = TypeVar("T")
Outcome = tuple[Any, Any]  # (task, result or the exception it raised)


class Executor(Protocol):
    """What runs the nightly's tasks: a local process pool or a Dask cluster."""

    description: str
    workers: int

    def start(self, n_tasks: int) -> None:
        """Get ready for ``n_tasks`` tasks (start the workers)."""

    def call(self, fn: Callable[[Any], T], arg: Any) -> T:
        """``fn(arg)`` on a worker, waited for (the task's exception is raised)."""

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]
                      ) -> Iterator[Outcome]:
        """Run ``fn`` on every task; yield each outcome as it comes."""

    def close(self) -> None:
        """Release the workers."""


def default_jobs() -> int:
    """CPUs this process may use."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


def _gone(pid: int) -> bool:
    """Whether process ``pid`` is dead (or a zombie nobody has reaped yet)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        return False
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state in ("Z", "X")


def die_with_parent(nightly_pid: int, interval_s: float = 0.5) -> None:
    """Run in each pool worker: exit as soon as the nightly that started it is gone.

    A nightly killed with SIGKILL must not leave workers behind that go on writing into the
    warehouse while the next nightly runs (nor hold its terminal). The workers are children
    of the fork server, not of the nightly, so a thread watches the nightly's pid.
    """

    def watch() -> None:
        while not _gone(nightly_pid):
            time.sleep(interval_s)
        os._exit(1)

    threading.Thread(target=watch, name="watch-nightly", daemon=True).start()


#: what the fork server imports before it forks the first worker (the per-run code, warmed)
PRELOAD = "brake_campaign.nightly.preload"


def _mp_context() -> multiprocessing.context.BaseContext:
    if "forkserver" in multiprocessing.get_all_start_methods():
        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload([PRELOAD])
        return ctx
    return multiprocessing.get_context("spawn")


def _ready() -> int:
    """A worker's answer to :meth:`LocalExecutor.start`: that it is up (its pid)."""
    return os.getpid()


class LocalExecutor:
    """A local process pool of ``jobs`` workers (see the module docs)."""

    def __init__(self, jobs: int | None = None):
        self.workers = jobs if jobs is not None else default_jobs()
        if self.workers < 1:
            raise BrakeCampaignError(describe("--jobs must be at least 1",
                                              found=str(self.workers)))
        self.description = f"local process pool, {self.workers} worker(s)"
        self._ctx = _mp_context()
        self._open: list[ProcessPoolExecutor] = []
        self._started: ProcessPoolExecutor | None = None

    def _pool(self, workers: int) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=workers, mp_context=self._ctx,
                                   initializer=die_with_parent, initargs=(os.getpid(),))

    def start(self, n_tasks: int) -> None:
        """Start workers for ``n_tasks`` runs (at most :attr:`workers`) now, without waiting
        for them: the fork server's imports and the workers' start run beside whatever the
        driver does next. :meth:`map_unordered` then uses this pool, which starts more
        workers (up to :attr:`workers`) if it is given more tasks."""
        if self._started is not None or n_tasks < 1:
            return
        pool = self._pool(self.workers)
        self._open.append(pool)
        for _ in range(min(self.workers, n_tasks)):  # a submit starts a process if none idle
            pool.submit(_ready)
        self._started = pool

    def call(self, fn: Callable[[Any], T], arg: Any) -> T:
        """``fn(arg)`` on a worker of the started pool (started now for one task if it is
        not), waited for; the task's exception is raised. A worker that dies meanwhile
        raises :class:`~brake_campaign.errors.WorkerDiedError`, and the runs then go to a
        new pool."""
        if self._started is None:
            self.start(1)
        assert self._started is not None
        try:
            return self._started.submit(fn, arg).result()
        except BrokenProcessPool as err:
            self._started.shutdown(wait=False, cancel_futures=True)
            self._started = None
            raise WorkerDiedError("the worker process died (killed, out of memory or crashed "
                                  "in a native library)") from err

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]
                      ) -> Iterator[Outcome]:
        """Submit every task now; the iterator yields each result as it is done."""
        if not tasks:
            return iter(())
        pool, self._started = self._started, None
        if pool is None:
            pool = self._pool(min(self.workers, len(tasks)))
            self._open.append(pool)
        futures: dict[Future[Any], Any] = {pool.submit(fn, t): t for t in tasks}
        return self._results(fn, pool, futures)

    def _results(self, fn: Callable[[Any], Any], pool: ProcessPoolExecutor,
                 futures: dict[Future[Any], Any]) -> Iterator[Outcome]:
        left = yield from self._drain(pool, futures)
        for task in left:  # after a worker died: one at a time, so the culprit is known
            yield from self._alone(fn, task)

    def _drain(self, pool: ProcessPoolExecutor, futures: dict[Future[Any], Any]
               ) -> Generator[Outcome, None, list[Any]]:
        """Yield results until all are in or the pool breaks; return the tasks left open."""
        unseen = set(futures)
        try:
            while unseen:
                done, _ = wait(unseen, return_when=FIRST_COMPLETED)
                for future in done:
                    unseen.discard(future)
                    try:
                        result = future.result()
                    except BrokenProcessPool:
                        unseen.add(future)
                        break
                    except Exception as err:  # the task's own exception, handed on
                        yield futures[future], err
                    else:
                        yield futures[future], result
                else:
                    continue
                break  # the pool is broken
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
        left = []
        for future in [f for f in futures if f in unseen]:  # in submission order
            if _succeeded(future):
                yield futures[future], future.result()
            else:
                left.append(futures[future])
        return left

    def _alone(self, fn: Callable[[Any], Any], task: Any) -> Iterator[Outcome]:
        pool = self._pool(1)
        try:
            result = pool.submit(fn, task).result()
        except BrokenProcessPool:
            yield task, WorkerDiedError("the worker process running this run died (killed, "
                                        "out of memory or crashed in a native library)")
        except Exception as err:  # the task's own exception, handed on
            yield task, err
        else:
            yield task, result
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        """Shut down the pools still open, cancelling what has not started."""
        for pool in self._open:
            pool.shutdown(wait=True, cancel_futures=True)
        self._open = []


def _succeeded(future: Future[Any]) -> bool:
    return future.done() and not future.cancelled() and future.exception() is None


class StepPool:
    """Local worker processes for the campaign steps (statistics, report, index page).

    Forked from the nightly's fork server like the run workers, they die with the nightly
    too; each imports the step code when it starts (``initializer``), and :meth:`warm`
    starts the first one at once, so that its imports run while the runs run. Up to
    ``workers`` processes run the steps of as many campaigns side by side. A worker that dies
    fails the step it ran (the caller records it and the next night redoes it); the pool is
    then replaced for the steps that follow.
    """

    def __init__(self, workers: int, initializer: Callable[..., None]):
        if workers < 1:
            raise BrakeCampaignError(describe("a step pool needs at least one worker",
                                              found=str(workers)))
        self.workers = workers
        self._initializer = initializer
        self._ctx = _mp_context()
        self._pool: ProcessPoolExecutor | None = None

    def _current(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.workers, mp_context=self._ctx,
                                             initializer=self._initializer,
                                             initargs=(os.getpid(),))
        return self._pool

    def warm(self) -> None:
        """Start one worker now (its imports run in the background)."""
        self._current().submit(_ready)

    def submit(self, fn: Callable[[Any], T], task: Any) -> Future[T]:
        """Run ``fn(task)`` on a step worker; a broken pool is replaced first."""
        try:
            return self._current().submit(fn, task)
        except BrokenProcessPool:
            self._discard()
            return self._current().submit(fn, task)

    def run_alone(self, fn: Callable[[Any], T], task: Any) -> T:
        """Run ``fn(task)`` in a fresh worker of its own and wait for it: after a worker died,
        so that the job that kills its worker is the only one it takes with it."""
        self._discard()  # broken: the next submit starts a new pool
        pool = ProcessPoolExecutor(max_workers=1, mp_context=self._ctx,
                                   initializer=self._initializer, initargs=(os.getpid(),))
        try:
            return pool.submit(fn, task).result()
        finally:
            pool.shutdown(wait=True, cancel_futures=True)

    def _discard(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        self._pool = None

    def close(self) -> None:
        """Shut down the pool, cancelling what has not started."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
        self._pool = None


class DaskExecutor:
    """Runs the tasks on a Dask distributed cluster (see the module docs)."""

    def __init__(self, address: str, *, timeout_s: float = 30.0):
        # start-up: +241 ms CPU if at the top (bench_startup.py --lazy-imports)
        from distributed import Client

        try:
            self.client = Client(address, timeout=timeout_s)
        except (OSError, TimeoutError) as err:
            raise SchedulerError(describe(f"cannot reach the Dask scheduler: {err}",
                                          found=address)) from err
        self.address = address
        self.workers = len(self.client.scheduler_info().get("workers", {}))
        self.description = f"Dask scheduler {address}, {self.workers} worker(s)"

    def start(self, n_tasks: int) -> None:
        """Nothing to start: the cluster's workers are up."""

    def call(self, fn: Callable[[Any], T], arg: Any) -> T:
        """``fn(arg)`` on a worker of the cluster, waited for; the task's exception is
        raised."""
        result: T = self.client.submit(fn, arg, pure=False).result()
        return result

    def map_unordered(self, fn: Callable[[Any], Any], tasks: Sequence[Any]
                      ) -> Iterator[Outcome]:
        """Submit every task now; the iterator yields each result as it is done."""
        if not tasks:
            return iter(())
        keys = [f"nightly-run-{i}-{os.getpid()}-{id(tasks)}" for i in range(len(tasks))]
        futures = self.client.map(fn, list(tasks), key=keys, pure=False)
        return self._results(futures, dict(zip(keys, tasks, strict=True)))

    def _results(self, futures: list[Any], by_key: dict[str, Any]) -> Iterator[Outcome]:
        # start-up: +241 ms CPU if at the top (bench_startup.py --lazy-imports)
        from distributed import as_completed

        try:
            for future in as_completed(futures):
                task = by_key[future.key]
                try:
                    result = future.result()
                except Exception as err:  # the task's own exception, handed on
                    if future.status == "cancelled" and self.client.status != "running":
                        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
                        raise SchedulerError(f"lost the Dask scheduler {self.address} during "
                                             f"the night ({reason})") from err
                    result = err
                yield task, result
                future.release()
        finally:
            if self.client.status == "running":
                self.client.cancel([f for f in futures if not f.done()])

    def close(self) -> None:
        """Close the client (a scheduler already gone is not an error)."""
        try:
            self.client.close(timeout=5)
        except (OSError, TimeoutError):  # the scheduler is gone already: nothing to close
            pass


def make_executor(jobs: int | None, scheduler: str | None) -> Executor:
    """``DaskExecutor(scheduler)`` if a scheduler is given, else ``LocalExecutor(jobs)``."""
    if scheduler:
        return DaskExecutor(scheduler)
    return LocalExecutor(jobs)
