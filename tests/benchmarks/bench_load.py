"""Load benchmark: the real server (uvicorn, loopback sockets) under a bounded burst of grasp-plan requests.

    python -m tests.benchmarks.bench_load [--requests 2000] [--concurrency 16] [--workers 1 2] [--client wrk|python]
                                          [--tab]

For each worker count it starts `uvicorn app.main:create_app --factory --workers N` on a free loopback
port (data folder: a fresh temporary one), warms it up, sends `--requests` POST /api/v1/grasp-plans at
`--concurrency` open keep-alive connections, stops the server, and prints throughput, p50 / p99 latency
and the error count (non-200 answers and socket errors), with the machine's 1-minute load average after the run.
Before any request it waits until the server's processes are idle (`Server.settle`: the children each worker
starts in its lifespan import for seconds after health first answers). The request is document 000's three-contact
explicit-contact plan, once without the quality step (`"quality": false`) and once with it (the default).
Load comes from Debian's `wrk` with a Lua script when it is installed (`apt-get install -y wrk`), else from
an httpx/asyncio keep-alive client (which itself needs much of a core). It also times `plan_grasp` in this
process, to separate the pipeline's own cost from the server's per-request overhead, and reports the
server processes' CPU time per plan (user + system), which other load on the machine barely changes,
split into *plan* (the CPU time of what the server runs on its compute pool for one request: building
the core request, `plan_grasp`, the answer as plain data; timed here with the thread's CPU clock) and
*overhead* (the rest: HTTP parsing, routing, body validation, the thread hop, JSON encoding, middlewares).
With `--tab`, a workbench tab is open in Chromium during every run and polls `/health` itself: the table adds its
answers, worst and p99 latency (issue 11: no live update slower than 100 ms while the load runs).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

from tests.benchmarks.common import ms, print_table, time_call

ROOT = Path(__file__).resolve().parents[2]
PATH = "/api/v1/grasp-plans"

WRK_SCRIPT = """
-- each thread stops after HB_QUOTA responses and leaves a marker file; the caller then interrupts wrk (which
-- would otherwise wait out -d) and wrk reports. Wall time from LuaJIT's monotonic clock.
local ffi = require("ffi")
ffi.cdef[[ typedef struct { long tv_sec; long tv_nsec; } hb_timespec; int clock_gettime(int, hb_timespec *); ]]
local ts = ffi.new("hb_timespec")
local function now() ffi.C.clock_gettime(1, ts); return tonumber(ts.tv_sec) + tonumber(ts.tv_nsec) * 1e-9 end
local threads = {}
function setup(thread) table.insert(threads, thread); thread:set("id", #threads) end
wrk.method = "POST"
wrk.headers["Content-Type"] = "application/json"
wrk.body = os.getenv("HB_BODY")
quota = tonumber(os.getenv("HB_QUOTA"))
count, bad, t_first, t_last = 0, 0, 0, 0
function request()
  if t_first == 0 then t_first = now() end
  return wrk.format()
end
function response(status, headers, body)
  count = count + 1
  if status ~= 200 then bad = bad + 1 end
  t_last = now()
  if count == quota then
    io.open(os.getenv("HB_DONE") .. id, "w"):close()
    wrk.thread:stop()
  end
end
function done(summary, latency, requests)
  local first, last, n, non200 = math.huge, 0, 0, 0
  for _, t in ipairs(threads) do
    first = math.min(first, t:get("t_first")); last = math.max(last, t:get("t_last"))
    n = n + t:get("count"); non200 = non200 + t:get("bad")
  end
  local e = summary.errors
  io.write(string.format('HB_RESULT {"requests": %d, "seconds": %.6f, "p50_us": %d, "p99_us": %d, '
    .. '"max_us": %d, "errors": %d}\\n', n, last - first, latency:percentile(50), latency:percentile(99),
    latency.max, non200 + e.connect + e.read + e.write + e.timeout))
end
"""


def document_000_body(quality: bool) -> dict:
    """Document 000's example (the README's request), with or without the quality step."""
    from app.api.schemas import DOCUMENT_000

    return {**DOCUMENT_000, "quality": quality}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


REUSEPORT_WORKER = """
import socket, sys
import uvicorn
from app.main import create_app
sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)  # the kernel spreads connections over the workers
sock.bind(("127.0.0.1", int(sys.argv[1])))
sock.listen(2048)
try:
    uvicorn.Server(uvicorn.Config(create_app(), log_level="warning", access_log=False)).run(sockets=[sock])
