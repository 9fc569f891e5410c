"""Numerical work off the event loop, with a time limit.

Every handler that runs the core awaits `ComputePool.run`: the call runs on one of a bounded set of
threads (`compute_threads`), so the event loop keeps serving other requests, and a slow request does not
stall the others (the GIL is handed over every few ms). A call that has not finished after
`compute_timeout` s is answered with 503 `timeout` (Retry-After: 1). A thread cannot be killed: a
call already running completes in the background and its result is dropped, while calls still queued
are cancelled. The input caps (contacts, samples, faces, body bytes) bound how long any call can run.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from app.api.errors import ServiceBusyError

T = TypeVar("T")


class ComputePool:
    """A thread pool for CPU work with a per-call timeout; one per app."""

    def __init__(self, threads: int, timeout: float):
        self.threads = threads
        self.timeout = timeout
        self._executor: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()

    @property
    def executor(self) -> ThreadPoolExecutor:
        with self._lock:
            if self._executor is None:
                self._executor = ThreadPoolExecutor(self.threads, thread_name_prefix="handbench-compute")
            return self._executor

    async def run(self, fn: Callable[..., T], *args) -> T:
        """`fn(*args)` on the pool; ServiceBusyError after `timeout` s."""
        future = asyncio.get_running_loop().run_in_executor(self.executor, fn, *args)
        try:
            return await asyncio.wait_for(future, self.timeout)
        except TimeoutError:
            raise ServiceBusyError(
                f"the computation did not finish within {self.timeout:g} s (HANDBENCH_COMPUTE_TIMEOUT); "
                "make the request smaller or retry later"
            ) from None

    def shutdown(self) -> None:
        with self._lock:
            if self._executor is not None:
                self._executor.shutdown(wait=False, cancel_futures=True)
                self._executor = None
