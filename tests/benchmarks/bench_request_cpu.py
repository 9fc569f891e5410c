"""Server CPU per grasp-plan request, configurations side by side: a measurement that a shared machine moves little.

    python -m tests.benchmarks.bench_request_cpu [--config NAME=SETTING=VALUE,...] [--cycles 10] [--requests 800]

Part 1, in this process (no HTTP): the CPU time of the server's compute-pool work for document 000's plan with
the quality step (`app.api.grasp_plans.plan`), called directly in a loop, then through a `ComputePool` of 1, 2
and 8 threads from an asyncio loop with 1 or 16 calls in flight (process CPU time over all calls: the hop to the
pool thread and back, and what threads contending for the GIL cost).

Part 2, in this process too: the request driven straight into the ASGI app (`create_app`, no sockets, no
lifespan), one at a time on uvloop, with the plan's answer precomputed and no thread hop (the app's own stack:
security, keep-alive, body caps, GZip, routing, dependencies, validation, encoding), then through the compute pool,
then the real plan, and the real plan without the hop (rounds interleaved).

Part 3, over loopback sockets: one single-worker server per configuration (`uvicorn app.main:create_app`,
bench_load's `Server`, HANDBENCH_* variables from `--config`), all up at once and idle first (`Server.settle`);
then `--cycles` cycles, each sending `--requests` POST /api/v1/grasp-plans at `--concurrency` keep-alive
connections to every server in turn (the order reversed every other cycle), from stdlib `http.client` threads.
Neighbouring rounds share the machine's state (other work, clock speed), so the per-cycle ratio to the first
configuration is robust where a single wrk run on a shared box is not. Reported: each server process's CPU time
(user + system, /proc) per request, its event-loop thread's share, requests/s; medians over the cycles.
"""

from __future__ import annotations

import argparse
import asyncio
import http.client
import json
import os
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

from tests.benchmarks.bench_load import PATH, Server, document_000_body
from tests.benchmarks.common import print_table

TICK = os.sysconf("SC_CLK_TCK")
DEFAULT_CONFIGS = ("threads8=PLAN_THREADS=8", "threads2=PLAN_THREADS=2", "threads1=PLAN_THREADS=1")


