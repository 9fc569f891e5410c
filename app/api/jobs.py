"""JobRegistry: the one shape of long work over REST (DESIGN.md "Jobs"): `POST` answers 202 with an id, `GET`
gives status / progress / result, `DELETE` cancels. One registry per resource (simulations, grasp searches,
design optimisations), built by the composition root.

Jobs go to the registry's own small thread pool (`threads`, default 1: the work is CPU-bound), never to the request
compute pool, so a long job does not hold a thread that answers plans. Each job carries a `Budget` (`timeout` s
from its submission, queueing included); `DELETE` cancels it (the work stops at its next checkpoint) and forgets
it. At most `max_pending` jobs are queued or running (more: 503), and the `keep` most recent finished jobs are
kept for `GET` (older ones are forgotten: 404 with the registry's own not-found error).

A job's work reports progress as `progress(fraction, **fields)`: the fields (e.g. `candidates_checked`, a growing
list of `grasps`) are merged into the job's state, so a `GET` while it runs shows partial results.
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

from app.api.errors import ServiceBusyError
from app.core.budget import Budget, within
from app.core.errors import ConflictError, HandbenchError, WorkCancelledError

Progress = Callable[..., None]  # progress(fraction, **fields shown in the job's state while it runs)
Work = Callable[[Progress], tuple[dict[str, Any], str | None, str]]  # -> (result, CSV or None, failure or "")


@dataclass
class Job:
    """One job's state (mutated by its worker thread under the registry's lock)."""

    id: str
    budget: Budget = field(repr=False)
    status: str = "queued"  # queued | running | done | failed
    progress: float = 0.0
    result: dict[str, Any] | None = field(default=None, repr=False)
    csv: str | None = field(default=None, repr=False)
    error: dict[str, Any] | None = None
    fields: dict[str, Any] = field(default_factory=dict, repr=False)  # partial results reported with progress
    created: float = field(default_factory=time.monotonic)

    def state(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "status": self.status,
            "progress": self.progress,
            **self.fields,
            "result": self.result,
            "error": self.error,
        }


def plural(noun: str) -> str:
    """ "simulation" -> "simulations", "grasp search" -> "grasp searches"."""
    return noun + ("es" if noun.endswith(("s", "sh", "ch", "x")) else "s")


class JobRegistry:
    def __init__(
        self,
        noun: str,
        not_found: type[HandbenchError],
        *,
        prefix: str = "",
        threads: int = 1,
        timeout: float = 120.0,
        max_pending: int = 4,
        keep: int = 32,
    ):
        """`noun` names the work in messages ("simulation"), `prefix` starts its ids ("sim" -> "sim-1-3fa2…";
        default: the noun's first three letters); `not_found` is the error a `GET` of an unknown id raises."""
        self.noun, self.not_found, self.prefix = noun, not_found, prefix or noun[:3]
        self.threads, self.timeout, self.max_pending, self.keep = threads, timeout, max_pending, keep
        self._lock = threading.Lock()
        self._jobs: OrderedDict[str, Job] = OrderedDict()
        self._executor: ThreadPoolExecutor | None = None
        self._count = itertools.count(1)

    def submit(self, work: Work, **fields: Any) -> Job:
        """Queue `work` (`fields`: the partial results' state before it reports any); ServiceBusyError when
        `max_pending` jobs are queued or running already."""
        with self._lock:
            pending = sum(1 for j in self._jobs.values() if j.status in ("queued", "running"))
            if pending >= self.max_pending:
                raise ServiceBusyError(
                    f"{pending} {plural(self.noun)} are queued or running (the cap is {self.max_pending}); "
                    "retry when one has finished, or DELETE one"
                )
            budget = Budget(self.timeout, what=f"the {self.noun}")
            job = Job(f"{self.prefix}-{next(self._count)}-{secrets.token_hex(4)}", budget, fields=dict(fields))
            self._jobs[job.id] = job
            self._forget_old()
            if self._executor is None:
                self._executor = ThreadPoolExecutor(self.threads, thread_name_prefix=f"handbench-{self.prefix}")
            executor = self._executor
        executor.submit(self._run, job, work)
        return job

    def get(self, job_id: str) -> Job:
        with self._lock:
            job = self._jobs.get(job_id)
        if job is None:
            raise self.not_found(
                f"no {self.noun} {job_id!r} (unknown, cancelled, or forgotten after {self.keep} newer ones)",
                field="id",
            )
        return job

    def csv_of(self, job_id: str, what: str) -> str:
        """A finished job's CSV; ConflictError (409) naming `what` it lacks while the job has none yet."""
        job = self.get(job_id)
        if job.csv is None:
            raise ConflictError(f"{self.noun} {job_id} has no {what} yet (status {job.status})", field="id")
        return job.csv

    def cancel(self, job_id: str) -> None:
        """Stop the job (if it still runs) and forget it."""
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

        def progress(fraction: float, **fields: Any) -> None:
            with self._lock:
                job.progress = min(1.0, max(job.progress, fraction))
                job.fields.update(fields)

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
            self._fail(job, "internal_error", f"the {self.noun} failed: {type(exc).__name__}: {exc}")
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
