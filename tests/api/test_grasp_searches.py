"""`/api/v1/grasp-searches` over real HTTP (uvicorn on loopback): 202 + polling, every returned grasp re-checked
from its JSON alone (tests/synthesis/recheck.py: penetration by coal at the returned pose and joints,
equilibrium, friction cones, τ = Jᵀf within the motors' limits), reproducibility, cancel, caps, a free server.
"""

from __future__ import annotations

import io
import time
import zipfile
from pathlib import Path
from types import SimpleNamespace

import httpx
import numpy as np
import pytest

from app.core import defaults
from app.core.library import get_hand
from app.core.objects import primitive
from app.main import create_app
from app.settings import Settings
from app.synthesis.ranking import significant
from tests.api.conftest import API
from tests.api.test_live_server import serve_in_thread
from tests.conftest import public_hand
from tests.synthesis.recheck import cone_margins, deepest_penetration, equilibrium_residual, joint_torques

GRAVITY = [0.0, 0.0, -defaults.STANDARD_G]
SPHERE = {"kind": "sphere", "size": [0.03], "mass": 0.04, "mu": 0.3}  # tri8's 60 mm sphere (tests/synthesis)
TRI8 = {"hand_id": "tri8", "object": SPHERE, "gravity": GRAVITY, "max_candidates": 24, "time_limit": 30.0, "seed": 1}


@pytest.fixture(scope="module")
def url(tmp_path_factory):
    yield from serve_in_thread(create_app(Settings(data_dir=tmp_path_factory.mktemp("search"))))


@pytest.fixture(scope="module")
def http(url):
    with httpx.Client(base_url=url, timeout=60) as client:
        yield client


def wait(http, search_id: str, timeout: float = 60.0) -> dict:
    """Poll until done; progress and candidates checked never go back, and the list only grows or improves."""
    deadline = time.monotonic() + timeout
    seen: list[tuple[float, int]] = []
    while time.monotonic() < deadline:
        r = http.get(f"{API}/grasp-searches/{search_id}")
        assert r.status_code == 200, r.text
        state = r.json()
        seen.append((state["progress"], state["candidates_checked"]))
        if state["status"] in ("done", "failed"):
            assert seen == sorted(seen)
            return state
        time.sleep(0.05)
    raise AssertionError(f"search {search_id} did not finish in {timeout} s")


def search(http, body: dict) -> dict:
    r = http.post(f"{API}/grasp-searches", json=body)
    assert r.status_code == 202, r.text
    assert r.json()["status"] in ("queued", "running", "done")
    state = wait(http, r.json()["id"])
    assert state["status"] == "done" and state["error"] is None, state["error"]
    return state


def plan_view(plan: dict) -> SimpleNamespace:
    """The plan's JSON as the attributes recheck.py reads (nothing recomputed)."""
    contacts = [SimpleNamespace(p_world=np.array(c["position"]), link=c["link"]) for c in plan["contacts"]]
    forces = SimpleNamespace(
        f_world=np.array([c["force_world"] for c in plan["contacts"]], dtype=float),
        f_contact=np.array([c["force_local"] for c in plan["contacts"]], dtype=float),
    )
    return SimpleNamespace(contacts=contacts, forces=forces)


def recheck(hand, obj, grasps: list[dict], *, closure: bool) -> None:
    """Each grasp from its JSON alone: pose and joints, its contacts' points and forces."""
    assert grasps
    for g in grasps:
        plan = g["plan"]
        assert plan["status"] == "feasible", plan["reason"]
        T = np.array(g["T_world_hand"])
        q = hand.q_from_names(g["q"])
        assert deepest_penetration(hand, obj, T, q) <= defaults.PENETRATION_TOLERANCE + 1e-9
        view = plan_view(plan)
        assert equilibrium_residual(view, obj, GRAVITY) < 1e-6 * max(1.0, obj.mass * defaults.STANDARD_G)
        assert cone_margins(view, obj.mu).min() >= -1e-7
        tau = joint_torques(hand, T, q, view)
        stated = np.array([plan["joint_torques"][n]["torque"] for n in hand.actuated_names])
        assert np.allclose(tau, stated, atol=1e-7, rtol=1e-6)
        limits = hand.torque_limits
        known = np.isfinite(limits)
        assert np.all(np.abs(tau[known]) <= limits[known] * (1 + 1e-6) + 1e-9)
        if closure:
            assert g["force_closure"] and plan["quality"]["force_closure"]
            assert g["metric"] == pytest.approx(plan["quality"]["epsilon"], abs=1e-12)  # ranked by ε
    metrics = [significant(g["metric"]) for g in grasps]  # ties (to 9 digits) in the sampler's order
    assert metrics == sorted(metrics, reverse=True)