def thread_cpu(pid: int, tid: int) -> float:
    """CPU time (s, user + system) of thread `tid` of process `pid`."""
    fields = Path(f"/proc/{pid}/task/{tid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICK


def send(port: int, body: bytes, requests: int, concurrency: int) -> int:
    """`requests` POSTs over `concurrency` keep-alive connections (threads); returns the non-200 count."""
    bad = [0]

    def run(n: int) -> None:
        connection = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        for _ in range(n):
            connection.request("POST", PATH, body, {"content-type": "application/json"})
            response = connection.getresponse()
            response.read()
            bad[0] += response.status != 200  # a lost increment only under-counts errors: never a false pass
        connection.close()

    shares = [requests // concurrency + (i < requests % concurrency) for i in range(concurrency)]
    threads = [threading.Thread(target=run, args=(n,)) for n in shares]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return bad[0]


def in_process(calls: int = 400, rounds: int = 5) -> list[list[object]]:
    """Rows (way, median CPU ms per plan, ratio to the direct call) for document 000's plan with quality."""
    from app.api.compute import ComputePool
    from app.api.grasp_plans import plan
    from app.api.schemas import GraspPlanRequest
    from app.storage import HandCatalogue, Store

    store = Store(tempfile.mkdtemp(prefix="handbench-bench-"))
    hands, body = HandCatalogue(store), GraspPlanRequest.model_validate(document_000_body(True))

    def direct() -> float:
        t0 = time.process_time()
        for _ in range(calls):
            plan(hands, store, body)
        return (time.process_time() - t0) / calls

    def pooled(threads: int, in_flight: int) -> float:
        pool = ComputePool(threads, 30.0)

        async def go() -> float:
            async def lane(n: int) -> None:
                for _ in range(n):
                    await pool.run(plan, hands, store, body)

            t0 = time.process_time()
            await asyncio.gather(*(lane(calls // in_flight) for _ in range(in_flight)))
            return (time.process_time() - t0) / (calls // in_flight * in_flight)

        try:
            return asyncio.run(go())
        finally:
            pool.shutdown()

    ways = {"direct call": direct}
    for threads, in_flight in ((1, 1), (1, 16), (2, 16), (8, 16)):
        ways[f"pool {threads} thread(s), {in_flight} in flight"] = lambda t=threads, f=in_flight: pooled(t, f)
    switch = sys.getswitchinterval()
    sys.setswitchinterval(0.001)  # the server's (setting gil_switch_interval)
    try:
        direct()  # warm-up
        samples: dict[str, list[float]] = {name: [] for name in ways}
        for _ in range(rounds):  # interleaved: every way sees the same machine
            for name, way in ways.items():
                samples[name].append(way())
    finally:
        sys.setswitchinterval(switch)
    base = statistics.median(samples["direct call"])
    medians = {name: statistics.median(v) for name, v in samples.items()}
    return [[name, f"{m * 1e3:.3f}", f"{m / base:.2f}"] for name, m in medians.items()]


def asgi_stack(requests: int = 1000, rounds: int = 5) -> list[list[object]]:
    """Rows (what, median CPU ms per request) for POST /api/v1/grasp-plans driven straight into the ASGI app (no
    sockets, no HTTP parser, no lifespan), one request at a time on uvloop: the app's own stack (middlewares,
    routing, dependencies, validation, encoding) with a precomputed answer and no thread hop, then with the hop to a
    compute thread, then the real request."""
    import dataclasses

    import uvloop

    import app.api.grasp_plans as grasp_plans
    from app.api.compute import ComputePool
    from app.main import create_app
    from app.settings import Settings

    class InlinePool(ComputePool):
        async def run(self, fn, *args):  # noqa: ANN001, ANN202 - the same call, on the loop, without the hop
            return fn(*args)

    app = create_app(Settings(data_dir=Path(tempfile.mkdtemp(prefix="handbench-bench-")), freeze_heap=False))
    pooled = app.state.api
    body = json.dumps(document_000_body(True)).encode()
    real_plan = grasp_plans.plan
    answer = real_plan(pooled.hands, pooled.store, grasp_plans.GraspPlanRequest.model_validate_json(body))
    headers = [(b"host", b"127.0.0.1"), (b"content-type", b"application/json"), (b"content-length", b"%d" % len(body))]
    scope = {"type": "http", "asgi": {"version": "3.0"}, "http_version": "1.1", "method": "POST", "scheme": "http"}
    scope |= {"path": PATH, "raw_path": PATH.encode(), "query_string": b"", "root_path": "", "headers": headers}
    scope |= {"client": ("127.0.0.1", 50000), "server": ("127.0.0.1", 8000)}

    async def request() -> None:
        sent = []

        async def receive() -> dict:
            return {"type": "http.request", "body": body, "more_body": False}

        async def send(message: dict) -> None:
            sent.append(message)

        await app(dict(scope, state={}), receive, send)
        if sent[0]["status"] != 200:
            raise RuntimeError(f"the in-process request answered {sent[0]['status']}")

    async def cpu_per_request(n: int) -> float:
        t0 = time.process_time()
        for _ in range(n):
            await request()
        return (time.process_time() - t0) / n

    async def measure() -> list[list[object]]:
        inline = dataclasses.replace(pooled, plans=InlinePool(1, 30.0))  # the grasp plans' pool, inline
        ways = {
            "the ASGI stack (answer precomputed, no thread hop)": (inline, lambda *_: answer),
            "+ the hop to a compute thread and back": (pooled, lambda *_: answer),
            "+ the plan (the whole request)": (pooled, real_plan),
            "stack + plan, no hop": (inline, real_plan),
        }
        samples: dict[str, list[float]] = {what: [] for what in ways}
        for warm in (True, *[False] * rounds):  # interleaved: every way sees the same machine
            for what, (api, plan) in ways.items():
                app.state.api, grasp_plans.plan = api, plan
                if warm:
                    await cpu_per_request(requests // 5)
                else:
                    samples[what].append(await cpu_per_request(requests))
        plan_alone = samples.pop("stack + plan, no hop")
        rows = [[what, f"{statistics.median(v) * 1e3:.3f}"] for what, v in samples.items()]
        return [*rows, ["(the ASGI stack and the plan, no thread hop)", f"{statistics.median(plan_alone) * 1e3:.3f}"]]

    try:
        return uvloop.run(measure())
    finally:
        grasp_plans.plan = real_plan
        pooled.compute.shutdown()
        pooled.plans.shutdown()


def over_sockets(configs: dict[str, dict[str, str]], cycles: int, requests: int, concurrency: int) -> list[list]:
    """Rows (config, CPU ms/request, of it the loop thread, requests/s, ratio to the first) over `cycles`."""
    body = json.dumps(document_000_body(True)).encode()
    with_servers = [Server(1, env=env) for env in configs.values()]
    cpu: dict[str, list[float]] = {name: [] for name in configs}
    loop: dict[str, list[float]] = {name: [] for name in configs}
    rate: dict[str, list[float]] = {name: [] for name in configs}
    try:
        for server in with_servers:
            server.__enter__()
        for server in with_servers:
            send(server.port, body, 200, concurrency)  # warm-up
            server.settle()
        named = list(zip(configs, with_servers, strict=True))
        for cycle in range(cycles):
            for name, server in named if cycle % 2 == 0 else named[::-1]:
                pid = server.procs[0].pid
                c0, l0, t0 = server.cpu_seconds(), thread_cpu(pid, pid), time.perf_counter()
                bad = send(server.port, body, requests, concurrency)
                seconds = time.perf_counter() - t0
                if bad:
                    raise RuntimeError(f"{name}: {bad} answers were not 200")
                cpu[name].append((server.cpu_seconds() - c0) / requests)
                loop[name].append((thread_cpu(pid, pid) - l0) / requests)
                rate[name].append(requests / seconds)
    finally:
        for server in with_servers:
            server.__exit__()
    first = next(iter(configs))
    return [
        [
            name,
            f"{statistics.median(cpu[name]) * 1e3:.3f}",
            f"{min(cpu[name]) * 1e3:.2f}-{max(cpu[name]) * 1e3:.2f}",
            f"{statistics.median(loop[name]) * 1e3:.3f}",
            f"{statistics.median(rate[name]):.0f}",
            f"{statistics.median(a / b for a, b in zip(cpu[name], cpu[first], strict=True)):.2f}",
        ]
        for name in configs
    ]


def parse_config(text: str) -> tuple[str, dict[str, str]]:
    """'name=SETTING=value,SETTING=value' -> (name, {'HANDBENCH_SETTING': 'value', ...})."""
    name, _, rest = text.partition("=")
    env = {}
    for item in filter(None, rest.split(",")):
        key, sep, value = item.partition("=")
        if not sep:
            raise SystemExit(f"--config {text!r}: each setting is SETTING=value (e.g. threads2=PLAN_THREADS=2)")
        env[f"HANDBENCH_{key.upper()}"] = value
    return name, env


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", action="append", help=f"NAME=SETTING=value,... (default: {DEFAULT_CONFIGS})")
    parser.add_argument("--cycles", type=int, default=10, help="rounds per configuration (default 10)")
    parser.add_argument("--requests", type=int, default=800, help="requests per round (default 800)")
    parser.add_argument("--concurrency", type=int, default=16, help="open connections (default 16)")
    args = parser.parse_args(argv)
    configs = dict(parse_config(c) for c in args.config or DEFAULT_CONFIGS)
    print(f"load average {os.getloadavg()[0]:.1f} at the start; {os.cpu_count()} CPUs")
    print_table(
        ["document 000's plan with quality, in-process", "CPU ms per plan", "ratio to direct"],
        in_process(),
        title="\nThe compute-pool work alone, and through the pool (GIL switch interval 1 ms)",
    )
    print_table(
        ["POST /api/v1/grasp-plans into the ASGI app, one at a time", "CPU ms per request"],
        asgi_stack(),
        title="\nThe app's own per-request work (in-process, no sockets)",
    )
    print_table(
        ["config", "server CPU ms/request", "range", "of it the loop thread", "requests/s", "ratio to first"],
        over_sockets(configs, args.cycles, args.requests, args.concurrency),
        title=f"\nPOST {PATH} at concurrency {args.concurrency}, one worker each, {args.cycles} interleaved rounds "
        f"of {args.requests} (load average {os.getloadavg()[0]:.1f} at the end)",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
