"""The security model over real HTTP and a real websocket (issue 11, item 7): Host, Origin / Sec-Fetch-Site,
token mode, rate limits, the sessions view, and the token printed by `handbench serve`.

Each server is the real app under uvicorn on a free loopback port (the workbench with the tiny test hands,
so its websocket is the real relay to viser). A client that is not on loopback is played through
`X-Forwarded-For`, which uvicorn trusts from 127.0.0.1 (its default `forwarded_allow_ips`), so the app sees
the forwarded address as the peer — as it does behind a reverse proxy on the same machine.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import uvicorn
import viser
from fastapi.testclient import TestClient
from pydantic import ValidationError
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect as ws_connect

from app.api.security import TokenBuckets, is_local_peer, normalise_origin
from app.main import create_app, uvicorn_config
from app.settings import Settings
from tests.api.conftest import document_000_body, gripper_urdf
from tests.workbench.tinyhands import TinyLibrary

REPO = Path(__file__).resolve().parents[2]
API = "/api/v1"
SUBPROTOCOL = f"viser-v{viser.__version__}"
FOREIGN = "http://evil.example"
REMOTE = {"X-Forwarded-For": "10.0.0.5"}  # a client on another machine, as a local reverse proxy reports it


class Served:
    """`create_app(settings)` under uvicorn in a thread on a free loopback port."""

    def __init__(self, settings: Settings, library_dir: Path, bind: str = "127.0.0.1"):
        self.app = create_app(settings, library=TinyLibrary(library_dir))
        self._server = uvicorn.Server(uvicorn_config(self.app, bind, 0))
        self._server.config.log_level = "warning"
        self._thread = threading.Thread(target=self._server.run, name="security-server", daemon=True)

    def start(self) -> Served:
        self._thread.start()
        deadline = time.monotonic() + 30
        while not self._server.started:
            assert time.monotonic() < deadline and self._thread.is_alive(), "server did not start"
            time.sleep(0.05)
        self.port = self._server.servers[0].sockets[0].getsockname()[1]
        self.url = f"http://127.0.0.1:{self.port}"
        return self

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(timeout=15)

    @property
    def token(self) -> str | None:
        return self.app.state.security.token


def serve(tmp_path: Path, bind: str = "127.0.0.1", **settings: object) -> Iterator[Served]:
    (tmp_path / "hands").mkdir(parents=True, exist_ok=True)
    served = Served(Settings(hand="tiny2", data_dir=tmp_path / "data", **settings), tmp_path / "hands", bind).start()
    try:
        yield served
    finally:
        served.stop()


@pytest.fixture(scope="module")
def loopback(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    """The default: bound to loopback, no token."""
    yield from serve(tmp_path_factory.mktemp("loopback"))


@pytest.fixture(scope="module")
def token_mode(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Served]:
    """Configured for a non-loopback bind (the docker image's 0.0.0.0), no token given: one is generated."""
    yield from serve(tmp_path_factory.mktemp("token"), host="0.0.0.0")


def upload(url: str, name: str, **headers: str) -> httpx.Response:
    files = {"file": (f"{name}.urdf", gripper_urdf(name).encode(), "application/xml")}
    return httpx.post(f"{url}{API}/hands", files=files, headers=headers, timeout=30)


def hand_ids(url: str, **headers: str) -> set[str]:
    response = httpx.get(f"{url}{API}/hands", headers=headers, timeout=10)
    assert response.status_code == 200
    return {hand["id"] for hand in response.json()["hands"]}


def assert_error(response: httpx.Response, status: int, code: str) -> dict:
    assert response.status_code == status, response.text
    error = response.json()["error"]
    assert set(error) == {"code", "message", "field"}
    assert error["code"] == code
    return error


# ---- cross-origin writes and DNS rebinding (loopback bind) ----


def test_cross_origin_upload_is_refused_and_not_stored(loopback: Served) -> None:
    """A page on another site POSTing a hand to localhost (the attack of issue 11): 403, nothing stored."""
    error = assert_error(upload(loopback.url, "evil1", Origin=FOREIGN), 403, "cross_origin")
    assert FOREIGN in error["message"] and "allowed_origins" in error["message"]
    assert_error(upload(loopback.url, "evil2", **{"Sec-Fetch-Site": "cross-site"}), 403, "cross_origin")
    assert_error(upload(loopback.url, "evil3", **{"Sec-Fetch-Site": "same-site"}), 403, "cross_origin")
    assert_error(upload(loopback.url, "evil4", Origin="null"), 403, "cross_origin")  # sandboxed frame, file://
    assert not {"evil1", "evil2", "evil3", "evil4"} & hand_ids(loopback.url)


def test_same_origin_and_non_browser_uploads_are_accepted(loopback: Served) -> None:
    own = upload(loopback.url, "own1", Origin=loopback.url, **{"Sec-Fetch-Site": "same-origin"})
    assert own.status_code == 201, own.text
    localhost = f"http://localhost:{loopback.port}"
    named = upload(loopback.url, "own2", Origin=localhost, Host=f"localhost:{loopback.port}")
    assert named.status_code == 201, named.text
    assert upload(loopback.url, "own3").status_code == 201  # curl / httpx: neither header
    assert upload(loopback.url, "own4", **{"Sec-Fetch-Site": "none"}).status_code == 201  # typed in the address bar
    assert {"own1", "own2", "own3", "own4"} <= hand_ids(loopback.url)
    other_port = f"http://127.0.0.1:{loopback.port + 1}"  # another port of this host is another origin
    assert_error(upload(loopback.url, "own5", Origin=other_port), 403, "cross_origin")


def test_a_foreign_origin_may_read_but_not_write(loopback: Served) -> None:
    """GETs are not checked for Origin (the browser's same-origin policy keeps the answer from the page)."""
    response = httpx.get(f"{loopback.url}{API}/hands", headers={"Origin": FOREIGN}, timeout=10)
    assert response.status_code == 200
    plan = httpx.post(f"{loopback.url}{API}/grasp-plans", json=document_000_body(), headers={"Origin": FOREIGN})
    assert_error(plan, 403, "cross_origin")


def test_foreign_host_is_refused_dns_rebinding(loopback: Served) -> None:
    """A rebinding page reaches 127.0.0.1 under its own name: the Host header gives it away."""
    for host in (f"evil.example:{loopback.port}", "evil.example", f"10.0.0.5:{loopback.port}"):
        error = assert_error(httpx.get(f"{loopback.url}{API}/hands", headers={"Host": host}), 403, "host_not_allowed")
        assert host in error["message"] and "allowed_hosts" in error["message"]
    for host in (f"localhost:{loopback.port}", "localhost", f"127.0.0.1:{loopback.port}", f"[::1]:{loopback.port}"):
        assert httpx.get(f"{loopback.url}{API}/hands", headers={"Host": host}).status_code == 200, host


def test_allowed_hosts_setting_serves_a_named_host(tmp_path: Path) -> None:
    for served in serve(tmp_path, allowed_hosts=["bench.lab"]):
        assert httpx.get(f"{served.url}{API}/hands", headers={"Host": "bench.lab:8000"}).status_code == 200
        assert_error(httpx.get(f"{served.url}{API}/hands", headers={"Host": "other.lab"}), 403, "host_not_allowed")


def test_allowed_origins_setting_accepts_a_listed_site(tmp_path: Path) -> None:
    for served in serve(tmp_path, allowed_origins=["https://tools.lab"]):
        headers = {"Origin": "https://tools.lab", "Sec-Fetch-Site": "cross-site"}
        assert (
            httpx.post(f"{served.url}{API}/grasp-plans", json=document_000_body(), headers=headers).status_code == 200
        )
        headers = {"Origin": "https://tools.lab:8443"}  # another port is another origin
        assert_error(
            httpx.post(f"{served.url}{API}/grasp-plans", json=document_000_body(), headers=headers), 403, "cross_origin"
        )


def ws_url(served: Served, query: str = "") -> str:
    return f"ws://127.0.0.1:{served.port}/workbench{query}"


def test_workbench_websocket_refuses_a_foreign_origin(loopback: Served) -> None:
    with pytest.raises(InvalidStatus) as refused:
        ws_connect(ws_url(loopback), origin=FOREIGN, subprotocols=[SUBPROTOCOL], open_timeout=10)  # type: ignore[arg-type]
    assert refused.value.response.status_code == 403
    with pytest.raises(InvalidStatus) as refused:
        ws_connect(
            ws_url(loopback),
            origin=loopback.url,  # type: ignore[arg-type]
            additional_headers={"Sec-Fetch-Site": "cross-site"},
            subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
            open_timeout=10,
        )
    assert refused.value.response.status_code == 403


def test_workbench_websocket_accepts_its_own_origin_only(loopback: Served) -> None:
    with ws_connect(ws_url(loopback), origin=loopback.url, subprotocols=[SUBPROTOCOL], open_timeout=10) as ws:  # type: ignore[arg-type]
        assert ws.subprotocol == SUBPROTOCOL
        assert isinstance(ws.recv(timeout=10), bytes)  # viser's first msgpack frame, through the relay
    other_port = f"http://127.0.0.1:{loopback.port + 1}"
    with pytest.raises(InvalidStatus) as refused:
        ws_connect(ws_url(loopback), origin=other_port, subprotocols=[SUBPROTOCOL], open_timeout=10)  # type: ignore[arg-type]
    assert refused.value.response.status_code == 403


# ---- token mode ----


def test_token_mode_refuses_without_the_token(token_mode: Served) -> None:
    assert token_mode.token and len(token_mode.token) >= 32
    url = token_mode.url
    error = assert_error(httpx.post(f"{url}{API}/grasp-plans", json=document_000_body()), 401, "unauthorized")
    assert "Authorization: Bearer" in error["message"] and "?token=" in error["message"]
    assert_error(httpx.get(f"{url}{API}/hands"), 401, "unauthorized")
    assert_error(httpx.get(f"{url}/workbench/"), 401, "unauthorized")
    assert_error(httpx.get(f"{url}{API}/workbench/sessions"), 401, "unauthorized")
    assert_error(upload(url, "intruder"), 401, "unauthorized")
    wrong = {"Authorization": "Bearer " + "x" * len(token_mode.token)}
    assert_error(httpx.get(f"{url}{API}/hands", headers=wrong), 401, "unauthorized")
    assert_error(httpx.get(f"{url}{API}/hands?token=nope"), 401, "unauthorized")


def test_token_mode_keeps_health_and_the_landing_page_open(token_mode: Served) -> None:
    assert httpx.get(f"{token_mode.url}{API}/health").status_code == 200  # the docker healthcheck
    landing = httpx.get(f"{token_mode.url}/")
    assert landing.status_code == 200 and 'href="/workbench/"' in landing.text
    assert httpx.get(f"{token_mode.url}/openapi.json", timeout=60).status_code == 200  # built on first use
    assert_error(httpx.get(f"{token_mode.url}{API}/objects"), 401, "unauthorized")  # the API itself is not open


def test_token_accepted_as_bearer_token_scheme_and_query(token_mode: Served) -> None:
    url, token = token_mode.url, token_mode.token
    assert_error(httpx.get(f"{url}{API}/hands"), 401, "unauthorized")
    assert httpx.get(f"{url}{API}/hands", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    assert httpx.get(f"{url}{API}/hands", headers={"Authorization": f"token {token}"}).status_code == 200
    assert httpx.get(f"{url}{API}/hands", params={"token": token}).status_code == 200
    plan = httpx.post(f"{url}{API}/grasp-plans", json=document_000_body(), headers={"Authorization": f"Bearer {token}"})
    assert plan.status_code == 200 and plan.json()["status"] == "feasible"


def test_opening_the_printed_url_sets_a_cookie_that_later_requests_carry(token_mode: Served) -> None:
    with httpx.Client(base_url=token_mode.url) as browser:
        page = browser.get("/workbench/", params={"token": token_mode.token})
        assert page.status_code == 200 and "<title>Viser</title>" in page.text
        cookie = page.headers["set-cookie"]
        name = f"handbench_token_{Settings().port}"
        assert cookie.startswith(f"{name}={token_mode.token};")
        assert {"HttpOnly", "SameSite=Strict", "Path=/"} <= {part.strip() for part in cookie.split(";")}
        assert browser.get(f"{API}/hands").status_code == 200  # no token in the URL: the cookie
        assert browser.get(f"{API}/workbench/sessions").status_code == 200
    assert httpx.get(f"{token_mode.url}{API}/hands").status_code == 401  # a client without the cookie


def test_token_mode_websocket_needs_the_token(token_mode: Served) -> None:
    own = token_mode.url
    with pytest.raises(InvalidStatus) as refused:
        ws_connect(ws_url(token_mode), origin=own, subprotocols=[SUBPROTOCOL], open_timeout=10)  # type: ignore[arg-type]
    assert refused.value.response.status_code in (401, 403)
    cookie = {"Cookie": f"handbench_token_{Settings().port}={token_mode.token}"}
    with ws_connect(
        ws_url(token_mode),
        origin=own,  # type: ignore[arg-type]
        additional_headers=cookie,
        subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
        open_timeout=10,
    ) as ws:
        assert isinstance(ws.recv(timeout=10), bytes)
    with ws_connect(ws_url(token_mode, f"?token={token_mode.token}"), origin=own, subprotocols=[SUBPROTOCOL]) as ws:  # type: ignore[arg-type]
        assert isinstance(ws.recv(timeout=10), bytes)


def test_an_explicit_token_is_required_on_loopback_too(tmp_path: Path) -> None:
    for served in serve(tmp_path, token="s3cret-for-the-test"):
        assert served.token == "s3cret-for-the-test"
        assert_error(httpx.get(f"{served.url}{API}/hands"), 401, "unauthorized")
        assert (
            httpx.get(f"{served.url}{API}/hands", headers={"Authorization": "Bearer s3cret-for-the-test"}).status_code
            == 200
        )


def test_public_reads_opens_reads_and_plans_not_writes(tmp_path: Path) -> None:
    for served in serve(tmp_path, host="0.0.0.0", public_reads=True):
        url = served.url
        assert httpx.get(f"{url}{API}/hands").status_code == 200
        assert httpx.get(f"{url}{API}/hands/tri8").status_code == 200
        assert httpx.get(f"{url}{API}/objects").status_code == 200
        assert httpx.post(f"{url}{API}/grasp-plans", json=document_000_body()).status_code == 200
        analysis = httpx.post(f"{url}{API}/hands/tri8/kinematics", json={})
        assert analysis.status_code != 401, analysis.text
        assert_error(upload(url, "intruder"), 401, "unauthorized")
        assert_error(httpx.delete(f"{url}{API}/hands/tri8"), 401, "unauthorized")
        assert_error(httpx.get(f"{url}{API}/workbench/sessions"), 401, "unauthorized")
        assert_error(httpx.get(f"{url}/workbench/"), 401, "unauthorized")


# ---- rate limits ----


def test_write_rate_limit_429_with_retry_after_then_recovery(tmp_path: Path) -> None:
    """A remote client's deletes drain the write bucket (burst 3, 0.2/s); reads go on; a wait refills it.
    (One token per 5 s, so a slow machine's 4 requests still fall within one refill.)"""
    for served in serve(tmp_path, write_rate_limit=0.2, write_rate_burst=3):
        delete = f"{served.url}{API}/hands/no-such-hand"
        for _ in range(3):
            assert httpx.delete(delete, headers=REMOTE).status_code == 404
        limited = httpx.delete(delete, headers=REMOTE)
        error = assert_error(limited, 429, "rate_limited")
        assert "write_rate_limit" in error["message"]
        assert limited.headers["retry-after"] == "5"  # one token at 0.2/s: under 5 s, rounded up
        assert httpx.get(f"{served.url}{API}/hands", headers=REMOTE).status_code == 200  # reads have their own bucket
        assert httpx.delete(delete, headers={"X-Forwarded-For": "10.0.0.6"}).status_code == 404  # per address
        for _ in range(20):  # loopback clients are not limited (bench_load's case)
            assert httpx.delete(delete).status_code == 404
        time.sleep(float(limited.headers["retry-after"]) + 0.05)
        assert httpx.delete(delete, headers=REMOTE).status_code == 404


def test_request_rate_limit_applies_to_loopback_when_asked(tmp_path: Path) -> None:
    for served in serve(tmp_path, rate_limit=0.2, rate_burst=5, rate_limit_loopback=True):  # a token per 5 s
        statuses = [httpx.get(f"{served.url}{API}/objects").status_code for _ in range(6)]
        assert statuses == [200] * 5 + [429]
        assert httpx.get(f"{served.url}{API}/health").status_code == 200  # the healthcheck is never limited
        time.sleep(5.05)  # > 1 token at 0.2/s
        assert httpx.get(f"{served.url}{API}/objects").status_code == 200


def test_token_buckets_forget_the_least_recent_client() -> None:
    """Bounded memory: at most `size` clients; a forgotten client starts again with a full burst."""
    buckets = TokenBuckets(rate=1.0, burst=2, size=3)
    now = 100.0
    assert [buckets.take("a", now) for _ in range(3)] == [0.0, 0.0, pytest.approx(1.0)]
    for key in "bcdefg":
        buckets.take(key, now)
    assert len(buckets) == 3
    assert buckets.take("a", now) == 0.0  # forgotten, so full again
    assert buckets.take("g", now + 0.5) == 0.0  # g: 1 token left + 0.5 s at 1/s = 1.5, one taken
    assert buckets.take("g", now + 0.5) == pytest.approx(0.5)  # 0.5 left: half a second to the next


# ---- sessions view ----


def test_sessions_view_refused_to_a_remote_client_without_the_token(loopback: Served) -> None:
    refused = httpx.get(f"{loopback.url}{API}/workbench/sessions", headers=REMOTE)
    error = assert_error(refused, 403, "forbidden")
    assert "loopback" in error["message"] and error["field"] == "token"
    local = httpx.get(f"{loopback.url}{API}/workbench/sessions")
    assert local.status_code == 200 and "sessions" in local.json()


def test_sessions_view_for_a_remote_client_with_the_token(tmp_path: Path) -> None:
    for served in serve(tmp_path, token="tok-sessions"):
        headers = {**REMOTE, "Authorization": "Bearer tok-sessions"}
        assert httpx.get(f"{served.url}{API}/workbench/sessions", headers=headers).status_code == 200
        assert_error(httpx.get(f"{served.url}{API}/workbench/sessions", headers=REMOTE), 401, "unauthorized")


def test_in_process_clients_count_as_local(tmp_path: Path) -> None:
    """Starlette's TestClient (peer 'testclient', Host 'testserver') is no network peer: no Host check; a
    faked remote peer gets the rules of one."""
    app = create_app(Settings(data_dir=tmp_path))
    assert TestClient(app).get(f"{API}/workbench/sessions").status_code == 503  # past the gate: no workbench
    remote = TestClient(app, base_url="http://localhost", client=("10.0.0.5", 1234))
    assert_error(remote.get(f"{API}/workbench/sessions"), 403, "forbidden")  # type: ignore[arg-type]
    assert_error(TestClient(app, client=("10.0.0.5", 1234)).get(f"{API}/hands"), 403, "host_not_allowed")  # type: ignore[arg-type]
    assert is_local_peer(None) and is_local_peer(("::ffff:127.0.0.1", 1)) and not is_local_peer(("192.168.1.2", 1))


def test_list_settings_from_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HANDBENCH_ALLOWED_HOSTS", "a.lab, b.lab")
    monkeypatch.setenv("HANDBENCH_ALLOWED_ORIGINS", '["https://tools.lab", "http://x.lab:9000"]')
    settings = Settings()
    assert settings.allowed_hosts == ["a.lab", "b.lab"]
    assert settings.allowed_origins == ["https://tools.lab", "http://x.lab:9000"]
    with pytest.raises(ValidationError, match="allowed_origins: 'tools.lab' is not an origin"):
        Settings(allowed_origins=["tools.lab"])


def test_origin_normalisation() -> None:
    assert normalise_origin("HTTP://LocalHost") == "http://localhost:80"
    assert normalise_origin("https://a.b:443") == normalise_origin("https://a.b")
    assert normalise_origin("http://[::1]:8000") == "http://[::1]:8000"
    assert normalise_origin("null") is None


def own_network_address() -> str | None:
    """This machine's IPv4 address on its default route (no packet is sent), or None."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.connect(("10.255.255.255", 1))
        except OSError:
            return None
        address = sock.getsockname()[0]
    return None if address.startswith("127.") or address == "0.0.0.0" else address


def test_an_app_configured_for_loopback_but_bound_wider_refuses_the_network(tmp_path: Path) -> None:
    """`uvicorn --host 0.0.0.0` on an app whose settings say loopback (no token): requests that arrive on
    another address are refused rather than served without a token — by the Host check, and, when
    allowed_hosts lets the name through, because they came in on a non-loopback address; loopback and health
    still answer."""
    address = own_network_address()
    if address is None:
        pytest.skip("this machine has no non-loopback IPv4 address")
    for served in serve(tmp_path / "plain", bind="0.0.0.0"):
        assert_error(httpx.get(f"http://{address}:{served.port}{API}/hands"), 403, "host_not_allowed")
    for served in serve(tmp_path / "named", bind="0.0.0.0", allowed_hosts=[address]):
        outside = f"http://{address}:{served.port}"
        error = assert_error(httpx.get(f"{outside}{API}/hands"), 403, "not_loopback")
        assert "HANDBENCH_HOST" in error["message"]
        assert httpx.get(f"{outside}{API}/health").status_code == 200
        assert httpx.get(f"{served.url}{API}/hands").status_code == 200


# ---- the token printed by `handbench serve` ----


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def serve_and_read_token(tmp_path: Path, *args: str) -> tuple[subprocess.Popen[str], int, str]:
    """`python -m app.cli serve --host 0.0.0.0 ...` in a subprocess; its port and the token its ready line shows."""
    port = free_port()
    env = {k: v for k, v in os.environ.items() if not k.startswith("HANDBENCH_")}
    env["HANDBENCH_DATA_DIR"] = str(tmp_path / "data")
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--host", "0.0.0.0", "--port", str(port), *args],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    lines: list[str] = []
    deadline = time.monotonic() + 120
    assert process.stdout is not None
    for line in process.stdout:
        lines.append(line)
        found = re.search(rf"open http://localhost:{port}/workbench/\?token=([A-Za-z0-9_\-]+) ", line)
        if found:
            return process, port, found.group(1)
        assert time.monotonic() < deadline, "".join(lines)
    stop(process)
    pytest.fail("serve printed no URL with a token:\n" + "".join(lines))


def stop(process: subprocess.Popen[str]) -> None:
    os.killpg(process.pid, signal.SIGINT)
    try:
        process.wait(timeout=20)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=10)


@pytest.mark.timeout(300)
@pytest.mark.parametrize("workers", [1, 2])
def test_serve_on_any_address_prints_a_generated_token_every_worker_knows(tmp_path: Path, workers: int) -> None:
    process, port, token = serve_and_read_token(tmp_path, "--workers", str(workers))
    try:
        url = f"http://127.0.0.1:{port}"
        assert len(token) >= 32
        assert_error(httpx.get(f"{url}{API}/hands"), 401, "unauthorized")
        for _ in range(12):  # a new connection each: with two workers both answer some
            assert httpx.get(f"{url}{API}/hands", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    finally:
        stop(process)
