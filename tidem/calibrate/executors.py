"""Where design points run: a local process pool (default), or a Ray or Dask cluster.

Every point is an independent simulation run in a worker process.  An executor
takes a picklable function and a batch of parameter sets and yields each result
as it finishes; :func:`run_batch` adds the on-disk cache (:mod:`.cache`), one
retry of a failed point, a progress bar, and keeps the results in the order of
the batch.  A point that fails twice is reported (:class:`BatchError` names it
and its error) after the other points are done and cached; none is dropped.

* ``local``: :class:`concurrent.futures.ProcessPoolExecutor` (spawned workers:
  Taichi is initialised in each worker, never inherited); its workers live as
  long as the executor, so a worker reuses its prepared sample between points.
* ``ray``: ``pip install 'tidem[ray]'``; address from ``address`` or
  ``RAY_ADDRESS``; no address starts a local Ray instance with ``workers`` CPUs.
* ``dask``: ``pip install 'tidem[dask]'``; a scheduler address from ``address``
  or ``DASK_SCHEDULER_ADDRESS``; no address starts a local cluster of
  ``workers`` single-threaded worker processes.
* ``serial``: in this process (debugging, tests with cheap functions).
"""

from __future__ import annotations

import os
import sys
import traceback
from dataclasses import dataclass
from pathlib import Path

from ..io import progress as _progress

__all__ = ["Executor", "SerialExecutor", "LocalPool", "RayExecutor", "DaskExecutor", "make_executor",
           "run_batch", "BatchError", "PointFailure", "ExecutorUnavailable", "EXECUTORS", "ADDRESS_VARIABLES"]

EXECUTORS = ("local", "ray", "dask", "serial")
ADDRESS_VARIABLES = {"ray": "RAY_ADDRESS", "dask": "DASK_SCHEDULER_ADDRESS"}


class ExecutorUnavailable(RuntimeError):
    """The executor's library is not installed (one line, with the install command)."""


class _Failed:
    """A point's exception, carried back as a value (with its traceback text)."""

    def __init__(self, error: BaseException):
        self.message = f"{type(error).__name__}: {error}"
        self.trace = "".join(traceback.format_exception(type(error), error, error.__traceback__))


def _guarded(fn, item):
    try:
        return fn(item)
    except Exception as exc:     # reported by run_batch, with a retry
        return _Failed(exc)


@dataclass
class PointFailure:
    index: int
    parameters: dict
    message: str


class BatchError(RuntimeError):
    """Points of a batch that failed twice."""

    def __init__(self, failures: list[PointFailure]):
        self.failures = failures
        first = failures[0]
        super().__init__(f"{len(failures)} design point(s) failed twice; first: point {first.index} "
                         f"{first.parameters}: {first.message}")


class Executor:
    """Runs ``fn(item)`` for items; ``imap(fn, items)`` yields (index, result) as they finish."""

    name = "executor"
    workers = 1

    def imap(self, fn, items):
        raise NotImplementedError

    def close(self) -> None:
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class SerialExecutor(Executor):
    name = "serial"

    def imap(self, fn, items):
        for i, item in enumerate(items):
            yield i, _guarded(fn, item)


def _tidem_root() -> str:
    return str(Path(__file__).resolve().parents[2])


def _export_path() -> None:
    """Workers of a local cluster import the tidem this process imported."""
    root = _tidem_root()
    parts = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if root not in parts:
        os.environ["PYTHONPATH"] = os.pathsep.join([root] + parts)


class LocalPool(Executor):
    """A pool of ``workers`` spawned processes (default: the CPU count)."""

    name = "local"

    def __init__(self, workers: int | None = None):
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        self.workers = int(workers or os.cpu_count() or 1)
        _export_path()
        self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                         mp_context=multiprocessing.get_context("spawn"))

    def imap(self, fn, items):
        from concurrent.futures import as_completed

        futures = {self._pool.submit(_guarded, fn, item): i for i, item in enumerate(items)}
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as exc:       # the worker process died
                result = _Failed(exc)
            yield futures[future], result

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


def _cluster_library(kind: str, module: str, what: str):
    """The cluster library of an executor, or a one-line ExecutorUnavailable."""
    from importlib import import_module

    try:
        return import_module(module)
    except ImportError:
        raise ExecutorUnavailable(f"the {kind} executor needs {what}: pip install 'tidem[{kind}]'") from None


