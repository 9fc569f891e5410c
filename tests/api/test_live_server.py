"""Against a real server (uvicorn on loopback, real sockets): a bounded burst, a slow request, the README example."""

from __future__ import annotations

import asyncio
import contextlib
import io
import json
import socket
import threading
import time

import httpx
import pytest
import uvicorn

from app.main import create_app
from app.settings import Settings
from tests.api.conftest import API, document_000_body

# The README's example, verbatim: it is run below against the live server.
README_EXAMPLE = '''
import math

import httpx

contacts = []
for deg in (30, 150, 270):  # three contacts on a great circle of the 60 mm sphere (document 000)
    a = math.radians(deg)
    p = [0.03 * math.cos(a), 0.03 * math.sin(a), 0.0]  # m
    contacts.append({"position": p, "normal": [-x / 0.03 for x in p]})  # inward normal, to the centre
body = {
    "contacts": contacts,
    "object_center": [0.0, 0.0, 0.0],
    "friction": {"mu": 0.3, "margin": 1.2},
    "external_wrench": [0.15, 0.173, 0.3, 0.0, 0.0, 0.0],  # N, N·m: document 000's F0
    "gravity": [0.0, 0.0, 0.0],  # F0 already is the whole external wrench
    "method": "iterative",
    "iterative": {"alpha0": 0.3, "beta": 1.2},
}
plan = httpx.post("http://127.0.0.1:8000/api/v1/grasp-plans", json=body).raise_for_status().json()
print(plan["status"], "force closure:", plan["quality"]["force_closure"], "epsilon:", plan["quality"]["epsilon"])
for i, c in enumerate(plan["contacts"]):
    print(f"contact {i}: f_n = {c['normal_force']:.4f} N, contact frame {c['force_local']}, world {c['force_world']}")
'''


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def live_url(tmp_path_factory):
    """The whole app (lifespan included) served by uvicorn in a thread on a free loopback port."""
    app = create_app(Settings(data_dir=tmp_path_factory.mktemp("live")))
    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 30
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.05)
    assert server.started, "uvicorn did not start"
    yield f"http://127.0.0.1:{port}"
    server.should_exit = True
    thread.join(timeout=20)


async def burst(url: str, bodies: list[tuple[str, dict]], concurrency: int) -> list[int]:
    """POST every (path, body) with `concurrency` keep-alive connections; the status codes (0 = socket error)."""
    queue = list(reversed(bodies))
    codes: list[int] = []
    limits = httpx.Limits(max_connections=concurrency)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=30) as client:

        async def worker() -> None:
            while queue:
                path, body = queue.pop()
                try:
                    codes.append((await client.post(path, json=body)).status_code)
                except httpx.HTTPError:
                    codes.append(0)

        await asyncio.gather(*(worker() for _ in range(concurrency)))
    return codes


def test_a_bounded_burst_gets_no_errors(live_url):
    mix = [(f"{API}/grasp-plans", document_000_body("iterative")),
           (f"{API}/grasp-plans", {**document_000_body("socp"), "quality": False}),
           (f"{API}/hands/tri8/kinematics", {"q": {"left_mcp": 0.2}})]
    codes = asyncio.run(burst(live_url, [mix[k % len(mix)] for k in range(200)], concurrency=8))
    assert len(codes) == 200
    assert codes.count(200) == 200, {c: codes.count(c) for c in set(codes)}


def test_a_slow_request_does_not_stall_the_others(live_url):
    rows = [[0.1] * 20] * 10_000  # the longest trajectory allowed, on the 20-joint hand
    slow_body = {"q": rows, "v": rows, "a": rows}
    done: dict[str, float] = {}

    async def run() -> list[float]:
        async with httpx.AsyncClient(base_url=live_url, timeout=60) as client:
            async def slow() -> None:
                r = await client.post(f"{API}/hands/dhmn5/inverse-dynamics", json=slow_body)
                assert r.status_code == 200 and len(r.json()["torques"]) == 10_000
                done["slow"] = time.perf_counter()

            async def fast() -> list[float]:
                await asyncio.sleep(0.05)  # the slow request is on its way
                finished = []
                for _ in range(10):
                    r = await client.post(f"{API}/grasp-plans", json={**document_000_body(), "quality": False})
                    assert r.status_code == 200
                    finished.append(time.perf_counter())
                return finished

            _, finished = await asyncio.gather(slow(), fast())
            return finished

    finished = asyncio.run(run())
    assert sum(t < done["slow"] for t in finished) >= 3  # plans are answered while the trajectory is computed


def test_the_readme_example_runs_against_the_server(live_url):
    code = README_EXAMPLE.replace("http://127.0.0.1:8000", live_url)
    assert code != README_EXAMPLE
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README example", "exec"), {})
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("feasible force closure: True epsilon:")
    assert len(lines) == 4 and all(line.startswith(f"contact {i}: f_n = ") for i, line in enumerate(lines[1:]))
    # the same request through the test helper gives the same forces
    plan = httpx.post(f"{live_url}{API}/grasp-plans", json=document_000_body("iterative")).json()
    assert json.dumps(plan["contacts"][0]["force_local"]) in lines[1]
