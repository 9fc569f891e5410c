"""Benchmark helpers: time a callable (warm-up, repeats, median, p99) and print an aligned table."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Wall-clock timings of one callable, s."""

    median: float
    p99: float
    repeats: int


def time_call(
    fn: Callable[[], object],
    *,
    repeats: int = 200,
    warmup: int = 10,
    budget: float | None = None,
    clock: Callable[[], float] = time.perf_counter,
) -> Timing:
    """Call `fn` `warmup` times untimed, then up to `repeats` times (stopping early after `budget` s of wall
    time); each call timed with `clock` (wall time by default; `time.thread_time` for CPU time)."""
    for _ in range(warmup):
        fn()
    samples: list[float] = []
    start = time.perf_counter()
    for _ in range(repeats):
        t0 = clock()
        fn()
        samples.append(clock() - t0)
        if budget is not None and time.perf_counter() - start > budget:
            break
    samples.sort()
    p99 = samples[min(len(samples) - 1, int(round(0.99 * (len(samples) - 1))))]
    return Timing(statistics.median(samples), p99, len(samples))


def ms(seconds: float | None) -> str:
    """Format seconds as milliseconds ('-' for None)."""
    return "-" if seconds is None else f"{seconds * 1e3:.3f}"


def ratio(slow: float | None, fast: float | None) -> str:
    """slow / fast as 'N.Nx' ('-' if either is missing)."""
    return "-" if not slow or not fast else f"{slow / fast:.1f}x"


def print_table(headers: Sequence[str], rows: Sequence[Sequence[object]], title: str | None = None) -> None:
    """Print rows as an aligned text table (columns right-aligned except the first)."""
    cells = [[str(h) for h in headers]] + [[str(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(headers))]
    if title:
        print(title)
    for k, row in enumerate(cells):
        print("  ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths, strict=True))))
        if k == 0:
            print("  ".join("-" * w for w in widths))