class DaskExecutor(Executor):
    """A Dask cluster at ``address`` (or ``DASK_SCHEDULER_ADDRESS``), else a local one."""

    name = "dask"

    def __init__(self, workers: int | None = None, address: str | None = None):
        distributed = _cluster_library("dask", "distributed", "dask.distributed")
        Client, LocalCluster = distributed.Client, distributed.LocalCluster
        address = address or os.environ.get(ADDRESS_VARIABLES["dask"])
        self.workers = int(workers or os.cpu_count() or 1)
        self._cluster = None
        if address:
            self._client = Client(address)
        else:
            _export_path()
            self._cluster = LocalCluster(n_workers=self.workers, threads_per_worker=1, processes=True,
                                         dashboard_address=None)
            self._client = Client(self._cluster)

    def imap(self, fn, items):
        from distributed import as_completed

        futures = [self._client.submit(_guarded, fn, item, pure=False) for item in items]
        index = {f.key: i for i, f in enumerate(futures)}
        for future in as_completed(futures):
            try:
                result = future.result()
            except Exception as exc:
                result = _Failed(exc)
            yield index[future.key], result

    def close(self) -> None:
        self._client.close()
        if self._cluster is not None:
            self._cluster.close()


class RayExecutor(Executor):
    """A Ray cluster at ``address`` (or ``RAY_ADDRESS``), else a local instance."""

    name = "ray"

    def __init__(self, workers: int | None = None, address: str | None = None):
        ray = self._ray = _cluster_library("ray", "ray", "ray")
        address = address or os.environ.get(ADDRESS_VARIABLES["ray"])
        self.workers = int(workers or os.cpu_count() or 1)
        self._started = not ray.is_initialized()
        if self._started:
            if address:
                ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
            else:
                ray.init(num_cpus=self.workers, include_dashboard=False, ignore_reinit_error=True,
                         log_to_driver=False, runtime_env={"env_vars": {"PYTHONPATH": _tidem_root()}})
        self._remote = ray.remote(num_cpus=1)(_guarded)

    def imap(self, fn, items):
        ray = self._ray
        refs = [self._remote.remote(fn, item) for item in items]
        index = {ref: i for i, ref in enumerate(refs)}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                try:
                    result = ray.get(ref)
                except Exception as exc:
                    result = _Failed(exc)
                yield index[ref], result

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()


def make_executor(kind: str = "local", workers: int | None = None, address: str | None = None) -> Executor:
    """An executor by name: local, ray, dask or serial."""
    if kind == "local":
        return LocalPool(workers)
    if kind == "serial":
        return SerialExecutor()
    if kind == "dask":
        return DaskExecutor(workers, address)
    if kind == "ray":
        return RayExecutor(workers, address)
    raise ValueError(f"unknown executor {kind!r}; allowed: {', '.join(EXECUTORS)}")


def run_batch(executor: Executor, fn, points: list[dict], cache=None, simulation: str = "",
              progress: bool = True, desc: str = "design points", log=None) -> list:
    """Results of ``fn(point)`` for every parameter set of ``points``, in order.

    Points found in ``cache`` (:class:`.cache.PointCache`, keyed by ``simulation``
    and the parameters) are not run; every other result is cached as it arrives.
    A failed point is run once more; one failing twice raises :class:`BatchError`
    once the batch is done."""
    results = [None] * len(points)
    todo = []
    for i, p in enumerate(points):
        hit = cache.get(simulation, p) if cache is not None else None
        if hit is not None:
            results[i] = hit
        else:
            todo.append(i)
    failures = []
    bar = _progress(len(todo), enabled=progress and bool(todo), desc=desc)
    try:
        retry = []
        for attempt in (0, 1):
            batch = todo if attempt == 0 else retry
            if not batch:
                break
            retry = []
            for j, result in executor.imap(fn, [points[i] for i in batch]):
                i = batch[j]
                if isinstance(result, _Failed):
                    if attempt == 0:
                        retry.append(i)
                        if log:
                            log(f"point {i} {points[i]} failed ({result.message}); retrying once")
                    else:
                        failures.append(PointFailure(i, dict(points[i]), result.message))
                        bar.update(1)
                    continue
                results[i] = result
                if cache is not None:
                    cache.put(simulation, points[i], result)
                bar.update(1)
    finally:
        bar.close()
    if failures:
        raise BatchError(sorted(failures, key=lambda f: f.index))
    return results
