"""Cooperative time budgets: long numerical work stops when its caller no longer wants the answer.

A thread cannot be killed, so work that must be stoppable checks its budget: every loop of the core
that can run long (closing steps, placement candidates, the iterative grasp-force planner, force maps,
trajectories, hand building) calls `checkpoint()`, which raises `WorkCancelledError` once the budget
of the calling thread has run out or was cancelled. Outside a budget `checkpoint()` does nothing, so
scripts and tests run the core unchanged. A checkpoint costs a thread-local lookup and a clock read
(well under a microsecond); call it once per iteration of a loop whose body does real work.

    b = Budget(10.0)               # s from now; the caller keeps it and may cancel() it
    with within(b):
        plan_grasp(...)            # raises WorkCancelledError at the first checkpoint past the budget

Code that calls out of the process (the upload parser, app.storage) asks `remaining()` for the time
it may still wait, and calls `checkpoint()` just before an irreversible step (committing an upload),
so work answered with an error is never completed afterwards.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager

from app.core.errors import WorkCancelledError

_local = threading.local()


class Budget:
    """A deadline (monotonic clock) and a cancel flag, shared by the caller and the thread doing the work."""

    def __init__(self, seconds: float = math.inf, *, what: str = "the computation"):
        self.seconds = float(seconds)
        self.what = what
        self.started = time.monotonic()
        self.deadline = self.started + self.seconds
        self._cancelled = threading.Event()

    def cancel(self) -> None:
        """Ask the work to stop at its next checkpoint (thread-safe)."""
        self._cancelled.set()

    @property
    def cancelled(self) -> bool:
        return self._cancelled.is_set()

    def remaining(self) -> float:
        """s left before the deadline (0 once cancelled or expired)."""
        if self._cancelled.is_set():
            return 0.0
        return max(0.0, self.deadline - time.monotonic())

    def expired(self) -> bool:
        """True once the deadline has passed or the budget was cancelled."""
        return self._cancelled.is_set() or time.monotonic() >= self.deadline

    def check(self) -> None:
        """WorkCancelledError if the budget has run out or was cancelled."""
        if self._cancelled.is_set():
            raise WorkCancelledError(f"{self.what} was cancelled")
        if time.monotonic() >= self.deadline:
            raise WorkCancelledError(f"{self.what} did not finish within its budget of {self.seconds:g} s")


@contextmanager
def within(budget: Budget) -> Iterator[Budget]:
    """Run the body under `budget` on this thread (nested budgets: the innermost one is checked)."""
    previous = getattr(_local, "budget", None)
    _local.budget = budget
    try:
        yield budget
    finally:
        _local.budget = previous


def current() -> Budget | None:
    """The budget of the calling thread, or None outside one."""
    return getattr(_local, "budget", None)


def checkpoint() -> None:
    """Raise WorkCancelledError if the calling thread's budget has run out or was cancelled; else nothing."""
    budget = getattr(_local, "budget", None)
    if budget is not None:
        budget.check()


def remaining(default: float = math.inf) -> float:
    """s the calling thread may still spend (its budget's remaining time), else `default`."""
    budget = getattr(_local, "budget", None)
    return default if budget is None else budget.remaining()
