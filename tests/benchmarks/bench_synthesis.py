"""The grasp search (issue 15): closure-passing candidates per CPU-second on dhmn5 against the naive baseline, and
the time to a first grasp for every library hand on its own document object.

Run: python -m tests.benchmarks.bench_synthesis

Every time is CPU time of the searching thread (`time.thread_time`) unless it says wall: the machine is shared,
and CPU time is what one core spends, whatever the others do (it still rises a little under heavy load: shared
caches). Medians over `REPEATS` seeds.

- throughput: dhmn5 (20 DOF) on a 70 mm sphere, a 60 x 60 x 120 mm box, a Ø64 x 196 mm cylinder (dhmn5's own
  bottle: its document placement is the first candidate) and a 2,000-face convex mesh (the hull of 1,002 points
  on an ellipsoid), N candidates each, refinement off, under gravity -z: candidates checked per CPU-second,
  those passing penetration and force closure per CPU-second (target >= 100), the share of those also
  torque-feasible; beside it the naive baseline — the same sampler (same seed: the same candidates, backed off
  the same way) with the full pipeline on every candidate (`checks.naive_outcome`: plan_grasp with closing,
  diagnosis and quality) — and the ratio of the two rates;
- time to first: every library hand on its first document object, searched at its document friction, margin
  and gravity, cancelled once one grasp passes every check: CPU and wall seconds to that grasp, and the
  candidates it took (target <= 0.5 s). "sampler only": the same object 1 % larger in every size, which no
  document placement matches, so the first grasp comes from the sampler alone.
"""

from __future__ import annotations

import os
import statistics
import time

import numpy as np
import trimesh

from app.core.budget import Budget
from app.core.library import get_hand, list_hands
from app.core.objects import GraspObject, mesh_object, primitive
from app.core.presets import grasp_presets
from app.synthesis import Conditions, SearchProgress, SearchSettings, search_grasps
from app.synthesis.candidates import back_off, sample_candidates
from app.synthesis.checks import naive_outcome
from app.synthesis.preshapes import preshapes
from tests.benchmarks.common import print_table

N = 100  # candidates per throughput run
REPEATS = 3  # seeds per measurement (medians)
GRAVITY = (0.0, 0.0, -9.81)


def convex_mesh(faces: int = 2000, seed: int = 0) -> trimesh.Trimesh:
    """The convex hull of faces / 2 + 2 points on an ellipsoid (40 x 30 x 50 mm semi-axes): `faces` triangles."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(faces // 2 + 2, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    hull = trimesh.Trimesh(p * [0.04, 0.03, 0.05]).convex_hull
    assert len(hull.faces) == faces, len(hull.faces)
    return hull


def objects() -> dict[str, GraspObject]:
    return {
        "sphere Ø70 mm": primitive("sphere", (0.035,), mass=0.1),
        "box 60x60x120 mm": primitive("box", (0.06, 0.06, 0.12), mass=0.2),
        "cylinder Ø64x196 mm": primitive("cylinder", (0.032, 0.196), mass=0.2),
        "convex mesh, 2,000 faces": mesh_object(convex_mesh(), mass=0.1),
    }


def _naive(hand, obj, settings: SearchSettings) -> tuple[float, int, int]:
    """(CPU s, closure-passing, feasible) of the naive baseline on the search's own candidates."""
    t = time.thread_time()
    rng = np.random.default_rng(settings.seed)
    gen = sample_candidates(hand, obj, preshapes(hand), rng, np.asarray(settings.conditions.gravity, dtype=float))
    max_travel = 2.0 * obj.characteristic_length + 0.3  # the search's own
    closure = feasible = 0
    for _ in range(settings.max_candidates):
        candidate = next(gen)
        backed = back_off(hand, obj, candidate, max_travel)
        if backed is None:
            gen.tell(candidate, "clearance")
            continue
        outcome = naive_outcome(hand, obj, backed, settings.conditions)
        gen.tell(candidate, outcome.stage)  # the same verdicts as the search's: the same candidates
        closure += outcome.stage in ("forces", "passed")
        feasible += outcome.passed
    return time.thread_time() - t, closure, feasible


