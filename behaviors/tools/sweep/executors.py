"""Where a sweep's cases run: a local process pool (default) or Ray (this machine or a cluster).

Both executors run the same function on the same cases (:func:`run_indexed_case`: load the target
once per worker process, then :func:`~wbosc.behaviors.headless.case.run_case`), so a sweep gives
the same table on either. Cases are handed out one at a time and their results come back as they
finish (:meth:`Executor.run` yields them), which is what the progress bar counts.

* :class:`PoolExecutor`: ``jobs`` worker processes started with ``spawn`` (a fresh interpreter
  each: no simulator or JIT state forked from the parent), BLAS held to one thread per worker.
* :class:`RayExecutor`: ``ray.init()`` starts Ray on this machine (``jobs`` CPUs) or joins the
  cluster at ``address``; every case is a task of one CPU. Workers must import this same wbosc
  (install it on every node); run folders are written on the node that ran the case, at the path
  given (a shared file system keeps them in one place). Ray is an optional install
  (``pip install 'wbosc[ray]'``).
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from wbosc.behaviors.format.skill import Skill
from wbosc.behaviors.format.sweep_file import load_sweep_target
from wbosc.behaviors.format.sweeps import SweepFile
from wbosc.behaviors.headless.case import CaseResult, run_case

#: Threads each worker's numerical libraries may use: the workers are the parallelism.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


@dataclass(frozen=True)
class CaseJob:
    """What a worker needs to run one case (plain data, sent to another process)."""

    target: str  # the skill or sweep file, as given to `wbosc sweep`
    index: int
    case: dict
    out: str
    duration: float | None
    keep: str


_LOADED: dict[str, tuple[Skill, SweepFile]] = {}  # per worker process: target path -> what it loads


def run_indexed_case(job: CaseJob) -> CaseResult:
    """Run one case in this process (the target loaded once per process); a case that raises is a
    failed case with its error, never the end of the sweep."""
    try:
        if job.target not in _LOADED:
            _LOADED[job.target] = load_sweep_target(job.target)
        skill, sweep = _LOADED[job.target]
        return run_case(skill, job.index, job.case, Path(job.out), duration=job.duration,
                        expectations=sweep.expectations, keep=job.keep)
    except Exception as exc:  # a bug in one case: recorded in its row, the other cases go on
        return CaseResult(job.index, job.case, {}, False, 3, job.out, f"internal error: {type(exc).__name__}: {exc}")


class Executor(Protocol):
    workers: int

    def run(self, jobs: Sequence[CaseJob]) -> Iterator[CaseResult]:
        """Run every job; yield each result as it finishes."""

    def close(self) -> None:
        """Release the workers."""


def _one_thread_each() -> None:
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


class PoolExecutor:
    """``jobs`` local worker processes."""

    def __init__(self, jobs: int) -> None:
        self.workers = jobs
        _one_thread_each()  # inherited by the spawned workers
        self._pool = ProcessPoolExecutor(max_workers=jobs, mp_context=multiprocessing.get_context("spawn"))

    def run(self, jobs: Sequence[CaseJob]) -> Iterator[CaseResult]:
        pending: set[Future] = {self._pool.submit(run_indexed_case, job) for job in jobs}
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                yield future.result()

    def close(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)


class RayUnavailable(RuntimeError):
    """Ray is not installed, or its cluster cannot be reached."""


class RayExecutor:
    """Cases as Ray tasks: on a Ray started here with ``jobs`` CPUs (``address`` None) or on the
    cluster at ``address`` (``auto``: the one this machine belongs to)."""

    def __init__(self, address: str | None, jobs: int | None) -> None:
        try:
            import ray  # noqa: PLC0415 (optional: pip install 'wbosc[ray]')
        except ImportError as exc:
            raise RayUnavailable("--ray needs Ray: pip install 'wbosc[ray]'") from exc
        _one_thread_each()
        self._ray = ray
        self._started = not ray.is_initialized()
        try:
            if address is None:
                ray.init(num_cpus=jobs or os.cpu_count(), include_dashboard=False, log_to_driver=False,
                         runtime_env={"env_vars": {name: "1" for name in THREAD_VARIABLES}})
            else:
                ray.init(address=address, log_to_driver=False,
                         runtime_env={"env_vars": {name: "1" for name in THREAD_VARIABLES}})
        except Exception as exc:  # Ray raises bare Exceptions too (a node that timed out starting)
            raise RayUnavailable(f"cannot start or reach Ray{f' at {address}' if address else ''}: {exc}") from exc
        self.workers = int(ray.cluster_resources().get("CPU", 1)) if jobs is None or address else jobs
        self._remote = ray.remote(num_cpus=1, max_retries=0)(run_indexed_case)

    def run(self, jobs: Sequence[CaseJob]) -> Iterator[CaseResult]:
        ray = self._ray
        pending = [self._remote.remote(job) for job in jobs]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
