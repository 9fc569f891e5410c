"""Document 003's NSGA-II run, population 200 × 200 generations (pymoo), on one core: target ≤ 10 s.

CPU time of this process (`time.process_time`, immune to other processes on a shared box) and wall time;
the objective evaluation alone (vectorised over the population) next to pymoo's own share.

Run: python -m tests.benchmarks.bench_design [runs]   (default 3 seeds)
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from app.design.evaluation import DesignCase, evaluate
from app.design.nsga import Settings, optimise
from tests.benchmarks.common import print_table, time_call

TARGET = 10.0  # s, issue 16


def main(runs: int = 3) -> int:
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core (numpy's small arrays do not thread anyway)
    case = DesignCase()
    x = np.random.default_rng(0).uniform(case.lower, case.upper, (200, 6))
    one = time_call(lambda: evaluate(x, case), repeats=50, warmup=3, clock=time.process_time)
    rows, worst = [], 0.0
    for seed in range(1, runs + 1):
        c0, w0 = time.process_time(), time.perf_counter()
        result = optimise(Settings(population=200, generations=200, seed=seed), case)
        cpu, wall = time.process_time() - c0, time.perf_counter() - w0
        worst = max(worst, cpu)
        best = (result.pareto or result.nearest)[0]
        rows.append(
            [
                f"seed {seed}",
                f"{cpu:.2f}",
                f"{wall:.2f}",
                result.evaluations,
                len(result.pareto),
                f"{best.violation:.3f}",
            ]
        )
    print_table(
        ["run", "CPU s", "wall s", "evaluations", "front size", "least violation"],
        rows,
        title=f"003's NSGA-II 200 x 200 (objective evaluation of 200 designs: {one.median * 1e3:.2f} ms CPU, "
        f"x 201 = {one.median * 201:.2f} s of each run)",
    )
    print(f"worst CPU time {worst:.2f} s vs target {TARGET:.0f} s: {'OK' if worst <= TARGET else 'OVER'}")
    return 0 if worst <= TARGET else 1


if __name__ == "__main__":
    sys.exit(main(*(int(a) for a in sys.argv[1:])))
