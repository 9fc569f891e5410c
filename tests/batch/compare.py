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
    contact count, closure, the contacts' links, the plan's status) and the poses and joints to 1e-9 (m, rad).
    The quality numbers are not compared: a pad lying flat on a face touches it at a witness point anywhere on
    the overlap, and the one coal returns follows the last bits of its inputs, which differ between processes;
    the contact points, and the ε, forces and payload made from them, follow (quad4 on the 50 mm cube, pose and
    joints identical: up to 1.1 % in an ε). Each row's numbers are re-checked on their own instead
    (tests/batch/test_batch.py, with tests/synthesis/recheck.py)."""
    assert [(r["job"], r["rank"]) for r in got] == [(r["job"], r["rank"]) for r in want]
    for a, b in zip(got, want, strict=True):
        assert {k: a[k] for k in EXACT} == {k: b[k] for k in EXACT}
        for k in ("T_world_hand", "q"):
            _close(a[k], b[k], f"{a['job']} {k}", 0.0, 1e-9)
        plan_a, plan_b = json.loads(a["plan"]), json.loads(b["plan"])
        assert plan_a["status"] == plan_b["status"] and plan_a["hand_id"] == plan_b["hand_id"]
        assert [c["link"] for c in plan_a["contacts"]] == [c["link"] for c in plan_b["contacts"]]