def test_tri8_sphere_grasps_recheck_from_the_json(http):
    state = search(http, TRI8)
    assert state["progress"] == 1.0 and state["candidates_checked"] == 24
    summary = state["result"]
    assert summary["stopped"] == "candidates" and sum(summary["stages"].values()) == 24
    assert summary["stages"]["passed"] >= len(state["grasps"]) > 0
    hand, obj = get_hand("tri8"), primitive("sphere", (0.03,), mass=0.04, mu=0.3)
    recheck(hand, obj, state["grasps"], closure=True)
    # the plan body is POST /grasp-plans' own: the same pose and joints planned again give the same forces
    g = state["grasps"][0]
    T = np.array(g["T_world_hand"])
    assert np.allclose(T[:3, 3], g["hand_pose"]["position"])
    body = {"hand_id": "tri8", "q": g["q"], "hand_pose": g["hand_pose"], "object": SPHERE, "gravity": GRAVITY}
    r = http.post(f"{API}/grasp-plans", json=body)
    assert r.status_code == 200
    assert r.json()["total_normal_force"] == pytest.approx(g["plan"]["total_normal_force"], rel=1e-6, abs=1e-9)
    assert len(r.json()["contacts"]) == len(g["plan"]["contacts"])


def test_the_same_seed_gives_the_same_grasps(http):
    a, b = search(http, TRI8)["grasps"], search(http, TRI8)["grasps"]
    assert [g["T_world_hand"] for g in a] == [g["T_world_hand"] for g in b]
    assert [g["q"] for g in a] == [g["q"] for g in b]
    other = search(http, {**TRI8, "seed": 2})["grasps"]
    assert [g["T_world_hand"] for g in other] != [g["T_world_hand"] for g in a]


def test_metric_fingers_and_region_shape_the_search(http):
    payload = search(http, {**TRI8, "metric": "payload", "max_grasps": 3})
    grasps = payload["grasps"]
    assert 0 < len(grasps) <= 3
    for g in grasps:  # ranked by the payload each plan reports (N along gravity)
        assert g["metric"] == pytest.approx(g["plan"]["max_payload"]["weight"], rel=1e-12)
    # a box around the first grasp's base: every grasp found lies in it, and some candidates fell outside
    p = np.array(search(http, TRI8)["grasps"][0]["T_world_hand"])[:3, 3]
    region = {"lower": (p - 0.02).tolist(), "upper": (p + 0.02).tolist()}
    boxed = search(http, {**TRI8, "region": region})
    assert boxed["result"]["stages"]["region"] > 0
    for g in boxed["grasps"]:
        origin = np.array(g["T_world_hand"])[:3, 3]
        assert np.all(origin >= p - 0.02 - 1e-12) and np.all(origin <= p + 0.02 + 1e-12)


