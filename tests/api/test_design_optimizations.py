"""`/api/v1/design-optimizations` over real HTTP (uvicorn on loopback): document 003's NSGA-II
(`003_c04659a870a4ef1f.txt`) as a job — the result equals `app.design` run in-process with the same seed,
progress per generation, cancel, the size caps, and the hand list answered while a run computes.

Small runs (≤ 24 × 8) keep it fast; the 200 × 200 run only starts to be cancelled.
"""

from __future__ import annotations

import csv
import io
import time

import httpx
import numpy as np
import pytest

from app.core.linkage import document003 as doc
from app.core.linkage import statics
from app.design.evaluation import DesignCase
from app.design.export import result_json
from app.design.nsga import Settings as NsgaSettings
from app.design.nsga import optimise
from app.main import create_app
from app.settings import Settings
from tests.api.conftest import API
from tests.api.test_live_server import serve_in_thread

PATH = f"{API}/design-optimizations"


@pytest.fixture(scope="module")
def url(tmp_path_factory):
    yield from serve_in_thread(create_app(Settings(data_dir=tmp_path_factory.mktemp("design"))))


@pytest.fixture(scope="module")
def http(url):
    with httpx.Client(base_url=url, timeout=60) as client:
        yield client


def wait(http, run_id: str, timeout: float = 120.0) -> dict:
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        r = http.get(f"{PATH}/{run_id}")
        assert r.status_code == 200
        state = r.json()
        seen.append((state["progress"], state["generation"] or 0))
        if state["status"] in ("done", "failed"):
            assert seen == sorted(seen)  # progress and generations only grow
            return state
        time.sleep(0.05)
    raise AssertionError(f"design optimization {run_id} did not finish in {timeout} s")


def run(http, body: dict) -> dict:
    r = http.post(PATH, json=body)
    assert r.status_code == 202, r.text
    assert set(r.json()) == {"id", "status"}
    state = wait(http, r.json()["id"])
    assert state["status"] == "done", state["error"]
    assert state["progress"] == 1.0 and state["generation"] == body["generations"]
    return state


def test_relaxed_front_equals_the_in_process_run(http):
    body = {"population": 24, "generations": 8, "seed": 3, "transmission_deg": [5, 175]}
    result = run(http, body)["result"]
    case = DesignCase(transmission=(float(np.radians(5)), float(np.radians(175))))
    here = result_json(optimise(NsgaSettings(24, 8, seed=3), case))
    for key in ("pareto", "nearest", "document", "evaluations", "feasible", "bounds", "settings"):
        assert result[key] == here[key], key
    assert result["hand_id"] == "linkage3" and result["feasible"] and len(result["pareto"]) >= 2
    assert result["feasibility"].startswith(f"{len(result['pareto'])} feasible non-dominated designs")
    front = np.array([[p["objectives"][k] for k in result["objectives_minimised"]] for p in result["pareto"]])
    for a in front:  # non-dominated, independently of pymoo's sorting
        assert not np.any(np.all(front <= a, axis=1) & np.any(front < a, axis=1))
    for p in result["pareto"]:  # each design's forces re-derived from the core's scalar path
        x = np.array([p["variables"][n] for n in doc.VARIABLES])
        f = statics.phalanx_forces(doc.finger_003(x, springs=False), case.theta, case.contacts, case.motor_torque)
        assert np.allclose(f, p["forces_N"], atol=1e-9)
        assert p["objectives"]["F1_neg_total_force_N"] == pytest.approx(-f.sum(), abs=1e-9)
        assert p["feasible"] and all(g <= 0 for g in p["constraints"].values())


