"""The grasp search (issue 15): candidates per CPU-second on dhmn5, time to a first grasp per library hand, and
the cheap-first checks against a naive baseline (the same candidates, the whole pipeline on every one).

Run: python -m tests.benchmarks.bench_synthesis

- throughput: dhmn5 (20 DOF) on a 70 mm sphere, a 60 x 60 x 120 mm box, a Ø64 x 196 mm cylinder and a
  2,000-face convex mesh (the hull of 1,002 points on an ellipsoid), N candidates each (refinement off),
  one thread: candidates checked per CPU-second, those passing penetration and force closure per CPU-second
  (target >= 100), and those that are also torque-feasible;
- time to first: every library hand on its first document object, searched at its document friction and
  gravity; the search is cancelled once one grasp passes every check; median of three seeds (target <= 0.5 s);
- baseline: the first N candidates of the dhmn5 sphere run, each checked cheap-first (`checks.evaluate`) and
  by the full pipeline (`checks.naive_outcome`: plan_grasp with closing, diagnosis and quality), interleaved.
"""

from __future__ import annotations

import statistics
import time

import numpy as np
import trimesh

from app.core.budget import Budget
from app.core.library import get_hand, list_hands
from app.core.objects import mesh_object, primitive
from app.core.presets import grasp_presets
from app.synthesis import Conditions, SearchProgress, SearchSettings, search_grasps
from app.synthesis.candidates import back_off, sample_candidates
from app.synthesis.checks import evaluate, naive_outcome
from app.synthesis.preshapes import preshapes
from tests.benchmarks.common import print_table

N = 60  # candidates per throughput run
GRAVITY = (0.0, 0.0, -9.81)


def convex_mesh(faces: int = 2000, seed: int = 0) -> trimesh.Trimesh:
    """The convex hull of faces / 2 + 2 points on an ellipsoid (40 x 30 x 50 mm semi-axes): `faces` triangles."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(faces // 2 + 2, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    hull = trimesh.Trimesh(p * [0.04, 0.03, 0.05]).convex_hull
    assert len(hull.faces) == faces, len(hull.faces)
    return hull


def objects() -> dict[str, object]:
    return {
        "sphere Ø70 mm": primitive("sphere", (0.035,), mass=0.1),
        "box 60x60x120 mm": primitive("box", (0.06, 0.06, 0.12), mass=0.2),
        "cylinder Ø64x196 mm": primitive("cylinder", (0.032, 0.196), mass=0.2),
        "convex mesh, 2,000 faces": mesh_object(convex_mesh(), mass=0.1),
    }


def throughput() -> None:
    hand = get_hand("dhmn5")
    rows = []
    for name, obj in objects().items():
        settings = SearchSettings(
            max_candidates=N, time_limit=600.0, refine_steps=0, conditions=Conditions(gravity=GRAVITY)
        )
        c0, w0 = time.thread_time(), time.perf_counter()
        r = search_grasps(hand, obj, settings)
        cpu, wall = time.thread_time() - c0, time.perf_counter() - w0
        closure = r.stages["forces"] + r.stages["passed"]  # beyond the penetration and closure checks
        rows.append(
            [
                name,
                r.candidates_checked,
                f"{r.candidates_checked / cpu:.1f}",
                f"{closure / cpu:.1f}",
                f"{r.stages['passed'] / cpu:.1f}",
                f"{r.stages['passed'] / max(closure, 1):.0%}",
                " ".join(f"{k}={v}" for k, v in r.stages.items()),
                f"{wall:.2f}",
            ]
        )
    print_table(
        [
            "dhmn5 on",
            "candidates",
            "checked/CPU-s",
            "closure/CPU-s",
            "feasible/CPU-s",
            "feasible share",
            "stages",
            "wall s",
        ],
        rows,
        title=f"search throughput, {N} candidates each, refinement off (target: >= 100 closure/CPU-s)",
    )


def time_to_first() -> None:
    rows = []
    for entry in list_hands():
        hand = get_hand(entry.id)
        p = grasp_presets(hand)[0]
        obj = primitive(p.kind, p.size, mass=p.mass, mu=p.mu)
        times, checked = [], []
        for seed in (0, 1, 2):
            budget = Budget(5.0)

            def stop(progress: SearchProgress, budget: Budget = budget) -> None:
                if progress.passed:
                    budget.cancel()

            conditions = Conditions(mu=p.mu, gravity=p.gravity, margin=p.margin)
            s = SearchSettings(max_candidates=1000, time_limit=5.0, seed=seed, conditions=conditions)
            r = search_grasps(hand, obj, s, progress=stop, budget=budget)
            times.append(r.time_to_first if r.time_to_first is not None else float("inf"))
            checked.append(r.candidates_checked)
        rows.append([entry.id, p.name, *(f"{t:.3f}" for t in times), f"{statistics.median(times):.3f}", checked])
    print_table(
        ["hand", "object", "seed 0 s", "seed 1 s", "seed 2 s", "median s", "candidates"],
        rows,
        title="time to the first force-closure, torque-feasible grasp (target: <= 0.5 s)",
    )


def baseline() -> None:
    hand = get_hand("dhmn5")
    obj = primitive("sphere", (0.035,), mass=0.1)
    conditions = Conditions(gravity=GRAVITY)
    shapes = preshapes(hand)
    gen = sample_candidates(hand, obj, shapes, np.random.default_rng(0))
    backed = [b for b in (back_off(hand, obj, next(gen), 1.0) for _ in range(N)) if b is not None]
    cheap = naive = 0.0
    agree = 0
    for c in backed:
        t = time.thread_time()
        a = evaluate(hand, obj, c, conditions)
        cheap += time.thread_time() - t
        t = time.thread_time()
        b = naive_outcome(hand, obj, c, conditions)
        naive += time.thread_time() - t
        agree += a.passed == b.passed
    n = len(backed)
    print_table(
        ["dhmn5, sphere Ø70 mm", "candidates", "ms/candidate", "candidates/CPU-s", "same verdict"],
        [
            ["cheap first (checks.evaluate)", n, f"{cheap / n * 1e3:.1f}", f"{n / cheap:.1f}", f"{agree}/{n}"],
            ["naive: full pipeline on each", n, f"{naive / n * 1e3:.1f}", f"{n / naive:.1f}", ""],
            ["ratio", "", f"{naive / cheap:.2f}x", "", ""],
        ],
        title="cheap-first checks against the naive baseline (the same candidates, interleaved)",
    )


def main() -> None:
    throughput()
    print()
    time_to_first()
    print()
    baseline()


if __name__ == "__main__":
    main()