def throughput() -> None:
    hand = get_hand("dhmn5")
    rows = []
    for name, obj in objects().items():
        fast, naive, checked, share, counts = [], [], [], [], []
        for seed in range(REPEATS):
            settings = SearchSettings(
                max_candidates=N, time_limit=600.0, refine_steps=0, seed=seed, conditions=Conditions(gravity=GRAVITY)
            )
            t = time.thread_time()
            r = search_grasps(hand, obj, settings)
            cpu = time.thread_time() - t
            closure = r.stages["forces"] + r.stages["passed"]  # beyond the penetration and closure checks
            naive_cpu, naive_closure, naive_feasible = _naive(hand, obj, settings)
            assert (naive_closure, naive_feasible) == (closure, r.stages["passed"]), (name, seed)  # same verdicts
            fast.append(closure / cpu)
            naive.append(naive_closure / naive_cpu)
            checked.append(r.candidates_checked / cpu)
            share.append(r.stages["passed"] / max(closure, 1))
            counts.append(f"{closure}/{r.stages['passed']}")
        f, b = statistics.median(fast), statistics.median(naive)
        rows.append(
            [
                name,
                f"{statistics.median(checked):.0f}",
                f"{f:.0f}",
                f"{statistics.median(share):.0%}",
                f"{b:.0f}",
                f"{f / b:.2f}x",
                " ".join(counts),
            ]
        )
    print_table(
        [
            "dhmn5 on",
            "checked/CPU-s",
            "closure/CPU-s",
            "also feasible",
            "naive closure/CPU-s",
            "vs naive",
            f"closure/feasible of {N}, per seed",
        ],
        rows,
        title=f"search throughput, {N} candidates, refinement off, medians of {REPEATS} seeds "
        f"(target: >= 100 closure/CPU-s); load average {os.getloadavg()[0]:.1f}",
    )


def _first(hand, obj: GraspObject, conditions: Conditions, seed: int) -> tuple[float, float, int]:
    """(CPU s, wall s, candidates) to the first grasp passing every check (inf when none in 1,000)."""
    budget = Budget(30.0)
    seen: list[tuple[float, float]] = []
    c0, w0 = time.thread_time(), time.perf_counter()

    def stop(progress: SearchProgress) -> None:
        if progress.passed and not seen:
            seen.append((time.thread_time() - c0, time.perf_counter() - w0))
            budget.cancel()

    s = SearchSettings(max_candidates=1000, time_limit=30.0, seed=seed, conditions=conditions)
    r = search_grasps(hand, obj, s, progress=stop, budget=budget)
    cpu, wall = seen[0] if seen else (float("inf"), float("inf"))
    return cpu, wall, r.candidates_checked


def time_to_first() -> None:
    rows = []
    for entry in list_hands():
        hand = get_hand(entry.id)
        p = grasp_presets(hand)[0]
        obj = primitive(p.kind, p.size, mass=p.mass, mu=p.mu)
        larger = primitive(p.kind, tuple(1.01 * x for x in p.size), mass=p.mass, mu=p.mu)
        conditions = Conditions(mu=p.mu, gravity=p.gravity, margin=p.margin)
        cells = []
        for target in (obj, larger):
            runs = [_first(hand, target, conditions, seed) for seed in range(REPEATS)]
            cpu, wall = statistics.median(r[0] for r in runs), statistics.median(r[1] for r in runs)
            cells += [f"{cpu:.3f}", f"{wall:.3f}", "/".join(str(r[2]) for r in runs)]
        rows.append([entry.id, p.name, *cells])
    print_table(
        [
            "hand",
            "object",
            "CPU s",
            "wall s",
            "candidates",
            "sampler only: CPU s",
            "wall s",
            "candidates",
        ],
        rows,
        title=f"time to the first force-closure, torque-feasible grasp, medians of {REPEATS} seeds "
        f"(target: <= 0.5 s); load average {os.getloadavg()[0]:.1f}",
    )


def main() -> None:
    throughput()
    print()
    time_to_first()


if __name__ == "__main__":
    main()