def test_delete_stops_a_running_search_and_other_requests_are_answered(http):
    body = {**TRI8, "max_candidates": 10_000, "time_limit": 60.0}
    search_id = http.post(f"{API}/grasp-searches", json=body).json()["id"]
    deadline = time.monotonic() + 10
    while http.get(f"{API}/grasp-searches/{search_id}").json()["candidates_checked"] < 2:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    t0 = time.perf_counter()
    assert http.get(f"{API}/hands").status_code == 200  # answered while the search runs
    assert time.perf_counter() - t0 < 2.0
    state = http.get(f"{API}/grasp-searches/{search_id}").json()
    assert state["status"] == "running" and 0 < state["progress"] < 1
    r = http.delete(f"{API}/grasp-searches/{search_id}")
    assert r.status_code == 204
    assert http.get(f"{API}/grasp-searches/{search_id}").status_code == 404
    # the registry's thread is free again: a short search finishes at once (it would queue behind a 60 s one)
    t0 = time.perf_counter()
    search(http, {**TRI8, "max_candidates": 4})
    assert time.perf_counter() - t0 < 20.0


def test_caps_and_bad_requests_are_422_before_any_work(http):
    cases = [
        ({**TRI8, "time_limit": 61.0}, "time_limit"),
        ({**TRI8, "time_limit": 0.0}, "time_limit"),
        ({**TRI8, "max_grasps": 101}, "max_grasps"),
        ({**TRI8, "max_candidates": 10_001}, "max_candidates"),
        ({**TRI8, "metric": "beauty"}, "metric"),
        ({**TRI8, "fingers": ["nope"]}, "fingers"),
        ({**TRI8, "region": {"lower": [0, 0, 0], "upper": [-1, 0, 0]}}, "region"),
    ]
    for body, field in cases:
        r = http.post(f"{API}/grasp-searches", json=body)
        assert r.status_code == 422, (body, r.text)
        error = r.json()["error"]
        assert error["code"] and error["message"] and field in (error["field"] or ""), error
    r = http.post(f"{API}/grasp-searches", json={**TRI8, "fingers": ["nope"]})
    assert "middle" in r.json()["error"]["message"]  # the valid fingers are listed
    r = http.post(f"{API}/grasp-searches", json={**TRI8, "hand_id": "nohand"})
    assert r.status_code == 404 and r.json()["error"]["code"]
    r = http.get(f"{API}/grasp-searches/search-0-none")
    assert r.status_code == 404 and r.json()["error"]["code"] == "grasp_search_not_found"


def test_openapi_documents_the_resource(http):
    paths = http.get("/openapi.json").json()["paths"]
    assert {"post"} <= set(paths[f"{API}/grasp-searches"])
    assert {"get", "delete"} <= set(paths[f"{API}/grasp-searches/{{search_id}}"])


def test_the_readme_example_runs(url):
    """The README's grasp-search snippet, against this server: it prints what the README says."""
    import contextlib
    import re

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    after = text[text.index("Searching grasps through the API") :]
    code = re.search(r"```python\n(.*?)```", after, re.S).group(1)
    stated = re.search(r"```text\n(.*?)```", after, re.S).group(1).splitlines()
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code.replace("http://127.0.0.1:8000", url), "README grasp-search example", "exec"), {})
    assert out.getvalue().splitlines() == stated


def _zip_folder(folder: Path) -> bytes:
    data = io.BytesIO()
    with zipfile.ZipFile(data, "w") as z:
        for path in sorted(folder.rglob("*")):
            if path.is_file():
                z.write(path, f"{folder.name}/{path.relative_to(folder)}")
    return data.getvalue()


def test_public_allegro_uploaded_then_searched(http):
    urdf = public_hand("allegro_right", "allegro_hand_right.urdf")
    r = http.post(
        f"{API}/hands", files={"file": ("allegro.zip", _zip_folder(urdf.parent))}, data={"id": "allegro"}, timeout=120
    )
    assert r.status_code in (201, 409), r.text
    sphere = {"kind": "sphere", "size": [0.035], "mass": 0.1}
    state = search(
        http,
        {
            "hand_id": "allegro",
            "object": sphere,
            "gravity": GRAVITY,
            "max_candidates": 12,
            "seed": 1,
            "time_limit": 60.0,
        },
    )
    from app.core.hand import load_hand

    hand = load_hand(urdf)
    obj = primitive("sphere", (0.035,), mass=0.1)
    assert set(state["grasps"][0]["q"]) == set(hand.actuated_names)
    recheck(hand, obj, state["grasps"], closure=True)


