"""The session's worker: one job at a time, newest per kind, stale results dropped, progress shown."""

from __future__ import annotations

import threading
import time

import pytest

from app.workbench.jobs import Job, Worker


@pytest.fixture
def worker():
    labels: list[str] = []
    w = Worker("test-jobs", on_progress=labels.append)
    w.labels = labels  # type: ignore[attr-defined]
    yield w
    w.close()


def test_a_newer_job_of_a_kind_replaces_the_pending_one(worker) -> None:
    gate = threading.Event()
    applied: list[int] = []
    worker.submit(Job("block", run=gate.wait, apply=lambda _: None, fail=lambda e: None))
    for i in range(5):
        worker.submit(Job("plot", run=lambda i=i: i, apply=applied.append, fail=lambda e: None))
    gate.set()
    assert worker.wait_idle()
    assert applied == [4], "only the newest of the five waiting jobs ran"


def test_a_result_is_dropped_when_no_longer_current(worker) -> None:
    current = {"ok": True}
    applied: list[str] = []

    def run() -> str:
        current["ok"] = False  # the user changed something while it ran
        return "late"

    worker.submit(Job("close", run=run, apply=applied.append, fail=lambda e: None, is_current=lambda: current["ok"]))
    assert worker.wait_idle()
    assert applied == []


def test_a_job_superseded_while_running_is_dropped(worker) -> None:
    started, release = threading.Event(), threading.Event()
    applied: list[str] = []

    def slow() -> str:
        started.set()
        release.wait()
        return "old"

    worker.submit(Job("quality", run=slow, apply=applied.append, fail=lambda e: None))
    started.wait(5)
    worker.submit(Job("quality", run=lambda: "new", apply=applied.append, fail=lambda e: None))
    release.set()
    assert worker.wait_idle()
    assert applied == ["new"]


def test_a_delayed_job_waits_for_a_quiet_spell(worker) -> None:
    applied: list[float] = []
    t0 = time.monotonic()
    worker.submit(Job("quality", run=time.monotonic, apply=applied.append, fail=lambda e: None), delay=0.2)
    assert worker.wait_idle()
    assert applied[0] - t0 >= 0.19


def test_failures_reach_fail_and_labels_show_progress(worker) -> None:
    errors: list[Exception] = []

    def boom() -> None:
        raise RuntimeError("boom")

    worker.submit(Job("close", run=boom, apply=lambda _: None, fail=errors.append, label="Closing…"))
    assert worker.wait_idle()
    assert [str(e) for e in errors] == ["boom"]
    assert worker.labels == ["Closing…", ""]


def test_a_cancelled_kind_is_not_applied(worker) -> None:
    gate = threading.Event()
    applied: list[str] = []
    worker.submit(Job("block", run=gate.wait, apply=lambda _: None, fail=lambda e: None))
    worker.submit(Job("quality", run=lambda: "q", apply=applied.append, fail=lambda e: None))
    worker.cancel("quality")
    gate.set()
    assert worker.wait_idle()
    assert applied == [] and worker.busy == ()


def _spin(ran: list[float]) -> None:
    """Work that only stops at a checkpoint (the core's loops call it)."""
    from app.core.budget import checkpoint

    t0 = time.monotonic()
    try:
        while time.monotonic() - t0 < 5.0:
            checkpoint()
            time.sleep(0.002)
    finally:
        ran.append(time.monotonic() - t0)


def test_a_superseded_running_job_stops_at_its_next_checkpoint(worker) -> None:
    ran: list[float] = []
    applied: list[str] = []
    worker.submit(Job("quality", run=lambda: _spin(ran), apply=lambda _: applied.append("old"), fail=lambda e: None))
    time.sleep(0.1)  # it runs now
    worker.submit(Job("quality", run=lambda: "new", apply=applied.append, fail=lambda e: None))
    assert worker.wait_idle(3.0)
    assert ran and ran[0] < 1.0, "the superseded job ran on instead of stopping"
    assert applied == ["new"]


def test_a_job_over_its_budget_fails_with_a_message(worker, monkeypatch) -> None:
    from app.workbench import jobs

    monkeypatch.setattr(jobs, "JOB_BUDGET_S", 0.2)
    ran: list[float] = []
    failures: list[Exception] = []
    worker.submit(Job("plot", run=lambda: _spin(ran), apply=lambda _: None, fail=failures.append, label="plotting"))
    assert worker.wait_idle(3.0)
    assert 0.2 <= ran[0] < 1.0
    assert len(failures) == 1 and "plotting did not finish within its budget of 0.2 s" in str(failures[0])
