"""Where the runs of a comparison, a tuning or a study are executed: a local process pool or Dask.

An executor maps a picklable function over work items and yields the results as they finish
(in any order); :func:`~.runs.run_tasks` puts the rows back in plan order. What is shipped is
the work item (a list of :class:`~.runs.RunTask`: scenario data and gains), never a bag: a
worker writes the bags itself into the output directory it is given (for Dask, a path that every
worker can write, e.g. a shared file system), or with no output directory only rows come back.

- :class:`ProcessExecutor` (the default): ``jobs`` spawned local processes (``jobs == 1``: this
  process). Used as a context manager, its pool is kept across calls (a tuning makes many).
- :class:`DaskExecutor`: a ``dask.distributed`` cluster; a ``LocalCluster`` it starts and closes
  itself, or an existing scheduler (``tcp://HOST:PORT``). A worker that dies mid-sweep costs only
  the items it held: the scheduler reschedules them on the other workers (up to Dask's
  ``distributed.scheduler.allowed-failures`` deaths per item); an item that raises is resubmitted
  ``retries`` times.

Both give the same rows (the same code runs on the same data) and the same bags, byte for byte.
"""
from __future__ import annotations

import logging
import multiprocessing
import os
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from ...core.errors import ConfigError

__all__ = ['DaskExecutor', 'EXECUTORS', 'Executor', 'ProcessExecutor', 'make_executor']

#: Names accepted by :func:`make_executor` (``--executor``).
EXECUTORS = ('process', 'dask')


class Executor:
    """Maps a function over work items; a context manager that releases what it started on exit."""

    name = 'executor'

    @property
    def workers(self) -> int:
        """How many items run at once."""
        raise NotImplementedError

    def map_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any],
                      costs: Sequence[float] | None = None) -> Iterator[Any]:
        """``fn(item)`` for every item, yielded as each finishes; ``costs`` (relative) start the
        largest items first."""
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        """Plain data for a results file's ``info``."""
        return {'executor': self.name, 'workers': self.workers}

    def close(self, *, abort: bool = False) -> None:
        """Release what this executor started (idempotent); ``abort``: stop the work still queued."""

    def cpu_seconds(self) -> float | None:
        """CPU time so far of the workers this executor keeps alive [s] (finished ones count as the
        caller's children); ``None`` where it cannot be known (workers on other machines)."""
        return None

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, exc_type: Any, *exc: Any) -> None:
        self.close(abort=exc_type is not None)  # an error or Ctrl-C does not wait for the queued runs


def _largest_first(items: Sequence[Any], costs: Sequence[float] | None) -> list[int]:
    if costs is None:
        return list(range(len(items)))
    return sorted(range(len(items)), key=lambda k: -costs[k])


class ProcessExecutor(Executor):
    """``jobs`` local processes (``multiprocessing`` spawn pool); ``jobs == 1`` runs in this process.

    Raises:
        ConfigError: ``jobs`` is not an integer >= 1.
    """

    name = 'process'

    def __init__(self, jobs: int = 1) -> None:
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise ConfigError(f'--jobs must be an integer >= 1, got {jobs!r}')
        self.jobs = jobs
        self._keep = False
        self._pool: Any = None

    @property
    def workers(self) -> int:
        return self.jobs

    def describe(self) -> dict[str, Any]:
        return {'executor': self.name, 'jobs': self.jobs}

    def __enter__(self) -> ProcessExecutor:
        self._keep = True
        return self

    def map_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any],
                      costs: Sequence[float] | None = None) -> Iterator[Any]:
        if self.jobs == 1 or len(items) <= 1:
            for item in items:
                yield fn(item)
            return
        ordered = [items[k] for k in _largest_first(items, costs)]
        if self._keep:
            if self._pool is None:
                self._pool = multiprocessing.get_context('spawn').Pool(processes=self.jobs)
            yield from self._pool.imap_unordered(fn, ordered, chunksize=1)
            return
        with multiprocessing.get_context('spawn').Pool(processes=min(self.jobs, len(items))) as pool:
            yield from pool.imap_unordered(fn, ordered, chunksize=1)

    def cpu_seconds(self) -> float | None:
        if self._pool is None:
            return 0.0
        tick = os.sysconf('SC_CLK_TCK')
        total = 0.0
        for proc in getattr(self._pool, '_pool', ()):
            try:  # fields 14 and 15 of /proc/<pid>/stat: user and system time [ticks]
                fields = Path(f'/proc/{proc.pid}/stat').read_text().rsplit(')', 1)[1].split()
            except (OSError, IndexError):
                return None  # not Linux, or a worker gone: unknown rather than too small
            total += (int(fields[11]) + int(fields[12])) / tick
        return total

    def close(self, *, abort: bool = False) -> None:
        if self._pool is not None:
            if abort:
                self._pool.terminate()
            else:
                self._pool.close()
            self._pool.join()
            self._pool = None
        self._keep = False


