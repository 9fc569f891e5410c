"""The Docker image end to end: build, run, health, landing page, workbench in Chromium, stop; its security
model (binds 0.0.0.0, so token mode: the token printed in the URL, cross-origin writes refused).

Slow (a build), so it runs only when asked: `HANDBENCH_DOCKER_TEST=1` and a `docker` command on PATH
(on a machine without Docker, /work/shared/tools/container-engine.sh provides one).
"""

from __future__ import annotations

import os
import re
import shutil
import socket
import subprocess
import time
import uuid
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest

from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, wait_for_health

REPO = Path(__file__).resolve().parents[2]
IMAGE = "handbench:test"

pytestmark = [
    pytest.mark.skipif(os.environ.get("HANDBENCH_DOCKER_TEST") != "1", reason="set HANDBENCH_DOCKER_TEST=1 to run"),
    pytest.mark.skipif(shutil.which("docker") is None, reason="no docker command on PATH"),
    pytest.mark.timeout(1200),
]


def docker(*args: str, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(["docker", *args], capture_output=True, text=True, timeout=timeout, check=False)


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass(frozen=True)
class Running:
    name: str  # container name
    url: str  # base URL on the host
    token: str  # the token the container generated and printed


def printed_token(name: str, deadline: float) -> str:
    """The token in the ready line of the container's log (`open http://localhost:8000/workbench/?token=...`)."""
    while True:
        found = re.search(r"/workbench/\?token=([A-Za-z0-9_\-]+)", docker("logs", name).stdout)
        if found:
            return found.group(1)
        if time.monotonic() > deadline:
            pytest.fail("no URL with a token in the log:\n" + docker("logs", name).stdout[-3000:])
        time.sleep(0.5)


@pytest.fixture(scope="module")
def container() -> Iterator[Running]:
    """Build the image, run it on a free host port, yield it; stop and remove it after."""
    build = docker("build", "-t", IMAGE, str(REPO), timeout=1100)
    assert build.returncode == 0, build.stdout[-3000:] + build.stderr[-3000:]
    name = f"handbench-test-{uuid.uuid4().hex[:8]}"
    port = free_port()
    run = docker("run", "-d", "--name", name, "-p", f"127.0.0.1:{port}:8000", IMAGE)
    assert run.returncode == 0, run.stderr
    url = f"http://127.0.0.1:{port}"
    try:
        try:
            wait_for_health(url, time.monotonic() + 90)
        except RuntimeError:
            pytest.fail("container never became healthy:\n" + docker("logs", name).stdout[-3000:])
        yield Running(name, url, printed_token(name, time.monotonic() + 30))
    finally:
        docker("stop", "-t", "10", name)
        docker("rm", "-f", name)


def test_health(container: Running) -> None:
    response = httpx.get(f"{container.url}/api/v1/health", timeout=5)
    assert response.status_code == 200
    assert response.json()["status"] == "ok"


def test_landing_page_and_workbench_client(container: Running) -> None:
    landing = httpx.get(f"{container.url}/", timeout=5)
    assert landing.status_code == 200
    assert 'href="/workbench/"' in landing.text
    assert httpx.get(f"{container.url}/workbench/", timeout=10).status_code == 401  # token mode
    workbench = httpx.get(f"{container.url}/workbench/", params={"token": container.token}, timeout=10)
    assert workbench.status_code == 200
    assert "<title>Viser</title>" in workbench.text


def test_image_runs_as_non_root(container: Running) -> None:
    uid = docker("exec", container.name, "id", "-u").stdout.strip()
    assert uid not in ("", "0")


def test_workbench_loads_a_hand_in_chromium(container: Running) -> None:
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} not found")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 800, "height": 600})
            page.goto(f"{container.url}/?token={container.token}")  # the printed URL's token sets the cookie
            page.get_by_role("link", name="Open the workbench").click()
            page.locator(".hb-status .hb-hand").first.wait_for(timeout=30_000)  # the first pass drawn
        finally:
            browser.close()


def test_plan_a_grasp_through_the_containers_api(container: Running) -> None:
    """Document 000's example planned by the running container; equilibrium checked from the response."""
    import math

    import numpy as np

    contacts = []
    for deg in (30, 150, 270):
        a = math.radians(deg)
        p = [0.03 * math.cos(a), 0.03 * math.sin(a), 0.0]
        contacts.append({"position": p, "normal": [-x / 0.03 for x in p]})
    body = {
        "contacts": contacts,
        "object_center": [0, 0, 0],
        "friction": {"mu": 0.3, "margin": 1.2},
        "external_wrench": [0.15, 0.173, 0.3, 0, 0, 0],
        "gravity": [0, 0, 0],
        "method": "socp",
    }
    auth = {"Authorization": f"Bearer {container.token}"}
    response = httpx.post(f"{container.url}/api/v1/grasp-plans", json=body, headers=auth, timeout=30)
    assert response.status_code == 200
    plan = response.json()
    assert plan["status"] == "feasible" and plan["quality"]["force_closure"] is True
    total = np.sum([c["force_world"] for c in plan["contacts"]], axis=0)
    assert np.allclose(total, -np.array([0.15, 0.173, 0.3]), atol=1e-6)


def test_uploads_live_on_the_data_volume(container: Running) -> None:
    path = docker("exec", container.name, "printenv", "HANDBENCH_DATA_DIR").stdout.strip()
    assert path == "/data"
    probe = docker("exec", container.name, "touch", "/data/.write-probe")
    assert probe.returncode == 0


def test_token_mode_refuses_without_the_printed_token(container: Running) -> None:
    assert len(container.token) >= 32
    refused = httpx.get(f"{container.url}/api/v1/hands", timeout=10)
    assert refused.status_code == 401 and refused.json()["error"]["code"] == "unauthorized"
    auth = {"Authorization": f"Bearer {container.token}"}
    assert httpx.get(f"{container.url}/api/v1/hands", headers=auth, timeout=10).status_code == 200


def test_cross_origin_upload_refused_even_with_the_token(container: Running) -> None:
    headers = {"Authorization": f"Bearer {container.token}", "Origin": "http://evil.example"}
    files = {"file": ("x.urdf", b"<robot name='x'><link name='a'/></robot>", "application/xml")}
    refused = httpx.post(f"{container.url}/api/v1/hands", files=files, headers=headers, timeout=10)
    assert refused.status_code == 403 and refused.json()["error"]["code"] == "cross_origin"
    ids = {h["id"] for h in httpx.get(f"{container.url}/api/v1/hands", headers=headers, timeout=10).json()["hands"]}
    assert "x" not in ids
