"""Epsilon benchmark: inner-polytope expansion (ours) vs the full 6-D scipy ConvexHull of all wrenches.

Contacts on a 35 mm sphere, mu = 0.5, 8 cone edges per contact (16 in one row), torques scaled by
the sphere radius. Two layouts: 'spread' (Fibonacci sphere, jittered: a nearly round wrench space,
the worst case for the expansion, which must hull most wrenches) and 'opposed' (thumb-versus-fingers:
alternate contacts scattered around +x and -x, as a hand grasps). The baseline is skipped for a
size once one run takes more than 10 s.
Run: python -m tests.benchmarks.bench_quality
"""

from __future__ import annotations

import time

import numpy as np

from app.core import quality
from app.core.grasp import contact_from_normal
from tests.benchmarks.bench_gfo import spread
from tests.benchmarks.common import ms, print_table, ratio, time_call

BASELINE_CAP = 10.0  # s, one baseline run longer than this skips the baseline for that size


def grasp(m: int, seed: int, layout: str = "spread"):
    rng = np.random.default_rng(seed)
    if layout == "spread":
        d = spread(m) + rng.normal(size=(m, 3)) * 0.05
    else:
        d = np.array([[1.0 if i % 2 == 0 else -1.0, 0, 0] for i in range(m)]) + rng.normal(size=(m, 3)) * 0.45
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    return [contact_from_normal(0.035 * v, -v) for v in d]


def main() -> None:
    rows = []
    cases = [(lay, m, 8) for lay in ("spread", "opposed") for m in (3, 5, 10, 20)] + [("opposed", 10, 16)]
    for layout, m, n_edges in cases:
        contacts = grasp(m, m, layout)
        W, length = quality.primitive_wrenches(contacts, 0.5, np.zeros(3), n_edges=n_edges, length=0.035)
        eps = quality.epsilon_of_wrenches(W, length)
        ours = time_call(lambda W=W, length=length: quality.epsilon_of_wrenches(W, length), repeats=200, warmup=3,
                         budget=5.0)
        t0 = time.perf_counter()
        base_value = quality.epsilon_hull_baseline(W)
        first = time.perf_counter() - t0
        if first > BASELINE_CAP:
            base, note = None, f"skipped (> {BASELINE_CAP:.0f} s)"
        else:
            base = time_call(lambda W=W: quality.epsilon_hull_baseline(W), repeats=50, warmup=1, budget=10.0)
            note = f"{abs(eps.value - base_value) / max(base_value, 1e-300):.1e}"
        rows.append([layout, m, n_edges, len(W), eps.n_hull_points, f"{eps.value:.5f}", ms(ours.median), ms(ours.p99),
                     ms(base.median if base else None), ratio(base.median if base else None, ours.median), note])
    headers = ["layout", "contacts", "edges", "wrenches", "hulled", "epsilon", "ours med ms", "ours p99 ms",
               "hull med ms", "speed-up", "rel. diff"]
    print_table(headers, rows,
                title="Epsilon: inner-polytope expansion (ours) vs scipy ConvexHull of all primitive wrenches")


if __name__ == "__main__":
    main()
