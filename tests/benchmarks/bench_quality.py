"""Epsilon benchmark: inner-polytope expansion (ours, app/core/quality/_epa.c) vs the full 6-D scipy hull.

Synthetic rows: contacts on a 35 mm sphere, mu = 0.5, 8 cone edges per contact (16 in one row), torques
scaled by the sphere radius. Two layouts: 'spread' (Fibonacci sphere, jittered: a nearly round wrench
space) and 'opposed' (thumb-versus-fingers: alternate contacts scattered around +x and -x, as a hand
grasps). Hand rows: each library hand's document presets (hand.toml `[[grasp_presets]]`, read by
app.core.presets), closed from their open pose by `plan_grasp(..., close=True, quality=False)`, then
epsilon of the closed grasp's primitive wrenches (8 edges, the object's mu, torques over the object's
characteristic length), exactly as plan_grasp computes it.

Columns: 'hulled' is how many wrenches the inner polytope held when ours stopped; 'rel. diff' is
|ours - baseline| / baseline. The baseline (ConvexHull(W), qhull's default options, merged facets; also
what ours falls back to if its floating point ever breaks) is skipped for a size once one run takes
more than 10 s.

The 'spread' rows are the hard case for any exact method: a nearly round wrench space needs most
wrenches as vertices of the certifying inner polytope (at 10 spread contacts ~70 of 80, and ~14,000
facets built on the way), so ours is ~10x there, against ~50-500x on opposed layouts and most hand grasps.
Run: flock /tmp/bench.lock python -m tests.benchmarks.bench_quality
"""

from __future__ import annotations

import time

import numpy as np

from app.core import quality
from app.core.grasp import contact_from_normal
from app.core.library import get_hand, list_library_hands
from app.core.plan import GraspRequest, plan_grasp
from app.core.presets import grasp_presets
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


def synthetic_cases():
    """(label, contacts, edges, wrenches W, length) of the spread and opposed layouts."""
    cases = [(lay, m, 8) for lay in ("spread", "opposed") for m in (3, 5, 10, 20)] + [("opposed", 10, 16)]
    for layout, m, n_edges in cases:
        W, length = quality.primitive_wrenches(grasp(m, m, layout), 0.5, np.zeros(3), n_edges=n_edges, length=0.035)
        yield layout, m, n_edges, W, length


def hand_cases():
    """(label, contacts, edges, wrenches W, length) of each library hand's presets, closed by plan_grasp."""
    for entry in list_library_hands():
        hand = get_hand(entry.id)
        for preset in grasp_presets(hand):
            obj = preset.grasp_object()
            plan = plan_grasp(
                GraspRequest(
                    hand=hand,
                    q=preset.q_open(hand),
                    close=True,
                    obj=obj,
                    margin=preset.margin,
                    gravity=np.asarray(preset.gravity, dtype=float),
                    quality=False,
                )
            )
            if not plan.contacts:
                continue
            W, length = quality.primitive_wrenches(
                list(plan.contacts), obj.mu, plan.p_world_ref, length=obj.characteristic_length
            )
            yield f"{entry.id}/{preset.name}", len(plan.contacts), 8, W, length


def row(label, m, n_edges, W, length):
    eps = quality.epsilon_of_wrenches(W, length)
    ours = time_call(lambda: quality.epsilon_of_wrenches(W, length), repeats=200, warmup=3, budget=5.0)
    t0 = time.perf_counter()
    base_value = quality.epsilon_hull_baseline(W)
    if time.perf_counter() - t0 > BASELINE_CAP:
        base, note = None, f"skipped (> {BASELINE_CAP:.0f} s)"
    else:
        base = time_call(lambda: quality.epsilon_hull_baseline(W), repeats=50, warmup=1, budget=10.0)
        note = f"{abs(eps.value - base_value) / max(base_value, 1e-300):.1e}"
    base_med = base.median if base else None
    return [
        label,
        m,
        n_edges,
        len(W),
        eps.n_hull_points,
        f"{eps.value:.5f}",
        ms(ours.median),
        ms(ours.p99),
        ms(base_med),
        ratio(base_med, ours.median),
        note,
    ]


def main() -> None:
    rows = [row(*case) for case in synthetic_cases()] + [row(*case) for case in hand_cases()]
    headers = [
        "case",
        "contacts",
        "edges",
        "wrenches",
        "hulled",
        "epsilon",
        "ours med ms",
        "ours p99 ms",
        "hull med ms",
        "speed-up",
        "rel. diff",
    ]
    print_table(headers, rows, title="Epsilon: inner-polytope expansion (ours) vs scipy ConvexHull of all wrenches")


if __name__ == "__main__":
    main()
