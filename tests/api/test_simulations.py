"""`/api/v1/simulations` over real HTTP (uvicorn on loopback): 202 + polling, results, CSV, cancel, errors."""

from __future__ import annotations

import csv
import io
import time

import httpx
import pytest

from app.main import create_app
from app.settings import Settings
from tests.api.conftest import API
from tests.api.test_live_server import serve_in_thread


@pytest.fixture(scope="module")
def url(tmp_path_factory):
    yield from serve_in_thread(create_app(Settings(data_dir=tmp_path_factory.mktemp("sim"))))


@pytest.fixture(scope="module")
def http(url):
    with httpx.Client(base_url=url, timeout=60) as client:
        yield client


def preset_body(http, hand_id: str, name: str) -> dict:
    """A document preset's POST /grasp-plans body (GET /hands/{id}), `close` left out."""
    r = http.get(f"{API}/hands/{hand_id}")
    assert r.status_code == 200
    body = next(p for p in r.json()["grasp_presets"] if p["name"] == name)["plan"]
    body.pop("close")
    return body


def wait(http, sim_id: str, timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    seen = []
    while time.monotonic() < deadline:
        r = http.get(f"{API}/simulations/{sim_id}")
        assert r.status_code == 200
        state = r.json()
        seen.append(state["progress"])
        if state["status"] in ("done", "failed"):
            assert seen == sorted(seen)
            return state
        time.sleep(0.05)
    raise AssertionError(f"simulation {sim_id} did not finish in {timeout} s")


def test_quad4_preset_closes_and_holds(http):
    body = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 6.0}
    r = http.post(f"{API}/simulations", json=body)
    assert r.status_code == 202
    created = r.json()
    assert created["status"] in ("queued", "running", "done") and created["id"]
    state = wait(http, created["id"])
    assert state["status"] == "done" and state["progress"] == 1.0 and state["error"] is None
    result = state["result"]
    assert result["drive"] == "document 001's STEP torques"
    s = result["summary"]
    assert s["held"] and s["max_penetration"] < 1e-3 and s["coupling_residual"] < 0.005
    touched = [t["link"] for t in result["events"]["first_touch"]]
    assert touched[0] == "palm" and "index_distal" in touched
    assert result["static_plan"] is not None and "indeterminate" in result["static_plan"]["caveat"]
    series = result["series"]
    assert len(series["t"]) == 600 and series["t"][1] == pytest.approx(0.01)
    assert len(series["q"][0]) == len(series["joint_names"]) == 9
    # the last sample's contacts carry the 3 kg weight along +x (gravity -x): an invariant, not a stored number
    fx = sum(c["normal_force"] * c["normal"][0] for c in result["contacts"])
    assert fx == pytest.approx(3.0 * 9.81, rel=0.05)

    r = http.get(f"{API}/simulations/{created['id']}/series.csv")
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    table = list(csv.reader(io.StringIO(r.text)))
    header, data = table[0], table[1:]
    assert header[0] == "t" and "q:thumb_mcp" in header and "fn:palm" in header
    assert len(data) == 600
    k = header.index("fn:palm")
    assert float(data[-1][k]) == pytest.approx(series["link_normal_force"][-1][series["links"].index("palm")], rel=1e-6)


def test_tri9_sequence_touches_proximal_first(http):
    body = {**preset_body(http, "tri9", "cylinder_envelope"), "duration": 1.2}
    state = wait(http, http.post(f"{API}/simulations", json=body).json()["id"])
    assert state["status"] == "done"
    t = {f["link"]: f["t"] for f in state["result"]["events"]["first_touch"]}
    assert t["index_proximal"] < t["index_medial"] < t["index_distal"]


def test_explicit_drives(http):
    base = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 0.3}
    torques = {"kind": "torques", "torques": {"index_mcp": 10.0, "thumb_mcp": {"step": [0, 0.1, 0.2, 0.5]}}}
    state = wait(http, http.post(f"{API}/simulations", json={**base, "drive": torques}).json()["id"])
    series = state["result"]["series"]
    i = series["joint_names"].index("index_mcp")
    assert max(abs(row[i]) for row in series["tau"]) == pytest.approx(0.3)  # clipped to index_mcp's limit
    table = {"kind": "table", "mode": "servo", "joints": ["index_mcp"], "t": [0.0, 0.3], "values": [[0.0], [0.6]]}
    state = wait(http, http.post(f"{API}/simulations", json={**base, "drive": table}).json()["id"])
    assert state["status"] == "done"
    plan = {"kind": "plan"}
    r = http.post(f"{API}/simulations", json={**base, "close": True, "drive": plan})
    assert r.status_code == 202
    assert wait(http, r.json()["id"])["status"] == "done"