def test_a_full_registry_is_503_and_frees_on_delete(http):
    long = {**TRI8, "max_candidates": 10_000, "time_limit": 60.0}
    ids = [http.post(f"{API}/grasp-searches", json=long).json()["id"] for _ in range(4)]  # the cap: 4 pending
    r = http.post(f"{API}/grasp-searches", json=long)
    assert r.status_code == 503 and "4 grasp searches" in r.json()["error"]["message"]
    for search_id in ids:
        assert http.delete(f"{API}/grasp-searches/{search_id}").status_code == 204
    search(http, {**TRI8, "max_candidates": 4})


def test_a_load_no_grasp_holds_is_done_with_no_grasps_and_the_reason(http):
    heavy = {**TRI8, "object": {**SPHERE, "mass": 50.0}, "max_candidates": 12}  # 50 kg: beyond tri8's motors
    state = search(http, heavy)
    stages = state["result"]["stages"]
    assert state["grasps"] == [] and stages["passed"] == 0 and stages["forces"] > 0
    assert (
        "none of 12 candidates" in state["result"]["reason"]
        and f"forces {stages['forces']}" in state["result"]["reason"]
    )


def test_a_search_past_the_registry_timeout_fails_saying_so(tmp_path):
    """The job budget (queueing included) ends a search that its own time limit would let run on."""
    from fastapi.testclient import TestClient

    app = create_app(Settings(data_dir=tmp_path))
    app.state.api.searches.timeout = 1.0  # s, the registry's budget per job
    with TestClient(app) as client:
        body = {**TRI8, "max_candidates": 10_000, "time_limit": 20.0}
        search_id = client.post(f"{API}/grasp-searches", json=body).json()["id"]
        t0 = time.monotonic()
        while (state := client.get(f"{API}/grasp-searches/{search_id}").json())["status"] in ("queued", "running"):
            assert time.monotonic() - t0 < 15.0, "the job's 1 s budget did not stop it"
            time.sleep(0.05)
        assert state["status"] == "failed" and state["error"]["code"] == "timeout"
        assert "1 s" in state["error"]["message"] and state["result"] is None


def test_the_physics_check_holds_the_best_grasps_in_simulation_as_hold_test_does(http):
    """physics_check = 2: the best two grasps each held in MuJoCo (app.sim.hold_test, servo at the plan's pose):
    the verdicts and slips equal a hold test run here on the grasps rebuilt from the JSON alone, and the share
    held is theirs."""
    from app.core.plan import plan_grasp
    from app.sim.hold import hold_test
    from app.synthesis import Conditions
    from app.synthesis.checks import request as grasp_request

    state = search(http, {**TRI8, "physics_check": 2})
    physics = state["result"]["physics"]
    assert physics is not None and [h["rank"] for h in physics["grasps"]] == [0, 1]
    hand, obj = get_hand("tri8"), primitive("sphere", (0.03,), mass=0.04, mu=0.3)
    conditions = Conditions(mu=None, gravity=tuple(GRAVITY), margin=defaults.MARGIN)
    verdicts = []
    for h, g in zip(physics["grasps"], state["grasps"], strict=False):
        q = hand.q_from_names(g["q"])
        request = grasp_request(hand, obj, np.array(g["T_world_hand"]), q, conditions)
        plan = plan_grasp(request)
        again = hold_test(request, plan, mode="servo", duration=physics["duration"], grip=physics["grip"])
        assert h["verdict"] == again.verdict and h["slip"] == pytest.approx(again.slip, rel=1e-6, abs=1e-9)
        verdicts.append(again.verdict)
    assert physics["held_fraction"] == pytest.approx(verdicts.count("held") / len(verdicts))
    assert physics["grip"] == 3.0 and verdicts == ["held", "held"]  # tri8's best two hold (README, physics check)
    r = http.post(f"{API}/grasp-searches", json={**TRI8, "physics_check": 11})
    assert r.status_code == 422 and r.json()["error"]["field"].endswith("physics_check")
