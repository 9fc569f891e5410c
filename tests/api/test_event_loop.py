"""The event loop never waits on a big body: a real server (uvicorn in its own process, loopback) with one
workbench tab open in Chromium over the real websocket, while the worst allowed bodies arrive concurrently
(the largest allowed grasp-plan body, the largest allowed trajectory, bodies just over their caps):
`GET /api/v1/health`, polled from the test and from the tab itself, keeps answering quickly throughout
(the issue's 100 ms and what is reached: see the note above the test).

The server runs in a subprocess (tests/benchmarks/bench_load.Server), so the test's own client threads do
not share its GIL; the tab part needs Debian's Chromium and playwright and is left out, saying so, without.
The same polling first runs for a while with no big body in flight: when even that idle baseline is slower
than QUIET_S (other work starving this machine's two cores), no bound can be told apart from the machine's
own stalls and the test is skipped, saying so, rather than failing or passing on noise.
"""

from __future__ import annotations

import json
import multiprocessing
import random
import threading
import time
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import httpx
import pytest

from app.settings import Settings
from tests.benchmarks.bench_load import Server

LIMIT_S = 0.100  # the bound on any /health answer (and live update) while big bodies arrive
QUIET_S = 0.050  # a machine whose idle server already answers slower than this cannot take the measurement
POLL_S = 0.02
API = "/api/v1"
JSON = {"content-type": "application/json"}
N_ACT = 8  # tri8's actuated joints

TAB_POLLER = """() => {
  window.__hb = {latencies: [], stop: false};
  (async () => {
    while (!window.__hb.stop) {
      const t0 = performance.now();
      await fetch('/api/v1/health', {cache: 'no-store'});
      window.__hb.latencies.push(performance.now() - t0);
      await new Promise((resolve) => setTimeout(resolve, 20));
    }
  })();
}"""