def test_errors_are_uniform_and_bounded(http):
    base = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 1.0}
    cases = [
        ({**base, "duration": 31.0}, "duration"),
        ({**base, "duration": 30.0, "dt": 0.0004}, "duration"),
        ({**base, "q": {"nope": 0.1}}, "q"),
        ({**base, "drive": {"kind": "torques", "torques": {"index_dip": 0.1}}}, "drive"),
        ({**base, "drive": {"kind": "servo", "targets": {"index_mcp": {"step": [1, 0, 1, 0]}}}}, "drive"),
        ({**base, "drive": {"kind": "warp"}}, "drive"),
    ]
    for body, field in cases:
        r = http.post(f"{API}/simulations", json=body)
        assert r.status_code == 422, (body, r.text)
        error = r.json()["error"]
        assert error["code"] and error["message"] and field in (error["field"] or ""), error
    r = http.post(f"{API}/simulations", json={**base, "hand_id": "nohand"})
    assert r.status_code == 404 and r.json()["error"]["code"]
    r = http.get(f"{API}/simulations/sim-0-none")
    assert r.status_code == 404 and r.json()["error"]["code"] == "simulation_not_found"


def test_a_diverging_run_fails_with_a_reason_and_the_server_keeps_working(http):
    base = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 0.5, "external_wrench": [1e6, 0, 0, 0, 0, 0]}
    state = wait(http, http.post(f"{API}/simulations", json=base).json()["id"])
    assert state["status"] == "failed" and state["result"] is None
    assert state["error"]["code"] == "diverged" and "timestep" in state["error"]["message"]
    assert http.get(f"{API}/health").status_code == 200


def test_delete_cancels_and_the_event_loop_stays_free(http):
    body = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 30.0, "dt": 0.0005}
    sim_id = http.post(f"{API}/simulations", json=body).json()["id"]
    t0 = time.perf_counter()
    assert http.get(f"{API}/hands").status_code == 200  # answered while the run goes on
    assert time.perf_counter() - t0 < 2.0
    assert http.get(f"{API}/simulations/{sim_id}").json()["status"] in ("queued", "running")
    r = http.delete(f"{API}/simulations/{sim_id}")
    assert r.status_code == 204
    assert http.get(f"{API}/simulations/{sim_id}").status_code == 404
    # the registry's thread is free again: a short run finishes
    quick = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 0.1}
    assert wait(http, http.post(f"{API}/simulations", json=quick).json()["id"], timeout=20)["status"] == "done"


def test_openapi_documents_the_resource(http):
    paths = http.get("/openapi.json").json()["paths"]
    assert {"post"} <= set(paths[f"{API}/simulations"])
    assert {"get", "delete"} <= set(paths[f"{API}/simulations/{{sim_id}}"])
    assert f"{API}/simulations/{{sim_id}}/series.csv" in paths


def test_the_readme_example_runs(url):
    """The README's simulation snippet, against this server: it prints what the README says."""
    import contextlib
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    after = text[text.index("Simulating a document's grasp through the API") :]
    code = re.search(r"```python\n(.*?)```", after, re.S).group(1)
    stated = re.search(r"```text\n(.*?)```", after, re.S).group(1).splitlines()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code.replace("http://127.0.0.1:8000", url), "README simulation example", "exec"), {})
    assert out.getvalue().splitlines() == stated


def test_physics_settings_change_the_run(http):
    """Softer contacts (a 20 ms time constant, MuJoCo's default) let the 3 kg cylinder sink deeper into the palm."""
    base = {**preset_body(http, "quad4", "cylinder3kg"), "duration": 0.5, "drive": {"kind": "servo"}}
    stiff = wait(http, http.post(f"{API}/simulations", json=base).json()["id"])["result"]["summary"]
    soft_body = {**base, "physics": {"contact_time_constant": 0.02}}
    soft = wait(http, http.post(f"{API}/simulations", json=soft_body).json()["id"])["result"]["summary"]
    assert soft["max_penetration"] > 3 * stiff["max_penetration"] > 0
    r = http.post(f"{API}/simulations", json={**base, "physics": {"cone": "round"}})
    assert r.status_code == 422 and "physics" in r.json()["error"]["field"]
