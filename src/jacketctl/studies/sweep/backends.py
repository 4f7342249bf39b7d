"""Where a sweep's tasks run: joblib processes on this machine (:class:`LocalBackend`) or a
Dask distributed cluster (:class:`DaskBackend`); both map a function over a list of tasks and
yield ``(index, result)`` as tasks finish. Also the batching of simulations into tasks and the
progress bar. joblib, dask and tqdm are imported only when used."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterator
from typing import Any

from .config import SweepConfigError

__all__ = ["LocalBackend", "DaskBackend", "make_backend", "batches", "progress_bar"]


def _indexed(i: int, fn: Callable, arg: Any) -> tuple[int, Any]:
    return i, fn(arg)


# ------------------------------------------------------------------ backends
class LocalBackend:
    """joblib (loky processes) on n_jobs cores; n_jobs = 1 runs in this process."""

    name = "local"

    def __init__(self, n_jobs: int) -> None:
        self.n_jobs = (os.cpu_count() or 1) if n_jobs < 0 else n_jobs

    def map(self, fn: Callable, items: list) -> Iterator[tuple[int, Any]]:
        if self.n_jobs == 1 or len(items) <= 1:
            for i, x in enumerate(items):
                yield i, fn(x)
            return
        from joblib import Parallel, delayed

        par = Parallel(n_jobs=min(self.n_jobs, len(items)), return_as="generator_unordered")
        yield from par(delayed(_indexed)(i, fn, x) for i, x in enumerate(items))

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

    def map(self, fn: Callable, items: list) -> Iterator[tuple[int, Any]]:
        from distributed import as_completed

        if not items:
            return
        futs = self.client.map(_indexed, list(range(len(items))), [fn] * len(items), items,
                               pure=False)
        try:
            for fut in as_completed(futs):
                yield fut.result()
        finally:
            # an interrupted driver (Ctrl-C, a failed write) must not leave its tasks running
            # on a cluster it does not own; finished futures are released the same way
            self.client.cancel(futs)

    def close(self) -> None:
        for obj in self._own:
            obj.close()


def make_backend(backend: str, scheduler: str | None, client, n_jobs: int):
    """The backend named ``backend`` (``"local"`` or ``"dask"``, see :func:`run_sweep`)."""
    return LocalBackend(n_jobs) if backend == "local" else DaskBackend(scheduler, client, n_jobs)


def batches(tasks: list, size: int) -> list[list]:
    """``tasks`` in consecutive chunks of ``size`` (the last may be shorter): one backend task
    carries many simulations."""
    return [tasks[i : i + size] for i in range(0, len(tasks), size)]


def progress_bar(total: int, enabled: bool | None, desc: str):
    """A tqdm bar of ``total`` simulations on stderr, or None (disabled, nothing to run;
    ``enabled`` None: only when stderr is a terminal)."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled or total == 0:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="sim", file=sys.stderr, smoothing=0.1)
