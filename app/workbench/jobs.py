"""Slow work of one tab (closing the hand, quality, plots, reading an upload) off viser's callback threads.

One worker thread per session runs one job at a time. Jobs have a kind; a newer job of a kind
replaces a pending one of the same kind (coalescing: never a backlog), and a job may wait for a
quiet spell (`delay`) so that, during a drag, quality is computed only once the drag pauses. When a
job finishes, its result is applied only if its `is_current()` still says so (the inputs it was
computed for are still the newest) and no newer job of its kind was submitted meanwhile: stale
results are dropped.

Each job runs under a `Budget` (app.core.budget) of `JOB_BUDGET_S`: a job superseded by a newer one of
its kind, cancelled, or of a closed tab stops at the core's next checkpoint instead of finishing work
whose result would be dropped, and a job that runs out of time fails with a message saying so.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from app.core.budget import Budget, within

log = logging.getLogger(__name__)

JOB_BUDGET_S = 60.0  # s one workbench job may run (a closing, a quality step, a plot, reading an upload)


@dataclass
class Job:
    kind: str
    run: Callable[[], Any]  # the slow part (worker thread)
    apply: Callable[[Any], None]  # shows the result (worker thread), if still current
    fail: Callable[[Exception], None]  # shows the error, if still current
    is_current: Callable[[], bool] = lambda: True
    label: str = ""  # shown as progress while it runs; empty: no progress indication
    not_before: float = 0.0  # time.monotonic() before which the job does not start
    seq: int = field(default=0)


class Worker:
    """A thread and its pending jobs (newest per kind)."""

    def __init__(self, name: str, on_progress: Callable[[str], None] | None = None):
        self._cond = threading.Condition()
        self._pending: dict[str, Job] = {}
        self._latest: dict[str, int] = {}  # kind -> seq of the newest submission
        self._seq = itertools.count(1)
        self._closed = False
        self._running: Job | None = None
        self._budget: Budget | None = None  # the running job's
        self._on_progress = on_progress or (lambda label: None)
        self._thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self._thread.start()

    def submit(self, job: Job, delay: float = 0.0) -> None:
        """Queue `job`, replacing a pending job of its kind; it starts no sooner than `delay` s from now."""
        with self._cond:
            if self._closed:
                return
            job.seq = next(self._seq)
            job.not_before = time.monotonic() + delay
            replaced = self._pending.get(job.kind)
            self._pending[job.kind] = job
            self._latest[job.kind] = job.seq
            self._stop_running(job.kind)
            if replaced is None or replaced.not_before > job.not_before:
                self._cond.notify()  # else the worker already wakes no later than needed: no thread switch

    def cancel(self, kind: str) -> None:
        """Forget a pending job of `kind`; a running one stops at its next checkpoint, its result dropped."""
        with self._cond:
            self._pending.pop(kind, None)
            self._latest[kind] = next(self._seq)
            self._stop_running(kind)

    @property
    def busy(self) -> tuple[str, ...]:
        """Kinds of the running and pending jobs."""
        with self._cond:
            running = (self._running.kind,) if self._running is not None else ()
            return running + tuple(k for k in self._pending if k not in running)

    def wait_idle(self, timeout: float = 10.0) -> bool:
        """Block until nothing runs or waits (tests); False on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._pending or self._running is not None:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(min(left, 0.05))
            return True

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._pending.clear()
            if self._budget is not None:
                self._budget.cancel()
            self._cond.notify_all()

    def _stop_running(self, kind: str) -> None:
        """Cancel the running job's budget if it is of `kind` (caller holds the lock)."""
        if self._running is not None and self._running.kind == kind and self._budget is not None:
            self._budget.cancel()

    def _next(self) -> Job | None:
        with self._cond:
            while not self._closed:
                now = time.monotonic()
                ready = [j for j in self._pending.values() if j.not_before <= now]
                if ready:
                    job = min(ready, key=lambda j: j.seq)
                    del self._pending[job.kind]
                    self._running = job
                    self._budget = Budget(JOB_BUDGET_S, what=job.label or f"the {job.kind} job")
                    return job
                wake = min((j.not_before for j in self._pending.values()), default=now + 1.0)
                self._cond.wait(max(wake - now, 0.001))
            return None

    def _loop(self) -> None:
        while (job := self._next()) is not None:
            if job.label:
                self._on_progress(job.label)
            with self._cond:
                budget = self._budget
            assert budget is not None
            try:
                try:
                    with within(budget):
                        result = job.run()
                except Exception as exc:  # shown to the user if still relevant; bugs are logged
                    if self._still_wanted(job):
                        job.fail(exc)
                    continue
                if self._still_wanted(job):
                    job.apply(result)
            except Exception:  # a failing apply/fail must not kill the worker
                log.exception("job %s failed while showing its result", job.kind)
            finally:
                with self._cond:
                    self._running = self._budget = None
                    self._cond.notify_all()
                if job.label:
                    self._on_progress("")

    def _still_wanted(self, job: Job) -> bool:
        with self._cond:
            if self._closed or self._latest.get(job.kind) != job.seq:
                return False
        return job.is_current()
