"""The local engine: a `ProcessPoolExecutor` of `workers` processes, each with one `JobRunner` (its hands loaded
once, by the pool's initializer and at first use).

Processes come from a fork server, not a fork of this process (a fork of a process with threads can deadlock):
the server imports the worker's modules once (numpy, pinocchio, pyarrow, the core) and each worker is a fork of
it, so N workers start in about the time of one import. Workers ignore SIGINT: Ctrl-C reaches the parent, which
sets the shared stop event; each worker's watcher thread then cancels its running search, and the jobs not
started are cancelled in the pool. The watcher also checks every second that the batch process is alive: after
a kill -9 of the batch the workers exit instead of finishing jobs nobody will record.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
from collections.abc import Generator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.synchronize import Event

from app.batch.spec import BatchSpec, Job
from app.batch.worker import JobResult, JobRunner

GUARD = 'a script that calls run_batch must call it under `if __name__ == "__main__":`'
WATCH_S = 1.0  # s between a worker's checks that the batch process is alive
_runner: JobRunner | None = None  # this worker process's runner (set by the pool's initializer)


def _init(spec: BatchSpec, stop: Event, batch_pid: int) -> None:
    global _runner
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _runner = JobRunner(spec)
    runner = _runner

    def watch() -> None:
        while not stop.wait(WATCH_S):
            try:
                os.kill(batch_pid, 0)
            except ProcessLookupError:  # the batch was killed (kill -9): no one reads our results
                os._exit(1)
        runner.cancel()

    threading.Thread(target=watch, daemon=True, name="batch-stop").start()


def _run(job: Job) -> JobResult:
    assert _runner is not None  # set by _init
    return _runner.run(job)


def run_local(spec: BatchSpec, jobs: list[Job], workers: int) -> Generator[JobResult, None, None]:
    """Results as jobs finish (any order). Closing the iterator (or an exception in the consumer) stops the
    pool: running searches are cancelled, queued jobs dropped."""
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload([__name__])
    stop = ctx.Event()
    args = (spec, stop, os.getpid())
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_init, initargs=args)
    pending: set[Future[JobResult]] = set()
    try:
        pending = {pool.submit(_run, job) for job in jobs}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                try:
                    result = future.result()
                except BrokenProcessPool as exc:
                    raise RuntimeError(f"a batch worker process died ({exc}); {GUARD}") from exc
                yield result
    finally:
        stop.set()
        for future in pending:
            future.cancel()
        pool.shutdown(wait=True, cancel_futures=True)
