"""The upload sandbox: parsing processes that crash, overrun or over-allocate are replaced, and the parent lives.

Uses the sandbox's test hooks (`Sandbox(test_hooks=True)`: operations "crash" (SIGSEGV in the worker),
"sleep", "allocate" and "pid"), which a production sandbox refuses.
"""

from __future__ import annotations

import os
import threading
import time
from pathlib import Path

import pytest

from app.core.budget import Budget, within
from app.core.errors import InvalidInputError, UrdfError, WorkCancelledError
from app.storage.sandbox import _OPS, Sandbox, SandboxLimits, _answer
from tests.api.conftest import gripper_urdf

HANDS = Path(__file__).resolve().parents[2] / "hands"


@pytest.fixture
def sandbox():
    box = Sandbox(SandboxLimits(workers=1, memory_mb=1024, timeout_s=2.0), test_hooks=True)
    yield box
    box.close()


def test_a_crashed_worker_is_replaced_and_the_next_parse_works(sandbox, tmp_path):
    first = sandbox.call("pid")
    assert first != os.getpid()  # the parse runs in another process
    assert sandbox.call("pid") == first  # a warm worker is reused
    with pytest.raises(UrdfError, match=r"crashed \(signal SIGSEGV\)"):
        sandbox.call("crash")
    second = sandbox.call("pid")
    assert second != first
    urdf = tmp_path / "g.urdf"
    urdf.write_text(gripper_urdf("After Crash"))
    facts = sandbox.check_hand(urdf, tmp_path)
    assert facts["name"] == "After Crash" and facts["counts"]["joints"] == 4  # two fingers of two revolute joints
    state = sandbox.state()
    assert (state.crashes, state.restarts, state.alive, state.busy) == (1, 1, 1, 0)


def test_a_worker_over_its_time_limit_is_killed(sandbox):
    pid = sandbox.call("pid")
    started = time.monotonic()
    with pytest.raises(UrdfError, match=r"took longer than 2 s \(HANDBENCH_SANDBOX_TIMEOUT\)"):
        sandbox.call("sleep", 30.0)
    assert time.monotonic() - started < 5.0
    with pytest.raises(ProcessLookupError):  # the overrunning process is gone, not left running
        os.kill(pid, 0)
    assert sandbox.call("pid") != pid
    assert sandbox.state().timeouts == 1


def test_memory_over_the_limit_is_a_refusal_and_under_it_works(sandbox):
    assert sandbox.call("allocate", 64) == 64 * 1024 * 1024
    with pytest.raises(UrdfError, match=r"memory limit of 1024 MB \(HANDBENCH_SANDBOX_MEMORY_MB\)"):
        sandbox.call("allocate", 2048)
    assert sandbox.call("allocate", 64) == 64 * 1024 * 1024
    assert sandbox.state().over_memory == 1


def test_the_wait_honours_the_request_budget(sandbox):
    sandbox.call("pid")  # warm
    started = time.monotonic()
    with within(Budget(0.3)), pytest.raises(WorkCancelledError, match="budget"):
        sandbox.call("sleep", 30.0)
    assert time.monotonic() - started < 1.5  # not the sandbox's own 2 s
    assert sandbox.state().cancelled == 1 and sandbox.call("echo", 7) == (7,)


@pytest.mark.parametrize("workers", [1, 2])
def test_concurrency_is_bounded_by_the_workers(workers):
    box = Sandbox(SandboxLimits(workers=workers, timeout_s=5.0), test_hooks=True)
    try:
        for _ in range(workers):  # start every worker first, so the timing below is the sleeps only
            threads = [threading.Thread(target=box.call, args=("pid",)) for _ in range(workers)]
            [t.start() for t in threads]
            [t.join() for t in threads]
        started = time.monotonic()
        threads = [threading.Thread(target=box.call, args=("sleep", 1.0)) for _ in range(2)]
        [t.start() for t in threads]
        [t.join() for t in threads]
        elapsed = time.monotonic() - started
        # one worker: the two sleeps run one after the other (>= 2 s); two workers: side by side (~1 s)
        assert elapsed >= 2.0 if workers == 1 else elapsed < 1.8
    finally:
        box.close()


def test_production_workers_refuse_the_test_operations():
    with pytest.raises(InvalidInputError, match="test hooks are off"):
        Sandbox().call("crash")
    reply = _answer(dict(_OPS), "crash", (), 0.0)  # what a worker without hooks answers
    assert reply[0] == "error" and "unknown sandbox operation 'crash'" in reply[2]


def test_a_library_hand_through_the_sandbox_matches_the_in_process_load(sandbox):
    from app.storage.handfiles import hand_facts

    urdf = HANDS / "tri8" / "tri8.urdf"
    assert sandbox.check_hand(urdf, urdf.parent) == hand_facts(urdf, urdf.parent)
