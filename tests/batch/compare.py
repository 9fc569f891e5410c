"""Two batch outputs compared as the same grasps (not the same bits): see `assert_same_rows`."""

from __future__ import annotations

import json

import pytest

EXACT = ("job", "hand", "object", "seed", "rank", "fingers", "preshape", "candidate", "refined", "contacts")
EXACT += ("force_closure",)


def _close(a, b, where: str, rel: float = 1e-4, abs: float = 1e-6) -> None:
    """Numbers equal to `rel` relative (+ `abs`), recursively; everything else exactly."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), where
        for k in a:
            _close(a[k], b[k], f"{where}.{k}", rel, abs)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{where}[{i}]", rel, abs)
    elif isinstance(a, float) and not isinstance(b, bool):
        assert b == pytest.approx(a, rel=rel, abs=abs), (where, a, b)
    else:
        assert a == b, (where, a, b)


def assert_same_rows(got: list[dict], want: list[dict]) -> None:
    """The same grasps: every discrete column equal (job, rank, candidate, preshape, refinement steps, fingers,
    contact count, closure, the contacts' links, the plan's status), the poses and joints to 1e-9 (m, rad), the
    quality numbers to 1 %. Not bit for bit: coal's and Eigen's vectorised sums differ in the last
    bits from one process to another (~1e-12 m in the poses), and a pad flat on a face has a witness point
    anywhere on the overlap, so the contact points, and the ε and forces made from them, follow that noise
    (tri8 on the cube: 3.7e-4 relative seen in an ε, 2.2e-3 in a payload, 2e-5 in a force)."""
    assert [(r["job"], r["rank"]) for r in got] == [(r["job"], r["rank"]) for r in want]
    for a, b in zip(got, want, strict=True):
        assert {k: a[k] for k in EXACT} == {k: b[k] for k in EXACT}
        for k in ("T_world_hand", "q"):
            _close(a[k], b[k], f"{a['job']} {k}", 0.0, 1e-9)
        for k in ("metric", "epsilon", "payload", "torque_margin", "total_normal_force"):
            _close(a[k], b[k], f"{a['job']} {k}", 1e-2, 1e-6)
        plan_a, plan_b = json.loads(a["plan"]), json.loads(b["plan"])
        assert plan_a["status"] == plan_b["status"] and plan_a["hand_id"] == plan_b["hand_id"]
        assert [c["link"] for c in plan_a["contacts"]] == [c["link"] for c in plan_b["contacts"]]
