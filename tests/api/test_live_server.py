"""Against a real server (uvicorn on loopback, real sockets): a bounded burst, a slow request, the README example."""

from __future__ import annotations

import asyncio
import contextlib
import io
import re
import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import uvicorn

from app.main import create_app
from app.settings import Settings
from tests.api.conftest import API, document_000_body

README = Path(__file__).resolve().parents[2] / "README.md"
NUMBER = re.compile(r"[-−]?\d+\.\d+")


def readme_example() -> tuple[str, list[str]]:
    """The README's document 000 snippet (the first python block after its heading) and the output it states
    (the text block after that)."""
    text = README.read_text(encoding="utf-8")
    after = text[text.index("Document 000's grasp through the API") :]
    code = re.search(r"```python\n(.*?)```", after, re.S)
    assert code is not None, "the README lost its document 000 snippet"
    output = re.search(r"```text\n(.*?)```", after[code.end() :], re.S)
    assert output is not None, "the README lost the output of its document 000 snippet"
    return code.group(1), output.group(1).splitlines()


def numbers(line: str) -> list[float]:
    return [float(x.replace("−", "-")) for x in NUMBER.findall(line)]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def serve_in_thread(app) -> Iterator[str]:
    """Serve `app` (lifespan included) with uvicorn in a thread on a free loopback port: its base URL, until
    the generator is closed."""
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


@pytest.fixture(scope="module")
def live_url(tmp_path_factory):
    """The whole app served by uvicorn in a thread on a free loopback port."""
    yield from serve_in_thread(create_app(Settings(data_dir=tmp_path_factory.mktemp("live"))))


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
    mix = [
        (f"{API}/grasp-plans", document_000_body("iterative")),
        (f"{API}/grasp-plans", {**document_000_body("socp"), "quality": False}),
        (f"{API}/hands/tri8/kinematics", {"q": {"left_mcp": 0.2}}),
    ]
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


def test_the_readme_example_runs_against_the_server_and_prints_what_the_readme_states(live_url):
    snippet, stated = readme_example()
    code = snippet.replace("http://127.0.0.1:8000", live_url)
    assert code != snippet
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, "README example", "exec"), {})
    lines = out.getvalue().splitlines()
    assert len(lines) == len(stated) == 4
    assert lines[0].startswith("feasible force closure: True epsilon:") and stated[0].startswith(lines[0][:36])
    for printed, claimed in zip(lines, stated, strict=True):  # every number as printed (4 decimals)
        assert printed.replace(" ", "") == claimed.replace(" ", ""), (printed, claimed)
    # the 000 bullet of "Where the documents' printed values are off" quotes the same contact-frame forces
    text = README.read_text(encoding="utf-8")
    bullet = text[text.index("- **000, final grasp forces.**") :].split("\n- ")[0]
    for i, line in enumerate(lines[1:]):
        quoted = re.search(rf"F{i + 1} = \[([^\]]*)\]", bullet)
        assert quoted is not None, f"the 000 bullet does not quote F{i + 1}"
        assert numbers(quoted.group(1)) == pytest.approx(numbers(line)[:3], abs=1e-12)
    # the same request through the test helper gives the same forces, in the frame force_local's description states
    plan = httpx.post(f"{live_url}{API}/grasp-plans", json=document_000_body("iterative")).json()
    for line, c in zip(lines[1:], plan["contacts"], strict=True):
        assert numbers(line)[:3] == pytest.approx(c["force_local"], abs=5e-5)