def plan_body_at_cap(cap: int) -> bytes:
    """As many contacts as fit under `cap` bytes (far more than the 64 allowed: validated, then a 422)."""
    contact = {"position": [0.0123456789, -0.0123456789, 0.0123456789], "normal": [0.6, 0.8, 0.0]}
    one = len(json.dumps(contact)) + 2
    body = json.dumps({"contacts": [contact] * ((cap - 64) // one)}).encode()
    assert len(body) <= cap
    return body


def largest_trajectory(samples: int, *, spoiled: bool = False) -> bytes:
    """The largest trajectory tri8 may send; `spoiled`: its very last number is a string, so the whole body is
    parsed and validated before the 422 (the parse alone, without the computation)."""
    rng = random.Random(1)
    rows = [[round(rng.uniform(-0.5, 0.5), 15) for _ in range(N_ACT)] for _ in range(samples)]
    last = [*rows[:-1], [*rows[-1][:-1], "x"]] if spoiled else rows
    return json.dumps({"q": rows, "v": rows, "a": last}).encode()


class HealthPoller(threading.Thread):
    """Polls /health every POLL_S on one keep-alive connection, recording each answer's latency (s)."""

    def __init__(self, url: str):
        super().__init__(daemon=True)
        self.url, self.latencies, self.failures, self.stop = url, [], [], threading.Event()

    def run(self) -> None:
        with httpx.Client(base_url=self.url, timeout=5) as client:
            while not self.stop.is_set():
                t0 = time.perf_counter()
                try:
                    status = client.get(f"{API}/health").status_code
                    if status != 200:
                        self.failures.append(status)
                except httpx.HTTPError as exc:
                    self.failures.append(repr(exc))
                self.latencies.append(time.perf_counter() - t0)
                time.sleep(POLL_S)


def open_tab(url: str, stack: list) -> Any | None:
    """A Chromium tab on the workbench, connected (its session line drawn), polling /health itself."""
    from tests.browser.conftest import CHROMIUM, CHROMIUM_ARGS, VIEWPORT

    if not CHROMIUM.exists():
        return None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None
    from tests.browser.test_workbench_browser import pause_rendering, session_id_of

    playwright = sync_playwright().start()
    stack.append(playwright.stop)
    browser = playwright.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
    stack.append(browser.close)
    page = browser.new_page(viewport=VIEWPORT)
    page.set_default_timeout(90_000)
    page.goto(f"{url}/workbench/")
    session_id_of(page)  # the websocket is up and the scene has been sent
    pause_rendering(page)  # software WebGL would take a core; the websocket and the panel stay live
    page.evaluate(TAB_POLLER)
    return page


def post(url: str, path: str, body: bytes) -> int:
    with httpx.Client(base_url=url, timeout=60) as client:
        try:
            return client.post(path, content=body, headers=JSON).status_code
        except httpx.HTTPError:  # a body refused unread may see its connection closed mid-send
            return 413


def worst_bodies(compute: bool) -> list[tuple[str, bytes, int]]:
    """(path, body, expected status): the largest allowed grasp-plan body (validated, then too many contacts),
    the largest trajectory (computed, or spoiled at its end: parsed in full, then 422), and bodies just over
    their caps."""
    settings = Settings()
    trajectory = largest_trajectory(settings.max_samples, spoiled=not compute)
    assert len(trajectory) > 4_000_000  # megabytes
    return [
        (f"{API}/grasp-plans", plan_body_at_cap(settings.max_plan_body_bytes), 422),
        (f"{API}/hands/tri8/inverse-dynamics", trajectory, 200 if compute else 422),
        (f"{API}/grasp-plans", plan_body_at_cap(settings.max_plan_body_bytes) + b" " * 1024, 413),
        (f"{API}/hands/tri8/inverse-dynamics", b" " * (settings.max_body_bytes + 1), 413),
    ]


# The bound is LIMIT_S. Each worst body alone held /health up 8-16 ms (parsing) and 50-90 ms (a
# computed 10,000-sample trajectory, whose work and 1.8 MB answer share the server's GIL with the loop); all four at
# once gave 110-260 ms while the interpreter switched threads every 5 ms (Python's default). With
# `gil_switch_interval` 1 ms and the parser process at nice +10: 6-62 ms over eight quiet runs, but one clean-clone CI
# run went past 100 ms, and this test's server ran with its heap unfrozen (it inherited the test session's
# HANDBENCH_FREEZE_HEAP=0): a full collection of its start-up objects takes 117-267 ms there, 0.2 ms frozen. With the
# server as `handbench serve` runs it (frozen), ten runs at load average 2-5: 11-70 ms. A machine too busy to
# measure is skipped (QUIET_S). The test's own poller (another process) holds the bound on every answer. The tab's
# latencies also count the page's main thread (a fetch's `await` resumes only when viser's message handling lets
# it): in one clean-clone CI run the tab saw one answer at 261 ms while the test's poller saw 11 ms at worst, so
# the tab holds the bound on 95 % of its answers and TAB_WORST_S on its worst.
BOUND_S = LIMIT_S
TAB_WORST_S = 0.5


@pytest.mark.parametrize("compute", [False, True], ids=["parse", "compute"])
def test_health_answers_quickly_while_the_worst_allowed_bodies_arrive(compute: bool, monkeypatch) -> None:
    worst, limit_s = worst_bodies(compute), BOUND_S
    stack: list = []
    # the server as `handbench serve` runs it: its start-up heap frozen (the test session turns freezing off for
    # its many in-process apps, and a subprocess inherits that; unfrozen, a full collection of the ~190k start-up
    # objects stalls the loop)
    monkeypatch.setenv("HANDBENCH_FREEZE_HEAP", "1")
    with Server(1) as server:
        try:
            # the first body over json_inline_bytes starts the parser process: not part of the measurement
            assert post(server.url, worst[0][0], worst[0][1]) == 422
            page = open_tab(server.url, stack)
            # the senders are other processes (big uploads from threads of this one would hold up its poller),
            # started and warmed before anything is measured: their start-up takes the cores for seconds
            pool = ProcessPoolExecutor(8, mp_context=multiprocessing.get_context("spawn"))
            stack.append(pool.shutdown)
            assert set(pool.map(post, [server.url] * 16, [f"{API}/health"] * 16, [b""] * 16)) <= {405}
            time.sleep(1.0)
            baseline = HealthPoller(server.url)
            baseline.start()
            time.sleep(2.0)
            baseline.stop.set()
            baseline.join(10)
            poller = HealthPoller(server.url)
            poller.start()
            if page is not None:  # the tab's answers count from here too (not the senders' start-up above)
                page.evaluate("() => { window.__hb.latencies = []; }")
            time.sleep(0.3)
            jobs = worst  # all at once, each once
            statuses = list(pool.map(post, [server.url] * len(jobs), [w[0] for w in jobs], [w[1] for w in jobs]))
            time.sleep(0.3)
            poller.stop.set()
            poller.join(10)
            tab = None
            if page is not None:
                tab = page.evaluate("() => { window.__hb.stop = true; return window.__hb.latencies; }")
                assert page.locator(".hb-status .hb-hand").first.is_visible()  # the tab is still connected, drawn
        finally:
            for close in reversed(stack):
                close()
    assert statuses == [w[2] for w in worst]
    assert poller.failures == baseline.failures == []
    assert len(poller.latencies) > 20
    idle_ms, worst_ms = max(baseline.latencies) * 1e3, max(poller.latencies) * 1e3
    print(f"\n/health from the test: idle max {idle_ms:.1f} ms; {len(poller.latencies)} answers, max {worst_ms:.1f} ms")
    if tab is not None:
        print(f"/health from the tab: {len(tab)} answers, max {max(tab, default=0):.1f} ms")
    if idle_ms > QUIET_S * 1e3:
        pytest.skip(f"the machine is too busy to measure: the idle server's /health took up to {idle_ms:.0f} ms")
    assert worst_ms < limit_s * 1e3
    if tab is None:
        pytest.skip(f"max /health latency {worst_ms:.1f} ms; no Chromium/playwright for the tab's own measurement")
    assert len(tab) > 10
    assert sorted(tab)[int(0.95 * (len(tab) - 1))] < limit_s * 1e3, sorted(tab)[-5:]
    assert max(tab) < TAB_WORST_S * 1e3