class DaskExecutor(Executor):
    """Items on a ``dask.distributed`` cluster.

    Args:
        scheduler: address of a running scheduler (``tcp://HOST:PORT``, started with ``dask
            scheduler``); ``None``: a ``LocalCluster`` of ``n_workers`` single-threaded worker
            processes on this machine, started on first use and closed by :meth:`close`.
        n_workers: workers of the local cluster (ignored with ``scheduler``).
        retries: how often an item that failed (its worker died, or it raised) is resubmitted.
        cluster_options: more ``LocalCluster`` keyword arguments.

    Raises:
        ConfigError: a bad argument, or ``dask.distributed`` is not installed.
    """

    name = 'dask'

    def __init__(self, scheduler: str | None = None, n_workers: int = 2, *, retries: int = 3,
                 cluster_options: Mapping[str, Any] | None = None) -> None:
        if scheduler is not None and (not isinstance(scheduler, str) or '://' not in scheduler):
            raise ConfigError(f'--scheduler must be an address like tcp://HOST:PORT, got {scheduler!r}')
        if isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1:
            raise ConfigError(f'--workers must be an integer >= 1, got {n_workers!r}')
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise ConfigError(f'retries must be an integer >= 0, got {retries!r}')
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise ConfigError('--executor dask needs dask.distributed: pip install "dask[distributed]"') from None
        self.scheduler = scheduler
        self.n_workers = n_workers
        self.retries = retries
        self.cluster_options = dict(cluster_options or {})
        self._cluster: Any = None
        self._client: Any = None

    @property
    def client(self) -> Any:
        """The ``distributed.Client`` (connects, or starts the local cluster, on first use)."""
        if self._client is None:
            from distributed import Client, LocalCluster

            if self.scheduler is None:
                options = {'n_workers': self.n_workers, 'threads_per_worker': 1, 'processes': True,
                           'dashboard_address': None, 'silence_logs': logging.ERROR, **self.cluster_options}
                self._cluster = LocalCluster(**options)
                self._client = Client(self._cluster)
            else:
                self._client = Client(self.scheduler)
        return self._client

    @property
    def workers(self) -> int:
        if self._client is None and self.scheduler is None:
            return self.n_workers
        info = self.client.scheduler_info(n_workers=-1)
        return sum(int(w.get('nthreads', 1)) for w in info.get('workers', {}).values()) or 1

    def describe(self) -> dict[str, Any]:
        return {'executor': self.name, 'scheduler': self.scheduler or 'LocalCluster', 'workers': self.workers}

    def map_unordered(self, fn: Callable[[Any], Any], items: Sequence[Any],
                      costs: Sequence[float] | None = None) -> Iterator[Any]:
        from distributed import as_completed

        if not items:
            return
        client = self.client
        order = _largest_first(items, costs)
        # higher priority starts first: the largest item gets the highest
        futures = [client.submit(fn, items[k], pure=False, retries=self.retries, priority=len(order) - rank)
                   for rank, k in enumerate(order)]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            for future in futures:
                future.release()

    def close(self, *, abort: bool = False) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_executor(kind: str = 'process', *, jobs: int = 1, scheduler: str | None = None,
                  n_workers: int | None = None) -> Executor:
    """The executor of ``--executor KIND`` (``process``: ``jobs`` processes; ``dask``: ``scheduler``,
    or a local cluster of ``n_workers`` (default ``jobs``) workers).

    Raises:
        ConfigError: an unknown kind, or ``scheduler`` with the process executor.
    """
    if kind not in EXECUTORS:
        raise ConfigError(f'--executor must be one of {", ".join(EXECUTORS)}, got {kind!r}')
    if kind == 'process':
        if scheduler is not None:
            raise ConfigError('--scheduler needs --executor dask')
        return ProcessExecutor(jobs)
    return DaskExecutor(scheduler, n_workers if n_workers is not None else jobs)
