"""Run the rollouts of a campaign that are not done yet, on a local process pool or on Ray.

Both backends yield rows as they finish; :func:`run_campaign` batches them into part files
(:class:`~exostab.campaign.store.CampaignStore`) every ``flush_rows`` rows or ``flush_seconds``
seconds, whichever comes first, and once more at the end or on an interruption. A run killed
outright loses at most the rows of its current batch, which a rerun recomputes.

- ``local``: ``workers`` = 1 runs in this process (the serial baseline); more use a
  :class:`concurrent.futures.ProcessPoolExecutor` with at most 2 rollouts in flight per worker.
  A worker process that dies (a crash in native code, the OOM killer) breaks the whole pool: the
  rollouts that were in flight are then rerun one by one, each in a fresh single-worker pool, so
  the one that kills its worker becomes an error row and the others their normal rows; the run
  goes on with a new pool.
- ``threads``: a thread pool in this process. MuJoCo releases the GIL in ``mj_step`` and the
  compiled kernels release it too, but the loop's Python holds it; on this project's 2-core
  machine processes are faster (``python benchmarks/campaign.py --backends local threads``).
- ``ray``: ``ray.init(address=...)`` joins a running cluster; without an address it starts a
  local Ray instance with ``workers`` CPUs. The exostab package is shipped to the workers with
  Ray's ``runtime_env`` (``py_modules``), so the nodes need its dependencies but not exostab
  itself. One task per rollout (1 CPU each). A task whose worker or node dies is retried by Ray
  (:data:`RAY_SYSTEM_RETRIES` times, on another node if its node is gone), then recorded as an
  error row.
"""

from __future__ import annotations

import concurrent.futures
import logging
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from exostab.campaign.rollout import STATUS_ERROR, error_row, run_rollout
from exostab.campaign.spec import CampaignSpec
from exostab.campaign.store import CampaignStore
from exostab.errors import ConfigError

logger = logging.getLogger(__name__)

BACKENDS = ("local", "threads", "ray")
RAY_SYSTEM_RETRIES = 3
"""Times Ray reruns a rollout whose worker process or node died (not one that raised: a rollout
that raises is already an error row)."""


@dataclass(frozen=True)
class RunSummary:
    """What one run did: total rollouts of the spec, already_done before it, ran now, errors
    among them, wall_time [s], rate [rollouts/s] of this run, backend, workers."""

    total: int
    already_done: int
    ran: int
    errors: int
    wall_time: float
    backend: str
    workers: int

    @property
    def rate(self) -> float:
        """Rollouts per second of this run."""
        return self.ran / self.wall_time if self.wall_time > 0 else 0.0

    @property
    def complete(self) -> bool:
        """Every rollout of the spec now has a row."""
        return self.already_done + self.ran >= self.total


def _local_rows(spec: CampaignSpec, indices: list[int], workers: int) -> Iterator[dict[str, Any]]:
    if workers == 1:
        for index in indices:
            yield run_rollout(spec, index)
        return
    yield from _pool_rows(spec, indices, workers, concurrent.futures.ProcessPoolExecutor)


def _thread_rows(spec: CampaignSpec, indices: list[int], workers: int) -> Iterator[dict[str, Any]]:
    yield from _pool_rows(spec, indices, workers, concurrent.futures.ThreadPoolExecutor)


def _pool_rows(
    spec: CampaignSpec,
    indices: list[int],
    workers: int,
    make_pool: Callable[..., concurrent.futures.Executor],
) -> Iterator[dict[str, Any]]:
    """Rows from a pool of ``workers`` (processes or threads), at most 2 rollouts in flight per
    worker; a broken process pool is handled as the module docstring says."""
    pending = iter(indices)
    pool = make_pool(max_workers=workers)
    in_flight: dict[concurrent.futures.Future, int] = {}

    def submit() -> None:
        following = next(pending, None)
        if following is not None:
            in_flight[pool.submit(run_rollout, spec, following)] = following

    try:
        for _ in range(2 * workers):
            submit()
        while in_flight:
            done, _ = concurrent.futures.wait(in_flight, return_when=concurrent.futures.FIRST_COMPLETED)
            broken = False
            for future in done:
                try:
                    row = future.result()
                except concurrent.futures.process.BrokenProcessPool:
                    broken = True
                    continue
                in_flight.pop(future)
                yield row
                submit()
            if broken:
                # The pool is unusable and every rollout in it is lost: find the culprit.
                suspects = sorted(in_flight.values())
                in_flight.clear()
                pool.shutdown(wait=False, cancel_futures=True)
                logger.warning("a worker process died; rerunning rollouts %s one by one", suspects)
                for index in suspects:
                    yield _isolated_rollout(spec, index)
                pool = make_pool(max_workers=workers)
                for _ in range(2 * workers):
                    submit()
    finally:
        pool.shutdown(wait=False, cancel_futures=True)


def _isolated_rollout(spec: CampaignSpec, index: int) -> dict[str, Any]:
    """Rollout ``index`` in a fresh single-worker pool: its row, or an error row if its worker
    process dies."""
    with concurrent.futures.ProcessPoolExecutor(max_workers=1) as pool:
        future = pool.submit(run_rollout, spec, index)
        try:
            return future.result()
        except concurrent.futures.process.BrokenProcessPool:
            logger.warning("rollout %d killed its worker process", index)
            return error_row(spec, index, "WorkerDied: the worker process running this rollout died")


