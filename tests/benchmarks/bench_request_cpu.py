"""Server CPU per grasp-plan request, configurations side by side: a measurement that a shared machine moves little.

    python -m tests.benchmarks.bench_request_cpu [--config NAME=SETTING=VALUE,...] [--cycles 10] [--requests 800]

Part 1, in this process (no HTTP): the CPU time of the server's compute-pool work for document 000's plan with
the quality step (`app.api.grasp_plans.plan`), called directly in a loop, then through a `ComputePool` of 1, 2
and 8 threads from an asyncio loop with 1 or 16 calls in flight (process CPU time over all calls: the hop to the
pool thread and back, and what threads contending for the GIL cost).

Part 2, over loopback sockets: one single-worker server per configuration (`uvicorn app.main:create_app`,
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
DEFAULT_CONFIGS = ("threads8=COMPUTE_THREADS=8", "threads2=COMPUTE_THREADS=2", "threads1=COMPUTE_THREADS=1")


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
            raise SystemExit(f"--config {text!r}: each setting is SETTING=value (e.g. threads2=COMPUTE_THREADS=2)")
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
        ["config", "server CPU ms/request", "range", "of it the loop thread", "requests/s", "ratio to first"],
        over_sockets(configs, args.cycles, args.requests, args.concurrency),
        title=f"\nPOST {PATH} at concurrency {args.concurrency}, one worker each, {args.cycles} interleaved rounds "
        f"of {args.requests} (load average {os.getloadavg()[0]:.1f} at the end)",
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