def test_document_constraints_infeasible_said_with_the_nearest_designs_and_csv(http):
    state = run(http, {"population": 20, "generations": 4, "seed": 1})
    result = state["result"]
    assert not result["feasible"] and result["pareto"] == []
    assert 1 <= len(result["nearest"]) <= 10
    assert "003's constraint set is infeasible under this model" in result["feasibility"]
    violations = [p["violation"] for p in result["nearest"]]
    assert violations == sorted(violations) and violations[0] > 0
    # 003's averaged design, evaluated the same way: its forces from the core's scalar path
    document = result["document"]
    assert [document["variables"][n] for n in doc.VARIABLES] == pytest.approx(doc.AVERAGE.tolist(), abs=1e-15)
    f = statics.phalanx_forces(doc.finger_003(doc.AVERAGE, springs=False), doc.ANALYSIS_THETA, doc.CONTACTS, 1.0)
    assert document["forces_N"] == pytest.approx(f.tolist(), abs=1e-9) and not document["feasible"]

    r = http.get(f"{PATH}/{state['id']}/pareto.csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    table = list(csv.DictReader(io.StringIO(r.text)))
    assert [row["set"] for row in table] == ["nearest"] * len(result["nearest"]) + ["document"]
    for row, p in zip(table, result["nearest"], strict=False):
        assert float(row["a1"]) == p["variables"]["a1"] and float(row["violation"]) == p["violation"]


def test_one_objective_run_minimises_it(http):
    body = {"population": 20, "generations": 6, "seed": 4, "transmission_deg": [5, 175]}
    result = run(http, {**body, "objectives": ["F2_force_spread_N2"]})["result"]
    assert result["objectives_minimised"] == ["F2_force_spread_N2"]
    spreads = [p["objectives"]["F2_force_spread_N2"] for p in result["pareto"]]
    assert len(result["pareto"]) >= 1 and max(spreads) == pytest.approx(min(spreads), abs=1e-12)  # one minimum


def test_cancel_stops_a_long_run_and_hands_are_answered_meanwhile(http):
    r = http.post(PATH, json={"population": 200, "generations": 200, "seed": 5})
    assert r.status_code == 202
    run_id = r.json()["id"]
    deadline = time.monotonic() + 60
    while (state := http.get(f"{PATH}/{run_id}").json())["generation"] in (None, 0):
        assert time.monotonic() < deadline and state["status"] in ("queued", "running")
        time.sleep(0.05)
    t0 = time.monotonic()
    hands = http.get(f"{API}/hands")
    assert hands.status_code == 200 and "linkage3" in [h["id"] for h in hands.json()["hands"]]
    assert time.monotonic() - t0 < 10.0
    assert http.get(f"{PATH}/{run_id}").json()["status"] == "running"  # the list came while the run computed
    assert http.get(f"{PATH}/{run_id}/pareto.csv").status_code == 409
    assert http.delete(f"{PATH}/{run_id}").status_code == 204
    gone = http.get(f"{PATH}/{run_id}")
    assert gone.status_code == 404 and gone.json()["error"]["code"] == "design_optimization_not_found"
    # the registry has one thread: a small run finishing soon proves the cancelled one stopped
    t0 = time.monotonic()
    run(http, {"population": 10, "generations": 2, "seed": 1})
    assert time.monotonic() - t0 < 30.0


@pytest.mark.parametrize(
    ("body", "field", "words"),
    [
        ({"population": 1000, "generations": 100}, "population", "over the cap of 80000"),
        ({"population": 1001}, "population", "less than or equal to 1000"),
        ({"hand_id": "quad4"}, "hand_id", "hands with linkage fingers: linkage3"),
        ({"bounds": {"a1": [0.04, 0.03]}}, "bounds.a1", "must increase"),
        ({"bounds": {"d9": [0.01, 0.02]}}, "bounds.d9.[key]", "a1"),
        ({"transmission_deg": [130, 40]}, "transmission_deg", "must increase"),
        ({"objectives": ["F1_neg_total_force_N", "F1_neg_total_force_N"]}, "objectives", "distinct"),
        ({"objectives": ["speed"]}, "objectives.0", "F1_neg_total_force_N"),
    ],
)
def test_bad_requests_are_422_naming_the_field(http, body, field, words):
    r = http.post(PATH, json=body)
    assert r.status_code == 422, r.text
    error = r.json()["error"]
    assert error["field"] == field and words in error["message"]


def test_unknown_hand_and_run_are_404(http):
    r = http.post(PATH, json={"hand_id": "nope"})
    assert r.status_code == 404 and "linkage3" in r.json()["error"]["message"]
    for path in (f"{PATH}/design-0-0", f"{PATH}/design-0-0/pareto.csv"):
        assert http.get(path).status_code == 404
    assert http.delete(f"{PATH}/design-0-0").status_code == 404


def test_the_readme_example_runs(url):
    """The README's design-optimisation snippet, against this server: it prints what the README says."""
    import contextlib
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    after = text[text.index("A relaxed design optimisation through the API") :]
    code = re.search(r"```python\n(.*?)```", after, re.S).group(1)
    stated = re.search(r"```text\n(.*?)```", after, re.S).group(1).splitlines()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code.replace("http://127.0.0.1:8000", url), "README design example", "exec"), {})
    assert out.getvalue().splitlines() == stated
