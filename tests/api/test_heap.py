"""The server freezes its start-up heap (app.main.freeze_heap, issue 11's p99): after start-up and a plan, almost
every object the collector tracks is in the permanent generation, so a full collection scans only the rest.
Checked in a fresh interpreter (the test session itself runs with HANDBENCH_FREEZE_HEAP=0, tests/conftest.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PROBE = """
import gc, json, sys, tempfile
from fastapi.testclient import TestClient
from app.main import create_app
from app.settings import Settings
from tests.benchmarks.bench_load import document_000_body
with TestClient(create_app(Settings(data_dir=tempfile.mkdtemp(), freeze_heap=sys.argv[1] == "1"))) as c:
    assert c.post("/api/v1/grasp-plans", json=document_000_body(True)).status_code == 200
    gc.collect()
    print("HEAP", json.dumps({"frozen": gc.get_freeze_count(), "tracked": len(gc.get_objects())}), flush=True)
"""


def probe(freeze: bool) -> dict[str, int]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run(
        [sys.executable, "-c", PROBE, "1" if freeze else "0"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=180,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    [line] = [x for x in out.stdout.splitlines() if x.startswith("HEAP ")]
    return json.loads(line.removeprefix("HEAP "))


@pytest.mark.timeout(400)
def test_the_start_up_heap_is_frozen_and_a_full_collection_scans_only_what_came_after() -> None:
    frozen, unfrozen = probe(True), probe(False)
    assert unfrozen["frozen"] == 0 and unfrozen["tracked"] > 50_000, unfrozen  # what a full collection would scan
    assert frozen["frozen"] > 0.9 * unfrozen["tracked"], (frozen, unfrozen)
    assert frozen["tracked"] < 0.05 * unfrozen["tracked"], (frozen, unfrozen)