def package_runtime_env() -> dict[str, Any]:
    """Ray ``runtime_env`` that ships this exostab package (its source directory) to every
    worker, so a cluster whose nodes do not have exostab installed can run a campaign."""
    import exostab

    return {"py_modules": [str(Path(exostab.__file__).resolve().parent)]}


def _ray_rows(
    spec: CampaignSpec, indices: list[int], workers: int, address: str | None
) -> Iterator[dict[str, Any]]:
    try:
        import ray
    except ImportError:
        raise ConfigError("--backend ray: needs the ray extra (pip install 'exostab[ray]')") from None
    runtime_env = package_runtime_env()
    if address:
        ray.init(address=address, runtime_env=runtime_env, logging_level=logging.WARNING)
    else:
        # "local": a new instance even when another Ray cluster runs on this machine (without it
        # ray.init joins that cluster, and refuses num_cpus there).
        ray.init(
            address="local",
            num_cpus=workers,
            include_dashboard=False,
            runtime_env=runtime_env,
            logging_level=logging.WARNING,
        )
    try:
        cpus = max(1, int(ray.cluster_resources().get("CPU", workers)))
        # Retried only for system failures (a dead worker or node); run_rollout itself returns
        # an error row instead of raising.
        remote = ray.remote(num_cpus=1, max_retries=RAY_SYSTEM_RETRIES)(run_rollout)
        spec_ref = ray.put(spec)
        pending = iter(indices)
        in_flight = {}
        for index in pending:
            in_flight[remote.remote(spec_ref, index)] = index
            if len(in_flight) >= 2 * cpus:
                break
        while in_flight:
            done, _ = ray.wait(list(in_flight), num_returns=1)
            for ref in done:
                index = in_flight.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as error:
                    # The task's worker died (e.g. out of memory): record it like a Python error.
                    yield error_row(spec, index, f"{type(error).__name__}: {error}".splitlines()[0])
                following = next(pending, None)
                if following is not None:
                    in_flight[remote.remote(spec_ref, following)] = following
    finally:
        ray.shutdown()


def _check_backend(backend: str, workers: int) -> None:
    if backend not in BACKENDS:
        raise ConfigError(f"--backend: expected one of {', '.join(BACKENDS)}, got {backend!r}")
    if workers < 1:
        raise ConfigError(f"--workers: expected an integer ≥ 1, got {workers}")


def iterate_rows(
    spec: CampaignSpec,
    indices: Iterable[int],
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
) -> Iterator[dict[str, Any]]:
    """Rows of ``indices`` in completion order, computed on ``backend``."""
    indices = list(indices)
    _check_backend(backend, workers)
    if not indices:
        return iter(())
    if backend == "ray":
        return _ray_rows(spec, indices, workers, address)
    if backend == "threads":
        return _thread_rows(spec, indices, workers)
    return _local_rows(spec, indices, workers)


def run_campaign(
    spec: CampaignSpec,
    out_dir: Path | str,
    workers: int = 1,
    backend: str = "local",
    address: str | None = None,
    flush_rows: int = 20,
    flush_seconds: float = 30.0,
    retry_errors: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> RunSummary:
    """Run every rollout of ``spec`` that ``out_dir`` does not hold yet (``retry_errors``: also
    those whose row is an error). ``progress(done, total)`` after each row (done counts the
    rows already there)."""
    # Checked before the store is opened: bad arguments write nothing.
    _check_backend(backend, workers)
    if flush_rows < 1:
        raise ConfigError(f"--flush-rows: expected an integer ≥ 1, got {flush_rows}")
    start = time.perf_counter()
    with CampaignStore(out_dir, spec) as store:
        done = store.done_indices(include_errors=not retry_errors)
        todo = [index for index in range(spec.rollouts) if index not in done]
        already = spec.rollouts - len(todo)
        logger.info(
            "campaign %s: %d of %d rollouts done, %d to run", spec.name, already, spec.rollouts, len(todo)
        )
        if progress:
            progress(already, spec.rollouts)
        buffer: list[dict[str, Any]] = []
        ran = errors = 0
        last_flush = time.monotonic()
        rows = iterate_rows(spec, todo, workers, backend, address)
        try:
            for row in rows:
                buffer.append(row)
                ran += 1
                errors += row["status"] == STATUS_ERROR
                if len(buffer) >= flush_rows or time.monotonic() - last_flush >= flush_seconds:
                    store.write_part(buffer)
                    buffer, last_flush = [], time.monotonic()
                if progress:
                    progress(already + ran, spec.rollouts)
        finally:
            # Also on Ctrl-C or a failure: the finished rows are kept, and the pool is stopped.
            close = getattr(rows, "close", None)
            if close is not None:
                close()
            store.write_part(buffer)
    return RunSummary(
        total=spec.rollouts,
        already_done=already,
        ran=ran,
        errors=errors,
        wall_time=time.perf_counter() - start,
        backend=backend,
        workers=workers,
    )
