"""Executors that run a grid's cells: local worker processes, or tasks on a Ray cluster (docs/design.md §7)."""

from __future__ import annotations

import importlib.util
import logging
import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from mrsched.bench.grid import RunSpec, run_one
from mrsched.errors import InputError
from mrsched.interrupts import ignore_in_worker

log = logging.getLogger(__name__)

EXECUTORS = ("local", "ray")

Done = Callable[[RunSpec, dict[str, Any]], None]


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def check_executor(executor: str, workers: int | None, address: str | None) -> int:
    """Validate executor name, worker count and address before any run; returns the worker count to use."""
    if executor not in EXECUTORS:
        raise InputError(f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}", where="--executor")
    if workers is None:
        workers = default_workers()
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InputError(f"must be a positive integer, got {workers!r}", where="--workers")
    if address is not None and executor != "ray":
        raise InputError("--address only applies to --executor ray", where="--address")
    if executor == "ray" and importlib.util.find_spec("ray") is None:
        raise InputError("ray is not installed; pip install 'mrsched[ray]'", where="--executor")
    return workers


def failure(e: BaseException) -> dict[str, Any]:
    """A run that raised (it stalled, broke an invariant, or its worker died): ``{"failed": reason}``, one line."""
    text = str(e).strip().splitlines()
    return {"failed": f"{type(e).__name__}: {text[0] if text else ''}".rstrip(": ")}


def run_or_fail(spec: RunSpec) -> dict[str, Any]:
    """:func:`run_one`, or its :func:`failure`: one run that fails does not stop the grid."""
    try:
        return run_one(spec)
    except Exception as e:  # noqa: BLE001 - any failure of one run is recorded with its reason
        return failure(e)


def run_local(specs: list[RunSpec], workers: int, on_done: Done | None = None) -> list[dict[str, Any]]:
    """Run ``specs`` in ``workers`` local processes (in this process when 1); results in ``specs`` order.

    A run that raises gives ``{"failed": reason}`` and the others go on. On SIGINT/SIGTERM (KeyboardInterrupt or
    mrsched.interrupts.Interrupted in this process) the workers are stopped and the exception goes on up; the
    runs already handed to ``on_done`` are the ones kept."""
    results: dict[int, dict[str, Any]] = {}
    if workers == 1 or len(specs) <= 1:
        for i, spec in enumerate(specs):
            results[i] = run_or_fail(spec)
            if on_done:
                on_done(spec, results[i])
        return [results[i] for i in range(len(specs))]
    pool = ProcessPoolExecutor(max_workers=min(workers, len(specs)), initializer=ignore_in_worker)
    try:
        pending = {pool.submit(run_one, spec): i for i, spec in enumerate(specs)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                try:
                    results[i] = fut.result()
                except Exception as e:  # noqa: BLE001 - the run's own error, or its worker died
                    results[i] = failure(e)
                if on_done:
                    on_done(specs[i], results[i])
    except BaseException:
        _stop_workers(pool)
        raise
    pool.shutdown(wait=True)
    return [results[i] for i in range(len(specs))]


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the worker processes now (they ignore SIGINT: ignore_in_worker)."""
    procs = list(getattr(pool, "_processes", {}).values())  # no public handle on the workers
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=5)


def run_ray(
    specs: list[RunSpec], workers: int, address: str | None = None, on_done: Done | None = None
) -> list[dict[str, Any]]:
    """Run ``specs`` as Ray tasks: on the cluster at ``address``, else on a local one of ``workers`` CPUs."""
    try:
        import ray
    except ImportError:  # pragma: no cover - ray is an optional dependency
        raise InputError("ray is not installed; pip install 'mrsched[ray]'", where="--executor") from None
    started = False
    if not ray.is_initialized():
        if address:
            ray.init(address=address, include_dashboard=False, log_to_driver=False, logging_level=logging.WARNING)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     logging_level=logging.WARNING)
        started = True
    try:
        remote = ray.remote(num_cpus=1)(run_or_fail)
        refs = {remote.remote(spec): i for i, spec in enumerate(specs)}
        results: dict[int, dict[str, Any]] = {}
        waiting = list(refs)
        while waiting:
            ready, waiting = ray.wait(waiting, num_returns=1)
            for ref in ready:
                i = refs[ref]
                results[i] = ray.get(ref)
                if on_done:
                    on_done(specs[i], results[i])
        return [results[i] for i in range(len(specs))]
    finally:
        if started:
            ray.shutdown()


def execute(
    specs: list[RunSpec], executor: str = "local", workers: int | None = None, address: str | None = None,
    on_done: Done | None = None,
) -> list[dict[str, Any]]:
    """Run ``specs`` on the named executor; the results' order is ``specs``' order whatever finishes first."""
    n = check_executor(executor, workers, address)
    log.info("running %d runs on %s with %d workers", len(specs), executor, n)
    if executor == "ray":
        return run_ray(specs, n, address, on_done)
    return run_local(specs, n, on_done)
