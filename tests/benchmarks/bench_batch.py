"""Batch throughput (issue 15): 200 jobs (the library hands × 10 preset objects × 4 seeds, 8 candidates each, so
that the work is fixed by the candidate budget, not the clock) on 1 and 2 local worker processes and on a local
Ray instance; each configuration run `REPEATS` times, interleaved, medians reported.

    python -m tests.benchmarks.bench_batch            # or: python -m tests.benchmarks batch

Wall time is the whole `run_batch` call: spec check (every hand and object loaded once), the pool or Ray start,
the jobs, the writes. "first job" is the time from the call to the first finished job (the start-up), "CPUs used"
the jobs' CPU time (their done lines) over the wall time after the first job: the cores the workers got (at
most the worker count; below it when other processes take the CPUs), "CPU ms/job" the median job's CPU time. The
rows of every run are compared with the first one's: the same seeds must give the same grasps on every engine
(`tests/batch/compare.py`: the same grasps, not the same bits).
The machine's load average is printed beside: on a shared box other processes take CPU from the workers, and
the 2-worker wall-time ratio is then below what two free cores give. So the speed-up is also measured by CPU
accounting, which the load does not change: every done line names its worker process and its CPU seconds;
"busiest worker CPU s" is the most CPU time one worker spent in jobs, and "CPU speed-up" the 1-worker run's job
CPU time over it — the wall-time ratio two free cores would give when the parent keeps up (its own CPU time,
"parent CPU s", is printed beside) and the workers never wait for work ("in jobs": the share of the run's wall
time the least busy worker spent inside a job).
"""

from __future__ import annotations

import os
import resource
import shutil
import statistics
import tempfile
import time
from collections import defaultdict
from pathlib import Path

from app.batch import BatchProgress, read_done, read_results, run_batch
from app.core.library import list_library_hands
from app.core.objects import presets
from tests.batch.compare import assert_same_rows
from tests.benchmarks.common import print_table

REPEATS = 3
SEEDS = (0, 1, 2, 3)
OBJECTS = 10  # the first presets
CONFIGS = (("local", 1), ("local", 2), ("ray", 2))


def spec(output: Path) -> dict:
    hands = [e.id for e in list_library_hands()]
    return {
        "output": str(output),
        "hands": hands,
        "objects": list(presets()[:OBJECTS]),
        "seeds": list(SEEDS),
        "search": {"max_candidates": 8, "refine_steps": 2, "time_limit": 300.0},
    }


def _cpu_self() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def main(repeats: int = REPEATS) -> int:
    try:
        import ray  # noqa: F401
    except ImportError:
        configs = CONFIGS[:2]
        print('ray is not installed (pip install "handbench[ray]"): the Ray row is left out')
    else:
        configs = CONFIGS
    folder = Path(tempfile.mkdtemp(prefix="bench-batch-"))
    walls: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    firsts: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    parallel: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    cpus: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    busiest: dict[tuple[str, int], list[float]] = {c: [] for c in configs}  # s, the busiest worker's job CPU
    job_cpu: dict[tuple[str, int], list[float]] = {c: [] for c in configs}  # s, all jobs' CPU
    parents: dict[tuple[str, int], list[float]] = {c: [] for c in configs}  # s, the batch process's own CPU
    in_jobs_share: dict[tuple[str, int], list[float]] = {c: [] for c in configs}
    reference = None
    same = True
    jobs = grasps = 0
    try:
        for i in range(repeats):
            for engine, workers in configs:
                out = folder / f"{engine}-{workers}-{i}.parquet"
                load = os.getloadavg()[0]
                first: list[float] = []

                def seen(p: BatchProgress, first: list[float] = first) -> None:
                    if p.done and not first:
                        first.append(p.elapsed)

                t0, c0 = time.perf_counter(), _cpu_self()
                summary = run_batch(spec(out), engine=engine, workers=workers, progress=seen)
                wall, parent = time.perf_counter() - t0, _cpu_self() - c0
                done = read_done(out).values()
                in_jobs = sum(r["cpu"] for r in done)
                per_worker: dict[int, float] = defaultdict(float)
                busy: dict[int, float] = defaultdict(float)
                for r in done:
                    per_worker[r["worker"]] += r["cpu"]
                    busy[r["worker"]] += r["elapsed"]
                busiest[(engine, workers)].append(max(per_worker.values()))
                job_cpu[(engine, workers)].append(in_jobs)
                parents[(engine, workers)].append(parent)
                in_jobs_share[(engine, workers)].append(min(busy.values()) / wall)
                cpus[(engine, workers)].append(statistics.median(r["cpu"] for r in done))
                walls[(engine, workers)].append(wall)
                firsts[(engine, workers)].append(first[0])
                parallel[(engine, workers)].append(in_jobs / (wall - first[0]))
                print(
                    f"  {engine} x{workers} run {i + 1}: {wall:.1f} s, first job {first[0]:.1f} s, "
                    f"CPUs used {parallel[(engine, workers)][-1]:.2f}, job CPU {in_jobs:.1f} s, per worker "
                    f"{', '.join(f'{v:.1f}' for v in per_worker.values())} s, parent {parent:.1f} s "
                    f"(load average {load:.1f})",
                    flush=True,
                )
                assert summary.status == "done", summary
                jobs, grasps = summary.total, summary.grasps
                rows, _ = read_results(out)
                reference = reference or rows
                try:
                    assert_same_rows(rows, reference)
                except AssertionError as exc:
                    print(f"  not the same grasps as the first run: {exc}")
                    same = False
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    base = statistics.median(walls[("local", 1)])
    serial = statistics.median(job_cpu[("local", 1)])
    table = []
    for (engine, workers), samples in walls.items():
        wall = statistics.median(samples)
        name = f"{engine}, {workers} worker{'s' if workers > 1 else ''}"
        first, par = statistics.median(firsts[(engine, workers)]), statistics.median(parallel[(engine, workers)])
        cpu = statistics.median(cpus[(engine, workers)]) * 1e3
        cells = [f"{wall:.1f}", f"{first:.1f}", f"{par:.2f}", f"{cpu:.0f}", f"{jobs / wall:.2f}", f"{base / wall:.2f}x"]
        top = statistics.median(busiest[(engine, workers)])
        share = statistics.median(in_jobs_share[(engine, workers)])
        cells += [f"{top:.1f}", f"{serial / top:.2f}x", f"{statistics.median(parents[(engine, workers)]):.1f}"]
        table.append([name, *cells, f"{share:.0%}"])
    title = (
        f"{jobs} jobs ({len(spec(folder)['hands'])} library hands x {OBJECTS} presets x {len(SEEDS)} seeds, "
        f"8 candidates each), {grasps} grasps; medians of {repeats}; {os.cpu_count()} CPUs, load average now "
        f"{os.getloadavg()[0]:.1f}"
    )
    headers = ["engine", "wall s", "first job s", "CPUs used", "CPU ms/job", "jobs/s", "vs 1 worker"]
    headers += ["busiest worker CPU s", "CPU speed-up", "parent CPU s", "in jobs"]
    print_table(headers, table, title=title)
    print(f"the same grasps on every run and engine (tests/batch/compare.py): {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
