"""Issue 11, items 2, 3 and 5: work past its time limit is stopped, health tells the truth, loops are
bounded, and uvicorn's own 400s have the uniform body.

References: the wall clock (a budget of b s stops work within a few ms of b, measured against the same
work without a budget), the pool's own counters, and the uniform error shape of app/api/errors.py.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import threading
import time

import httpx
import pytest
from fastapi.testclient import TestClient

from app.api.compute import ComputePool
from app.api.errors import ServiceBusyError
from app.core.budget import Budget, checkpoint, within
from app.core.errors import WorkCancelledError
from app.core.library import get_hand
from app.core.plan import plan_grasp
from app.core.presets import grasp_presets
from app.main import create_app
from app.settings import Settings
from tests.plans import preset_request

API = "/api/v1"


def _spin(stopped: threading.Event) -> None:
    """Cooperative busy work: runs until its budget stops it."""
    try:
        while True:
            checkpoint()
            time.sleep(0.001)
    finally:
        stopped.set()


def test_a_timed_out_call_is_stopped_not_abandoned() -> None:
    pool = ComputePool(threads=1, timeout=0.2)
    stopped = threading.Event()
    t0 = time.monotonic()
    with pytest.raises(ServiceBusyError):
        asyncio.run(pool.run(_spin, stopped))
    answered = time.monotonic() - t0
    assert 0.15 <= answered < 1.0
    assert stopped.wait(1.0), "the work kept running after its 503"
    state = pool.state()
    assert (state.running, state.timed_out, state.cancelled) == (0, 1, 1)
    pool.shutdown()


def test_a_call_whose_budget_ran_out_in_the_queue_never_starts() -> None:
    pool = ComputePool(threads=1, timeout=0.2)
    started = threading.Event()

    async def both() -> list:
        blocker = pool.run(time.sleep, 0.5)  # holds the only thread past the second call's deadline
        queued = pool.run(started.set)
        return await asyncio.gather(blocker, queued, return_exceptions=True)

    results = asyncio.run(both())
    assert all(isinstance(r, ServiceBusyError) for r in results)
    time.sleep(0.5)  # the blocker ends; the queued call gets its thread and must refuse to start
    assert not started.is_set()
    assert pool.state().cancelled == 1 and pool.state().running == 0
    pool.shutdown()


def test_plan_stops_within_its_budget() -> None:
    """Twenty closing plans of a document-000 preset under a budget of a quarter of their time stop at a
    checkpoint soon after the budget, well before the work would have ended."""
    hand = get_hand("tri8")
    request = preset_request(hand, grasp_presets(hand)[0], quality=False)

    def work() -> None:
        for _ in range(20):
            plan_grasp(request)

    times = []
    for _ in range(3):
        t0 = time.perf_counter()
        work()
        times.append(time.perf_counter() - t0)
    full = sorted(times)[1]
    with pytest.raises(WorkCancelledError), within(Budget(0.0)):
        plan_grasp(request)
    t0 = time.perf_counter()
    with pytest.raises(WorkCancelledError, match="budget"), within(Budget(full / 4)):
        work()
    stopped = time.perf_counter() - t0
    assert full / 4 <= stopped < 0.6 * full, (stopped, full)


@pytest.mark.parametrize(("lane", "words"), [("compute", "all 1 compute threads"), ("plans", "all 1 plan threads")])
def test_health_answers_503_while_every_thread_of_a_pool_is_stuck(tmp_path, lane, words) -> None:
    app = create_app(Settings(data_dir=tmp_path, compute_threads=1, plan_threads=1, compute_timeout=0.2))
    pool = getattr(app.state.api, lane)
    pool.stuck_grace = 0.1
    client = TestClient(app)
    before = client.get(f"{API}/health")
    assert before.status_code == 200 and before.json()["status"] == "ok"
    # native work that never reaches a checkpoint (a sleep stands for a C call) holds the only thread
    holder = threading.Thread(target=lambda: asyncio.run(_swallow(pool.run(time.sleep, 1.2))))
    holder.start()
    time.sleep(0.5)
    stuck = client.get(f"{API}/health")
    assert stuck.status_code == 503
    error = stuck.json()["error"]
    assert error["code"] == "unavailable" and words in error["message"]
    holder.join()
    time.sleep(0.8)  # the sleep ends at 1.2 s
    after = client.get(f"{API}/health")
    assert after.status_code == 200 and after.json()[lane]["running"] == 0


def test_a_plan_is_answered_while_the_other_pool_is_held(tmp_path) -> None:
    """Grasp plans have their own pool: with the only thread of the other one held by native work (a sleep stands
    for an upload waiting on its parser, or a long analysis), a plan is answered at once, and a kinematics
    request waits for that thread (it starts only after the sleep)."""
    app = create_app(Settings(data_dir=tmp_path, compute_threads=1, compute_timeout=5.0))
    api = app.state.api
    client = TestClient(app)
    from app.api.schemas import DOCUMENT_000

    body = DOCUMENT_000  # the schema's own example: document 000's three contacts
    assert client.post(f"{API}/grasp-plans", json=body).status_code == 200  # warm
    holder = threading.Thread(target=lambda: asyncio.run(_swallow(api.compute.run(time.sleep, 1.5))))
    holder.start()
    time.sleep(0.2)
    t0 = time.perf_counter()
    planned = client.post(f"{API}/grasp-plans", json=body)
    plan_s = time.perf_counter() - t0
    kinematics = client.post(f"{API}/hands/tri8/kinematics", json={"q": {}})
    analysis_s = time.perf_counter() - t0
    holder.join()
    assert planned.status_code == 200 and planned.json()["status"] == "feasible"
    assert kinematics.status_code == 200
    assert plan_s < 1.0 < analysis_s, (plan_s, analysis_s)  # the plan did not queue behind the held thread


async def _swallow(coro) -> None:
    with contextlib.suppress(ServiceBusyError):
        await coro


def test_a_million_fingers_to_close_are_refused_at_once(client: TestClient) -> None:
    plan = client.get(f"{API}/hands/tri8").json()["grasp_presets"][0]["plan"]
    t0 = time.monotonic()
    r = client.post(f"{API}/grasp-plans", json=plan | {"close_fingers": ["f1"] * 1000})
    assert r.status_code == 422 and r.json()["error"]["field"] == "close_fingers"
    assert time.monotonic() - t0 < 2.0
    r = client.post(f"{API}/grasp-plans", json=plan | {"q": {f"j{k}": 0.0 for k in range(10_000)}})
    assert r.status_code == 422 and r.json()["error"]["field"] == "q"
    assert client.post(f"{API}/grasp-plans", json=plan).status_code == 200  # and the server still plans


def _raw(port: int, request: bytes) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=5) as s:
        s.sendall(request)
        out = b""
        while chunk := s.recv(65536):
            out += chunk
    return out


@pytest.mark.parametrize(
    "request_bytes",
    [
        b"POST /api/v1/grasp-plans HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n{}",  # not a number
        b"POST /api/v1/grasp-plans HTTP/1.1\r\nHost: x\r\nContent-Length: 2\r\n\r\n{}not a request\r\n\r\n",  # lying
        b"GARBAGE\r\n\r\n",
    ],
    ids=["non-numeric-length", "lying-length", "no-request-line"],
)
def test_uvicorns_own_400_has_the_uniform_body(live_server, request_bytes: bytes) -> None:
    url, port = live_server
    answer = _raw(port, request_bytes)
    head, _, body = answer.rpartition(b"\r\n\r\n")
    assert b" 400 " in answer.split(b"\r\n", 1)[0] or b"HTTP/1.1 400" in answer
    assert b"content-type: application/json" in head.lower()
    error = json.loads(body)["error"]
    assert error["code"] == "bad_request" and "HTTP" in error["message"] and error["field"] is None
    assert httpx.get(f"{url}{API}/health", timeout=10).status_code == 200


@pytest.fixture(scope="module")
def live_server(tmp_path_factory):
    from tests.browser.conftest import LiveServer

    server = LiveServer(tmp_path_factory.mktemp("live"))
    url = server.start()
    yield url, int(url.rsplit(":", 1)[1])
    server.stop()
