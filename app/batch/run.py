"""`run_batch`: check a spec, open (or resume) its output, run the jobs not finished on an engine, write as they
finish, report progress; Ctrl-C (KeyboardInterrupt) stops cleanly, keeping every finished job's rows.

    from app.batch import run_batch
    summary = run_batch("spec.toml", engine="local", workers=2)

Finished jobs are written in groups (every `flush_seconds`, and at the end or the stop), each group's rows
first and its done lines after, so a kill loses at most the last group's work and never half a job.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable, Generator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from app.batch.local import GUARD, run_local
from app.batch.results import ResultFile
from app.batch.sources import check_sources
from app.batch.spec import BatchSpec, Job, load_spec, parse_spec
from app.batch.worker import JobResult
from app.core.errors import InvalidInputError

ENGINES = ("local", "ray")
MAX_WORKERS = 1024


@dataclass(frozen=True)
class BatchProgress:
    """How far a batch is (reported after every finished job)."""

    done: int  # jobs finished, resumed ones included
    total: int  # jobs of the spec
    resumed: int  # jobs finished by an earlier run (skipped by this one)
    grasps: int  # rows written by this run
    elapsed: float  # s since this run started


@dataclass(frozen=True)
class BatchSummary:
    """How a batch run ended."""

    status: str  # "done" (every job finished) or "interrupted" (Ctrl-C: finished jobs kept, resume to go on)
    output: Path
    total: int
    done: int
    resumed: int
    grasps: int  # rows written by this run
    timed_out: int  # jobs of this run stopped by their time limit (their rows may differ from run to run)
    failed: int  # jobs of this run that failed (their done line has the error; a resume does not retry them)
    elapsed: float  # s


def run_batch(
    spec: BatchSpec | str | Path | dict[str, Any],
    *,
    engine: str = "local",
    workers: int | None = None,
    address: str | None = None,
    progress: Callable[[BatchProgress], None] | None = None,
    flush_seconds: float = 2.0,
    base: Path | None = None,
) -> BatchSummary:
    """Run (or resume) a batch: `spec` a BatchSpec, a TOML file, or its data as a dict (paths from `base`, default
    the working directory). `workers`: processes (local, default the CPU count) or actors (Ray, default the
    cluster's CPUs); `address`: an existing Ray cluster."""
    # multiprocessing's own test for "a new process is importing the main module" (spawn._check_not_importing_main)
    if engine == "local" and getattr(multiprocessing.current_process(), "_inheriting", False):  # before any file
        raise RuntimeError(f"{GUARD} (run_batch was called in a worker process importing the main module)")
    t0 = time.perf_counter()
    spec = _spec(spec, base)
    if engine not in ENGINES:
        raise InvalidInputError(f"unknown engine {engine!r}; valid: {', '.join(ENGINES)}", field="engine")
    if workers is not None and not (isinstance(workers, int) and 1 <= workers <= MAX_WORKERS):
        raise InvalidInputError(f"workers must be an integer from 1 to {MAX_WORKERS}, got {workers!r}", field="workers")
    if address is not None and engine != "ray":
        raise InvalidInputError("an address is for the Ray engine (--engine ray)", field="address")
    check_sources(spec)
    out = ResultFile(spec)
    finished = out.open()
    jobs = [j for j in spec.jobs() if j.key not in finished]
    total, resumed = len(spec.jobs()), len(finished)
    grasps = 0
    stopped: dict[str, int] = {}  # jobs of this run by how they stopped
    buffer: list[JobResult] = []
    last_flush = time.perf_counter()

    def report() -> None:
        if progress is not None:
            done = len(out.done) + len(buffer)
            progress(BatchProgress(done, total, resumed, grasps, time.perf_counter() - t0))

    report()
    try:
        if jobs:
            with contextlib.closing(_engine(spec, jobs, engine, workers, address)) as results:
                for result in results:
                    if result.cancelled:
                        continue
                    buffer.append(result)
                    grasps += len(result.rows)
                    stopped[result.record["stopped"]] = stopped.get(result.record["stopped"], 0) + 1
                    if time.perf_counter() - last_flush >= flush_seconds:
                        group, buffer = buffer, []  # a stop inside the write must not write the group twice
                        with _interrupt_after():
                            out.write(group)
                        last_flush = time.perf_counter()
                    report()
    except KeyboardInterrupt:
        pass  # stop: the finished jobs are written below, the rest left for a resume
    finally:  # also when an engine fails: what finished is kept
        group, buffer = buffer, []
        with _interrupt_after():
            out.write(group)
    report()
    done = len(out.done)
    status = "done" if done == total else "interrupted"
    return BatchSummary(
        status,
        spec.output,
        total,
        done,
        resumed,
        grasps,
        stopped.get("time", 0),
        stopped.get("failed", 0),
        time.perf_counter() - t0,
    )


@contextlib.contextmanager
def _interrupt_after() -> Generator[None, None, None]:
    """Ctrl-C (SIGINT) during the block takes effect after it, as a KeyboardInterrupt: a write of rows and
    done lines is never cut between the file and what the run counts (its summary said 0 jobs done with one
    on disk). Off the main thread (no signal handler can be set there) the block just runs."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler if previous is None else previous)
    if caught:
        raise KeyboardInterrupt


def _spec(spec: BatchSpec | str | Path | dict[str, Any], base: Path | None) -> BatchSpec:
    if isinstance(spec, BatchSpec):
        return spec
    if isinstance(spec, dict):
        return parse_spec(spec, (base or Path.cwd()).resolve())
    return load_spec(spec)


def _engine(
    spec: BatchSpec, jobs: list[Job], engine: str, workers: int | None, address: str | None
) -> Generator[JobResult, None, None]:
    if engine == "ray":
        from app.batch.ray_engine import run_ray

        return run_ray(spec, jobs, workers, address)
    return run_local(spec, jobs, min(workers or os.cpu_count() or 1, len(jobs)))
