"""Where a sweep's tasks run: joblib processes on this machine (:class:`LocalBackend`) or a
Dask distributed cluster (:class:`DaskBackend`); both map a function over a list of tasks and
yield ``(index, result)`` as tasks finish. Also the batching of simulations into tasks and the
progress bar. joblib, dask and tqdm are imported only when used."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable, Iterator
from itertools import chain, islice
from typing import Any

from .config import SweepConfigError

__all__ = ["LocalBackend", "DaskBackend", "make_backend", "batches", "progress_bar"]

MIN_IN_FLIGHT = 8  # Dask tasks in flight at least (see DaskBackend._window)


def _indexed(i: int, fn: Callable, arg: Any) -> tuple[int, Any]:
    return i, fn(arg)


# ------------------------------------------------------------------ backends
class LocalBackend:
    """joblib (loky processes) on n_jobs cores; n_jobs = 1 runs in this process."""

    name = "local"

    def __init__(self, n_jobs: int) -> None:
        self.n_jobs = (os.cpu_count() or 1) if n_jobs < 0 else n_jobs

    def map(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, Any]]:
        """``(index, fn(item))`` as items finish; ``items`` is consumed lazily (joblib
        dispatches two tasks per worker ahead), so a generator of tasks stays bounded."""
        it = iter(items)
        head = list(islice(it, 2))
        if self.n_jobs == 1 or len(head) <= 1:
            for i, x in enumerate(chain(head, it)):
                yield i, fn(x)
            return
        from joblib import Parallel, delayed

        par = Parallel(n_jobs=self.n_jobs, return_as="generator_unordered")
        yield from par(delayed(_indexed)(i, fn, x) for i, x in enumerate(chain(head, it)))

    def close(self) -> None:
        pass


class DaskBackend:
    """A Dask distributed client: the given one, one at ``scheduler``, or a LocalCluster."""

    name = "dask"

    def __init__(self, scheduler: str | None, client, n_jobs: int) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError:
            raise SweepConfigError("--backend dask needs dask[distributed] (pip install "
                                   "'jacketctl[cluster]')") from None
        self._own: list = []
        if client is not None:
            self.client = client
        elif scheduler:
            try:
                self.client = Client(scheduler, timeout="20s")
            except OSError as e:
                raise SweepConfigError(f"--scheduler {scheduler}: cannot connect ({e})") from None
            self._own = [self.client]
        else:
            n = (os.cpu_count() or 1) if n_jobs < 0 else n_jobs
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":0")
            self.client = Client(cluster)
            self._own = [self.client, cluster]

    def _window(self) -> int:
        """Tasks kept in flight: two per worker thread (none idles between tasks), at least
        MIN_IN_FLIGHT (a cluster still scaling up has few or no workers yet)."""
        threads = sum(w.get("nthreads", 1)
                      for w in self.client.scheduler_info().get("workers", {}).values())
        return max(MIN_IN_FLIGHT, 2 * threads)

    def map(self, fn: Callable, items: Iterable) -> Iterator[tuple[int, Any]]:
        """``(index, fn(item))`` as tasks finish. Tasks are submitted as earlier ones finish,
        a bounded window at a time: the scheduler (and the driver) never hold the payloads
        of the whole sweep. An abandoned map (an interrupted driver) cancels what is left."""
        from distributed import as_completed

        todo = enumerate(items)
        flying: set = set()
        ready = as_completed()

        def submit(k: int) -> None:
            for i, x in islice(todo, k):
                fut = self.client.submit(_indexed, i, fn, x, pure=False)
                flying.add(fut)
                ready.add(fut)

        submit(self._window())
        try:
            for fut in ready:
                result = fut.result()
                flying.discard(fut)
                submit(max(0, self._window() - len(flying)))
                yield result
        finally:
            # an interrupted driver (Ctrl-C, a failed write) must not leave its tasks running
            # on a cluster it does not own
            if flying:
                self.client.cancel(list(flying))

    def close(self) -> None:
        for obj in self._own:
            obj.close()


def make_backend(backend: str, scheduler: str | None, client, n_jobs: int):
    """The backend named ``backend`` (``"local"`` or ``"dask"``, see :func:`run_sweep`)."""
    return LocalBackend(n_jobs) if backend == "local" else DaskBackend(scheduler, client, n_jobs)


def batches(tasks: Iterable, size: int) -> Iterator[list]:
    """``tasks`` in consecutive chunks of ``size`` (the last may be shorter), lazily: one
    backend task carries many simulations."""
    it = iter(tasks)
    while chunk := list(islice(it, size)):
        yield chunk


def progress_bar(total: int, enabled: bool | None, desc: str):
    """A tqdm bar of ``total`` simulations on stderr, or None (disabled, nothing to run;
    ``enabled`` None: only when stderr is a terminal)."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="sim", file=sys.stderr, smoothing=0.1)