except KeyboardInterrupt:
    pass
"""


class Server:
    """The app on loopback in subprocesses: `uvicorn --workers N` (one shared listening socket), or with
    `reuse_port` N independent uvicorn processes on SO_REUSEPORT sockets."""

    def __init__(self, workers: int, *, reuse_port: bool = False, env: dict[str, str] | None = None):
        self.workers = workers
        self.reuse_port = reuse_port
        self.env = env or {}  # extra environment of the server (HANDBENCH_* settings)
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.data_dir = tempfile.mkdtemp(prefix="handbench-bench-")
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> Server:
        env = {**os.environ, "HANDBENCH_DATA_DIR": self.data_dir, "PYTHONPATH": str(ROOT), **self.env}
        if self.reuse_port:
            cmds = [[sys.executable, "-c", REUSEPORT_WORKER, str(self.port)]] * self.workers
        else:
            cmds = [
                [
                    sys.executable,
                    "-m",
                    "uvicorn",
                    "app.main:create_app",
                    "--factory",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    str(self.port),
                    "--workers",
                    str(self.workers),
                    "--no-access-log",
                    "--log-level",
                    "warning",
                ]
            ]
        self.procs = [subprocess.Popen(cmd, env=env, cwd=ROOT, start_new_session=True) for cmd in cmds]
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/api/v1/health", timeout=1).status_code == 200:
                    time.sleep(2.0 if self.reuse_port else 0.0)  # let every worker come up
                    return self
            except httpx.HTTPError:
                time.sleep(0.2)
            if any(p.poll() is not None for p in self.procs):
                self.__exit__()
                raise RuntimeError("the server exited on start")
        self.__exit__()
        raise RuntimeError("server did not answer within 60 s")

    def settle(self, *, idle_cpu: float = 0.05, window_s: float = 0.5, timeout_s: float = 60.0) -> float:
        """Wait until the server's processes are idle (under `idle_cpu` CPU-s per s over `window_s`), at most
        `timeout_s`; returns the s waited. Health answers while the children each worker starts in its lifespan
        (the JSON parser process, the upload sandbox's forkserver and worker) are still importing: ~6 CPU-s for
        2 workers over the first ~7 s, which a run started at once counts as the server's (1-2 ms a plan) and
        which takes the cores from the workers."""
        start = time.monotonic()
        last = self.cpu_seconds()
        while time.monotonic() - start < timeout_s:
            time.sleep(window_s)
            now = self.cpu_seconds()
            if now - last < idle_cpu * window_s:
                break
            last = now
        return time.monotonic() - start

    def cpu_seconds(self) -> float:
        """CPU time (user + system, s) used so far by every server process (workers included)."""
        pids, total = [p.pid for p in self.procs], 0.0
        while pids:
            pid = pids.pop()
            try:
                fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
                total += (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
                pids += [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
            except (OSError, ValueError, IndexError):
                continue
        return total

    def __exit__(self, *exc) -> None:
        for proc in self.procs:
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
        for proc in self.procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        shutil.rmtree(self.data_dir, ignore_errors=True)


def run_wrk(url: str, body: dict, requests: int, concurrency: int, threads: int = 2) -> dict:
    """Send `requests` POSTs with wrk (each thread stops after its share); returns the result dict."""
    work = Path(tempfile.mkdtemp(prefix="handbench-wrk-"))
    script = work / "plan.lua"
    script.write_text(WRK_SCRIPT)
    env = {
        **os.environ,
        "HB_BODY": json.dumps(body),
        "HB_QUOTA": str(max(1, requests // threads)),
        "HB_DONE": str(work / "done-"),
    }
    cmd = [
        "wrk",
        "-t",
        str(threads),
        "-c",
        str(concurrency),
        "-d",
        "300s",
        "--timeout",
        "10s",
        "-s",
        str(script),
        f"{url}{PATH}",
    ]
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300
        while len(list(work.glob("done-*"))) < threads and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        proc.send_signal(signal.SIGINT)  # wrk reports on SIGINT
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        shutil.rmtree(work, ignore_errors=True)
    line = next((line for line in out.splitlines() if line.startswith("HB_RESULT ")), None)
    if line is None:
        raise RuntimeError(f"wrk gave no result: {out[-500:]} {err[-500:]}")
    r = json.loads(line.removeprefix("HB_RESULT "))
    return {
        "requests": r["requests"],
        "seconds": r["seconds"],
        "p50": r["p50_us"] / 1e6,
        "p99": r["p99_us"] / 1e6,
        "errors": r["errors"],
    }


async def _python_load(url: str, body: dict, requests: int, concurrency: int) -> dict:
    latencies: list[float] = []
    errors = 0
    remaining = requests
    payload = json.dumps(body).encode()
    headers = {"content-type": "application/json"}
    limits = httpx.Limits(max_connections=concurrency, max_keepalive_connections=concurrency)
    async with httpx.AsyncClient(base_url=url, limits=limits, timeout=10) as client:

        async def worker() -> None:
            nonlocal remaining, errors
            while remaining > 0:
                remaining -= 1
                t0 = time.perf_counter()
                try:
                    r = await client.post(PATH, content=payload, headers=headers)
                    errors += r.status_code != 200
                except httpx.HTTPError:
                    errors += 1
                latencies.append(time.perf_counter() - t0)

        start = time.perf_counter()
        await asyncio.gather(*(worker() for _ in range(concurrency)))
        seconds = time.perf_counter() - start
    latencies.sort()
    p = lambda q: latencies[min(len(latencies) - 1, int(q * (len(latencies) - 1)))]  # noqa: E731
    return {
        "requests": len(latencies),
        "seconds": seconds,
        "p50": statistics.median(latencies),
        "p99": p(0.99),
        "errors": errors,
    }


def run_python(url: str, body: dict, requests: int, concurrency: int) -> dict:
    """The same load from an httpx/asyncio keep-alive client."""
    return asyncio.run(_python_load(url, body, requests, concurrency))


def time_plan_grasp(quality: bool):
    """plan_grasp's own cost for the benchmark's request, in this process (wall time, s)."""
    from app.api.grasp_plans import grasp_request
    from app.api.schemas import GraspPlanRequest
    from app.core.plan import plan_grasp
    from app.storage import HandCatalogue, Store

    store = Store(tempfile.mkdtemp())
    request = grasp_request(HandCatalogue(store), store, GraspPlanRequest.model_validate(document_000_body(quality)))
    return time_call(lambda: plan_grasp(request), repeats=300, warmup=20, budget=10.0)


def time_pipeline_cpu(quality: bool):
    """CPU time (s, this thread's clock) of the server's compute-pool work for one request:
    `app.api.grasp_plans.plan` (core request, plan_grasp, answer as plain data)."""
    from app.api.grasp_plans import plan
    from app.api.schemas import GraspPlanRequest
    from app.storage import HandCatalogue, Store

    store = Store(tempfile.mkdtemp())
    hands, body = HandCatalogue(store), GraspPlanRequest.model_validate(document_000_body(quality))
    return time_call(lambda: plan(hands, store, body), repeats=1000, warmup=50, budget=10.0, clock=time.thread_time)


def open_tab(url: str, stack: contextlib.ExitStack) -> Any | None:
    """A workbench tab in Chromium on `url`, connected, its rendering paused, polling /health itself every 20 ms
    (the event-loop test's tab, `tests/api/test_event_loop.py`); None without Chromium or playwright."""
    from tests.api.test_event_loop import open_tab as event_loop_tab

    closers: list = []
    stack.callback(lambda: [close() for close in reversed(closers)])
    page = event_loop_tab(url, closers)
    if page is None:
        print("no Chromium/playwright: the tab columns are left empty", flush=True)
    return page


def tab_columns(latencies: list[float]) -> list[str]:
    """(answers, worst ms, p99 ms) of the tab's /health polls during one run."""
    if not latencies:
        return ["0", "-", "-"]
    ordered = sorted(latencies)
    return [str(len(ordered)), f"{ordered[-1]:.1f}", f"{ordered[min(len(ordered) - 1, int(0.99 * len(ordered)))]:.1f}"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--requests", type=int, default=2000, help="requests per run (default 2000)")
    parser.add_argument("--concurrency", type=int, default=16, help="open connections (default 16)")
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2], help="worker counts to compare")
    parser.add_argument("--client", choices=["auto", "wrk", "python"], default="auto")
    parser.add_argument(
        "--quality",
        choices=["off", "on", "both"],
        default="both",
        help="plans without / with the quality step (default both)",
    )
    parser.add_argument(
        "--mode",
        choices=["uvicorn", "reuseport", "both"],
        default="both",
        help="several workers as `uvicorn --workers N` (one shared socket) or as N processes on "
        "SO_REUSEPORT sockets (default both)",
    )
    parser.add_argument(
        "--tab",
        action="store_true",
        help="a workbench tab open in Chromium during each run, polling /health itself: its worst and p99 "
        "latencies in the table (needs Debian's chromium and playwright)",
    )
    args = parser.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # so that the servers are stopped on the way out
    client = args.client if args.client != "auto" else ("wrk" if shutil.which("wrk") else "python")
    load = run_wrk if client == "wrk" else run_python
    qualities = {"off": [False], "on": [True], "both": [False, True]}[args.quality]
    print(
        f"load client: {client}; {args.requests} requests per run at concurrency {args.concurrency}; "
        f"{os.cpu_count()} CPUs"
    )
    rows, pipeline = [], {}
    for quality in qualities:
        t = time_plan_grasp(quality)
        pipeline[quality] = time_pipeline_cpu(quality).median
        rows.append([f"quality {'on' if quality else 'off'}", ms(t.median), ms(t.p99), ms(pipeline[quality])])
    print_table(
        ["in-process", "plan_grasp median ms", "p99 ms", "server's plan work CPU ms"],
        rows,
        title="\nplan_grasp's own cost (wall) and the server's per-request plan work (CPU)",
    )
    modes = ["uvicorn", "reuseport"] if args.mode == "both" else [args.mode]
    results = []
    for workers in args.workers:
        for mode in modes if workers > 1 else modes[:1]:
            with Server(workers, reuse_port=mode == "reuseport") as server, contextlib.ExitStack() as stack:
                page = open_tab(server.url, stack) if args.tab else None
                print(f"{workers} worker(s), {mode}: idle after {server.settle():.1f} s", flush=True)
                for quality in qualities:
                    body = document_000_body(quality)
                    load(server.url, body, min(200 * workers, args.requests), args.concurrency)  # warm-up
                    if page is not None:
                        page.evaluate("() => { window.__hb.latencies = []; }")
                    cpu = server.cpu_seconds()
                    r = load(server.url, body, args.requests, args.concurrency)
                    cpu = (server.cpu_seconds() - cpu) / r["requests"]
                    tab = [] if page is None else page.evaluate("() => window.__hb.latencies.slice()")
                    results.append(
                        [
                            workers,
                            mode if workers > 1 else "-",
                            "on" if quality else "off",
                            r["requests"],
                            r["errors"],
                            f"{r['requests'] / r['seconds']:.0f}",
                            ms(r["p50"]),
                            ms(r["p99"]),
                            ms(cpu),
                            ms(pipeline[quality]),
                            ms(cpu - pipeline[quality]),
                            f"{os.getloadavg()[0]:.1f}",
                            *(tab_columns(tab) if args.tab else []),
                        ]
                    )
    print_table(
        [
            "workers",
            "mode",
            "quality",
            "requests",
            "errors",
            "plans/s",
            "p50 ms",
            "p99 ms",
            "server CPU ms/plan",
            "plan",
            "overhead",
            "load avg",
            *(["tab /health n", "tab max ms", "tab p99 ms"] if args.tab else []),
        ],
        results,
        title="\nPOST /api/v1/grasp-plans, document 000's 3-contact explicit-contact plan",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
