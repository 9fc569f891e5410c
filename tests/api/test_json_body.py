"""The JSON request path (app.api.body): per-endpoint body caps before parsing, and validation errors that match
FastAPI's own body validation (the reference: a plain FastAPI app with the same model as an ordinary body)."""

from __future__ import annotations

import json
import random

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.api.errors import register_error_handlers
from app.api.schemas import DOCUMENT_000, GraspPlanRequest, KinematicsRequest
from app.main import create_app
from app.settings import Settings

API = "/api/v1"
JSON = {"content-type": "application/json"}
CONTACT = {"position": [0.012345678901234, 0.012345678901234, 0.0], "normal": [0.0, 1.0, 0.0]}


def contacts_body(n: int) -> bytes:
    return json.dumps({"contacts": [CONTACT] * n}).encode()


def test_a_grasp_plan_body_over_its_cap_is_413_naming_the_cap_before_any_parsing(client: TestClient) -> None:
    cap = Settings().max_plan_body_bytes
    body = contacts_body(4000)  # ~330 KB: under the global max_body_bytes, over the plan cap
    assert cap < len(body) < Settings().max_body_bytes
    r = client.post(f"{API}/grasp-plans", content=body, headers=JSON)
    assert r.status_code == 413
    error = r.json()["error"]
    assert error["code"] == "payload_too_large"
    assert str(cap) in error["message"] and "HANDBENCH_MAX_PLAN_BODY_BYTES" in error["message"]


def test_a_chunked_body_is_refused_once_it_passes_the_cap(client: TestClient) -> None:
    body = contacts_body(4000)

    def chunks():  # no Content-Length: the server only learns the size by reading
        for i in range(0, len(body), 16 * 1024):
            yield body[i : i + 16 * 1024]

    r = client.post(f"{API}/grasp-plans", content=chunks(), headers=JSON)
    assert r.status_code == 413
    assert r.json()["error"]["code"] == "payload_too_large"


