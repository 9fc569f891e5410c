"""SimulationJobs: the job registry behind `/api/v1/simulations` (built by the composition root, one per app).

Runs go to their own small thread pool (`threads`, default 1: a run is CPU-bound), never to the request compute
pool, so a long run does not hold a thread that answers plans. Each job carries a `Budget` (`timeout` s from its
submission, queueing included); `DELETE` cancels it (the run stops at its next checkpoint, within 50 steps) and
forgets it. At most `max_pending` jobs are queued or running (more: 503), and the
`keep` most recent finished jobs are kept for `GET` (older ones are forgotten: 404).
"""

from __future__ import annotations

import itertools
import secrets
import threading
import time
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from app.api.errors import ServiceBusyError, SimulationNotFoundError
from app.core.budget import Budget, within
from app.core.errors import HandbenchError, WorkCancelledError

Progress = Callable[[float], None]
Work = Callable[[Progress], tuple[dict[str, Any], str, str]]  # -> (result, series CSV, failure reason or "")


@dataclass
class Job:
    """One run's state (mutated by its worker thread under the registry's lock)."""

    id: str
    budget: Budget = field(repr=False)
    status: str = "queued"  # queued | running | done | failed
    progress: float = 0.0
    result: dict[str, Any] | None = field(default=None, repr=False)
    csv: str | None = field(default=None, repr=False)
    error: dict[str, Any] | None = None
    created: float = field(default_factory=time.monotonic)

    def state(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "status": self.status,
            "progress": self.progress,
            "result": self.result,
            "error": self.error,
        }


class SimulationJobs:
    def __init__(self, *, threads: int = 1, timeout: float = 120.0, max_pending: int = 4, keep: int = 32):
        self.threads, self.timeout, self.max_pending, self.keep = threads, timeout, max_pending, keep
        self._lock = threading.Lock()
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._executor: ThreadPoolExecutor | None = None
        self._count = itertools.count(1)

    def submit(self, work: Work) -> Job:
        """Queue `work`; ServiceBusyError when `max_pending` jobs are queued or running already."""
        with self._lock:
            pending = sum(1 for j in self._jobs.values() if j.status in ("queued", "running"))
            if pending >= self.max_pending:
                raise ServiceBusyError(
                    f"{pending} simulations are queued or running (the cap is {self.max_pending}); "
                    "retry when one has finished, or DELETE one"
                )
            job = Job(f"sim-{next(self._count)}-{secrets.token_hex(4)}", Budget(self.timeout, what="the simulation"))
            self._jobs[job.id] = job
            self._forget_old()
            if self._executor is None:
                self._executor = ThreadPoolExecutor(self.threads, thread_name_prefix="handbench-sim")
            executor = self._executor
        executor.submit(self._run, job, work)
        return job

    def get(self, job_id: str) -> Job:
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise SimulationNotFoundError(
                f"no simulation {job_id!r} (unknown, cancelled, or forgotten after {self.keep} newer ones)",
                field="id",
            )
        return job

    def cancel(self, job_id: str) -> None:
        """Stop the run (if it still runs) and forget it."""
        job = self.get(job_id)
        job.budget.cancel()
        with self._lock:
            self._jobs.pop(job_id, None)

    def shutdown(self) -> None:
        with self._lock:
            for job in self._jobs.values():
                job.budget.cancel()
            if self._executor is not None:
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = None

    def _forget_old(self) -> None:
        finished = [k for k, j in self._jobs.items() if j.status in ("done", "failed")]
        for key in finished[: max(0, len(finished) - self.keep)]:
            del self._jobs[key]

    def _run(self, job: Job, work: Work) -> None:
        if job.budget.cancelled:
            return
        with self._lock:
            job.status = "running"

        def progress(fraction: float) -> None:
            job.progress = min(1.0, max(job.progress, fraction))

        try:
            with within(job.budget):
                result, csv, failure = work(progress)
        except WorkCancelledError as exc:
            self._fail(job, "cancelled" if job.budget.cancelled else "timeout", exc.message)
            return
        except HandbenchError as exc:
            self._fail(job, exc.code, exc.message, exc.field)
            return
        except Exception as exc:  # a bug must not kill the worker thread or leave the job running forever
            self._fail(job, "internal_error", f"the simulation failed: {type(exc).__name__}: {exc}")
            return
        with self._lock:
            if failure:
                job.status, job.error = "failed", {"code": "diverged", "message": failure, "field": None}
            else:
                job.status = "done"
            job.result, job.csv, job.progress = (None, None, job.progress) if failure else (result, csv, 1.0)

    def _fail(self, job: Job, code: str, message: str, field_name: str | None = None) -> None:
        with self._lock:
            job.status, job.error = "failed", {"code": code, "message": message, "field": field_name}
