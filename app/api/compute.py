"""Numerical work off the event loop, with a time limit that stops it.

Every handler that runs the core awaits `ComputePool.run`: the call runs on one of a bounded set of
threads, so the event loop keeps serving other requests. An app has two pools (`app.api.deps.Api`): the grasp
plans' own (`plan_threads`) and one for the rest (`compute_threads`). Each call carries a
`Budget` of `compute_timeout` s counted from when it was submitted (time spent queued counts): the
core checks it at every loop that can run long (`app.core.budget.checkpoint`), so work whose answer
is no longer wanted stops within a few ms of its deadline instead of running on. A call that has not
finished by then is answered with 503 `timeout` (Retry-After: 1); a queued call whose budget ran out
before it started is never started.

The pool keeps a record of what runs (`state()`), read by `GET /api/v1/health`: calls still running
`stuck_grace` s (default `STUCK_GRACE_S`) after their deadline are *stuck* (native code that does not
reach a checkpoint); when every thread is stuck the server cannot plan and health answers 503.
"""

from __future__ import annotations

import asyncio
import itertools
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TypeVar

from app.api.errors import ServiceBusyError
from app.core.budget import Budget, within
from app.core.errors import WorkCancelledError

T = TypeVar("T")

STUCK_GRACE_S = 2.0  # s past its deadline after which a running call counts as stuck (default)


@dataclass(frozen=True)
class PoolState:
    """What the compute pool is doing now, for the health check."""

    threads: int
    """Threads of the pool."""
    running: int
    """Calls running now."""
    queued: int
    """Calls submitted and not yet started."""
    stuck: int
    """Running calls more than `stuck_grace` s past their deadline."""
    oldest_s: float
    """s, age of the oldest running call (0 if none)."""
    completed: int
    """Calls finished (answer or error) since start."""
    timed_out: int
    """Calls answered 503 because their budget ran out."""
    cancelled: int
    """Calls that stopped at a checkpoint after their budget ran out (work stopped, not abandoned)."""

    @property
    def serving(self) -> bool:
        """False when every thread is held by a stuck call: no new work can start."""
        return self.stuck < self.threads


class ComputePool:
    """A thread pool for CPU work with a per-call budget; one per app."""

    def __init__(self, threads: int, timeout: float, *, stuck_grace: float = STUCK_GRACE_S):
        self.threads = threads
        self.timeout = timeout
        self.stuck_grace = stuck_grace
        self._executor: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()
        self._ids = itertools.count()
        self._running: dict[int, Budget] = {}
        self._queued = 0
        self._completed = 0
        self._timed_out = 0
        self._cancelled = 0

    @property
    def executor(self) -> ThreadPoolExecutor:
        with self._lock:
            if self._executor is None:
                self._executor = ThreadPoolExecutor(self.threads, thread_name_prefix="handbench-compute")
            return self._executor

    async def run(self, fn: Callable[..., T], *args) -> T:
        """`fn(*args)` on the pool under a budget of `timeout` s; ServiceBusyError once it runs out."""
        budget = Budget(self.timeout, what="the computation")
        with self._lock:
            self._queued += 1
        future = asyncio.get_running_loop().run_in_executor(self.executor, self._call, budget, fn, args)
        try:
            return await asyncio.wait_for(asyncio.shield(future), budget.remaining() + 0.05)
        except (TimeoutError, WorkCancelledError):
            budget.cancel()
            with self._lock:
                self._timed_out += 1
            raise ServiceBusyError(
                f"the computation did not finish within {self.timeout:g} s (HANDBENCH_COMPUTE_TIMEOUT) and was "
                "stopped; make the request smaller or retry later"
            ) from None
        except asyncio.CancelledError:
            budget.cancel()  # the client went away: stop the work too
            raise

    def _call(self, budget: Budget, fn: Callable[..., T], args: tuple) -> T:
        key = next(self._ids)
        with self._lock:
            self._queued -= 1
            self._running[key] = budget
        try:
            budget.check()  # its budget ran out while it was queued: never start it
            with within(budget):
                return fn(*args)
        except WorkCancelledError:
            with self._lock:
                self._cancelled += 1
            raise
        finally:
            with self._lock:
                del self._running[key]
                self._completed += 1

    def state(self) -> PoolState:
        """A snapshot of the pool for the health check."""
        now = time.monotonic()
        with self._lock:
            budgets = list(self._running.values())
            queued, completed, timed_out, cancelled = self._queued, self._completed, self._timed_out, self._cancelled
        stuck = sum(1 for b in budgets if now > b.deadline + self.stuck_grace)
        oldest = max((now - b.started for b in budgets), default=0.0)
        return PoolState(self.threads, len(budgets), queued, stuck, oldest, completed, timed_out, cancelled)

    def shutdown(self) -> None:
        with self._lock:
            if self._executor is not None:
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = None