def test_an_analysis_body_over_its_cap_is_413(client: TestClient) -> None:
    cap = Settings().max_analysis_body_bytes
    q = {f"joint_{i}": 0.0 for i in range(cap // 10)}  # a joint dict bigger than the cap
    body = json.dumps({"q": q}).encode()
    assert len(body) > cap
    r = client.post(f"{API}/hands/tri8/kinematics", content=body, headers=JSON)
    assert r.status_code == 413 and "HANDBENCH_MAX_ANALYSIS_BODY_BYTES" in r.json()["error"]["message"]


def test_a_body_just_under_the_cap_is_validated_and_answered(tmp_path) -> None:
    """A plan body over json_inline_bytes goes through the parser process and answers as an inline one does."""
    settings = Settings(data_dir=tmp_path, json_inline_bytes=1024)
    client = TestClient(create_app(settings))
    small = client.post(f"{API}/grasp-plans", json={**DOCUMENT_000, "quality": False})
    padded = json.dumps({**DOCUMENT_000, "quality": False}) + " " * 4096  # valid JSON, over json_inline_bytes
    big = client.post(f"{API}/grasp-plans", content=padded.encode(), headers=JSON)
    assert small.status_code == big.status_code == 200
    a, b = small.json(), big.json()
    a.pop("timings"), b.pop("timings")
    assert a == b
    too_many = client.post(f"{API}/grasp-plans", content=contacts_body(1000), headers=JSON)  # parsed off the loop
    assert too_many.status_code == 422 and too_many.json()["error"]["field"] == "contacts"


def test_a_large_trajectory_is_parsed_off_the_loop_and_gives_the_same_torques(tmp_path) -> None:
    client = TestClient(create_app(Settings(data_dir=tmp_path, json_inline_bytes=1024)))
    rng = random.Random(0)
    rows = [[rng.uniform(-0.3, 0.3) for _ in range(8)] for _ in range(400)]  # ~30 KB: the parser process
    big = client.post(f"{API}/hands/tri8/inverse-dynamics", json={"q": rows, "v": rows, "a": rows})
    small = client.post(f"{API}/hands/tri8/inverse-dynamics", json={"q": rows[:5], "v": rows[:5], "a": rows[:5]})
    assert big.status_code == small.status_code == 200
    assert big.json()["torques"][:5] == small.json()["torques"]  # inline (5 samples) and off-loop agree
    ragged = client.post(f"{API}/hands/tri8/inverse-dynamics", json={"q": rows, "v": rows, "a": rows[:-1] + [[0.0]]})
    assert ragged.status_code == 422 and ragged.json()["error"]["field"] == "a"


def reference_client(model) -> TestClient:
    """FastAPI's own body handling of `model` (json.loads + validation), with our error handlers."""
    app = FastAPI()
    register_error_handlers(app)

    async def echo(body) -> dict:
        return {}

    echo.__annotations__ = {"body": model, "return": dict}  # a real class, not this module's postponed string
    app.post("/echo")(echo)
    return TestClient(app)


BAD_PLAN_BODIES = [
    b"{not json",
    b'{"contacts": [{"position": [0, 0], "normal": [0, 1, 0]}]}',
    b'{"friction": {"mu": -1}}',
    b'{"hand_pose": {"quaternion": [2, 0, 0, 0]}}',
    b'{"method": "magic"}',
    b'{"unknown_field": 1}',
    b"[]",
    b'{"contacts": [{"position": [0, 0, 0], "normal": ["a", 1, 0]}]}',
]


@pytest.mark.parametrize("raw", BAD_PLAN_BODIES)
@pytest.mark.parametrize("inline", [True, False])
def test_validation_errors_are_those_of_fastapis_own_body_handling(tmp_path, raw: bytes, inline: bool) -> None:
    ours = TestClient(create_app(Settings(data_dir=tmp_path, json_inline_bytes=1 << 20 if inline else 0)))
    theirs = reference_client(GraspPlanRequest)
    a = ours.post(f"{API}/grasp-plans", content=raw, headers=JSON)
    b = theirs.post("/echo", content=raw, headers=JSON)
    assert a.status_code == b.status_code == 422
    ea, eb = a.json()["error"], b.json()["error"]
    assert ea["code"] == eb["code"] and ea["field"] == eb["field"]
    if eb["code"] != "invalid_json" and raw.startswith(b"{"):
        # (pydantic's JSON mode words a syntax error, and a top-level non-object, differently)
        assert ea["message"] == eb["message"]


@pytest.mark.parametrize(
    "content, headers",
    [(b"", JSON), (b'{"q": {}}', {"content-type": "text/plain"}), (b'{"q": {}}', {})],
)
def test_an_empty_or_non_json_body_is_422_as_fastapi_answers_it(client: TestClient, content, headers) -> None:
    theirs = reference_client(KinematicsRequest)
    a = client.post(f"{API}/hands/tri8/kinematics", content=content, headers=headers)
    b = theirs.post("/echo", content=content, headers=headers)
    assert a.status_code == b.status_code == 422
    assert a.json()["error"]["code"] == b.json()["error"]["code"] == "invalid_input"
    assert a.json()["error"]["field"] == b.json()["error"]["field"]


def test_the_parser_process_start_up_does_not_count_against_a_body_s_time_limit() -> None:
    """A new process takes ~1 s to spawn and import (10 s and more on a loaded machine); a body's limit counts
    from when it is up, so a first big body with a limit far below the start-up time is still validated."""
    import asyncio
    import time

    from app.api.body import ParserProcess

    parser = ParserProcess()
    raw = json.dumps(DOCUMENT_000).encode()
    try:
        t0 = time.perf_counter()
        parsed = asyncio.run(parser.parse(GraspPlanRequest, raw, timeout=0.2))
        elapsed = time.perf_counter() - t0
        assert elapsed > 0.2  # the start-up alone took longer than the limit: the limit did not include it
        assert parsed == GraspPlanRequest.model_validate_json(raw)
    finally:
        parser.shutdown()


def _parser_of_killed_server(*, wait_until_up: bool) -> int:
    """Start a server-like process with a ParserProcess, SIGKILL it (after its parser answered, or at once, while
    the parser is still importing) and return the parser process's pid."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    script = (
        "import os, sys, time\n"
        "from app.api.body import ParserProcess\n"
        "p = ParserProcess(); pool, started = p._executor()\n"
        f"{'started.result(120)' if wait_until_up else 'pass'}\n"
        "print(list(pool._processes)[0], flush=True); time.sleep(600)\n"
    )
    root = Path(__file__).resolve().parents[2]
    server = subprocess.Popen(
        [sys.executable, "-c", script],
        cwd=root,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(root)},
    )
    child = int(server.stdout.readline())  # type: ignore[union-attr]
    os.kill(child, 0)  # alive
    if wait_until_up:
        from app.api.body import PARSER_NICE

        # the parser runs at a lower CPU priority than the server (its nice value is PARSER_NICE higher)
        assert os.getpriority(os.PRIO_PROCESS, child) == os.getpriority(os.PRIO_PROCESS, server.pid) + PARSER_NICE
    server.kill()
    server.wait()
    return child


def _assert_ends(child: int, within_s: float) -> None:
    import os
    import signal
    import time
    from pathlib import Path

    deadline = time.monotonic() + within_s
    while time.monotonic() < deadline:
        status = Path(f"/proc/{child}/status")
        if not status.exists() or "\nState:\tZ" in status.read_text():  # gone, or exited and not reaped yet
            return
        time.sleep(0.2)
    os.kill(child, signal.SIGKILL)
    raise AssertionError(f"parser process {child} still running {within_s:.0f} s after its server was killed")


def test_the_parser_process_ends_when_the_server_process_is_killed() -> None:
    """A server killed with SIGKILL never shuts its parser pool down: the parser process must notice on its own
    (app.api.body._child_start) instead of waiting on its queue for good."""
    _assert_ends(_parser_of_killed_server(wait_until_up=True), within_s=15.0)


def test_the_parser_process_ends_when_its_server_was_killed_while_it_started() -> None:
    """Killed before the parser process finished its imports: by then the process belongs to init, so it must
    compare with the server's pid it was given, not with the parent it finds (seen: orphans with PPID 1)."""
    _assert_ends(_parser_of_killed_server(wait_until_up=False), within_s=60.0)
