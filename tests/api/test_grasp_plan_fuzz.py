"""Generated grasp-plan requests that are well-formed, so they reach the numerics: never a 5xx, always as documented.

The OpenAPI fuzzing (test_openapi_fuzz.py) mostly produces bodies the validation refuses; these requests
are built from the real hands' joint and link names, so plan_grasp runs on them.
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("hypothesis")  # a test dependency (comes with schemathesis)
from fastapi.testclient import TestClient  # noqa: E402
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from app.api.schemas import GraspPlanResponse, StaticsResponse  # noqa: E402
from app.core.library import get_hand  # noqa: E402
from app.main import create_app  # noqa: E402
from app.settings import Settings  # noqa: E402
from tests.api.conftest import API  # noqa: E402

TRI8 = get_hand("tri8")
LINKS = [link for f in TRI8.fingers for link in f.links]

small = st.floats(-0.1, 0.1, allow_nan=False)
unit = st.floats(-1.0, 1.0, allow_nan=False)
vec3 = st.lists(small, min_size=3, max_size=3)


def normalised(v):
    n = math.sqrt(sum(x * x for x in v))
    return [x / n for x in v]


contact = st.fixed_dictionaries(
    {"position": vec3, "normal": st.lists(unit, min_size=3, max_size=3)},
    optional={"link": st.sampled_from(LINKS), "tangent": st.lists(unit, min_size=3, max_size=3)},
)
quaternion = st.lists(unit, min_size=4, max_size=4).filter(lambda q: sum(x * x for x in q) > 0.01).map(normalised)
primitive = st.one_of(
    st.fixed_dictionaries(
        {"kind": st.just("sphere"), "size": st.lists(st.floats(0.005, 0.08), min_size=1, max_size=1)}
    ),
    st.fixed_dictionaries(
        {
            "kind": st.sampled_from(["cylinder", "capsule"]),
            "size": st.lists(st.floats(0.005, 0.1), min_size=2, max_size=2),
        }
    ),
    st.fixed_dictionaries({"kind": st.just("box"), "size": st.lists(st.floats(0.005, 0.1), min_size=3, max_size=3)}),
).flatmap(
    lambda p: st.fixed_dictionaries(
        {
            **{k: st.just(v) for k, v in p.items()},
            "mass": st.floats(0.001, 5.0),
            "pose": st.fixed_dictionaries(
                {"position": st.tuples(small, small, st.floats(0.0, 0.2)).map(list), "quaternion": quaternion}
            ),
        }
    )
)
joint_values = st.fixed_dictionaries(
    {},
    optional={
        n: st.floats(float(lo), float(hi))
        for n, lo, hi in zip(TRI8.actuated_names, TRI8.lower, TRI8.upper, strict=True)
    },
)
body = st.fixed_dictionaries(
    {
        "method": st.sampled_from(["socp", "iterative"]),
        "friction": st.fixed_dictionaries({"mu": st.floats(0.0, 2.0), "margin": st.floats(1.0, 3.0)}),
        "quality": st.booleans(),
    },
    optional={
        "external_wrench": st.lists(st.floats(-5.0, 5.0), min_size=6, max_size=6),
        "gravity": st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
        "mass": st.floats(0.0, 2.0),
        "force_cap": st.floats(0.1, 100.0),
        "hand_gravity": st.booleans(),
        "torque_limits": st.dictionaries(st.sampled_from(TRI8.actuated_names), st.none() | st.floats(0.0, 2.0)),
    },
)


@st.composite
def grasp_plans(draw):
    b = draw(body)
    with_hand = draw(st.booleans())
    if with_hand:
        b.update(hand_id="tri8", q=draw(joint_values))
    if draw(st.booleans()) or not with_hand:
        cs = draw(st.lists(contact, min_size=1, max_size=8))
        b["contacts"] = cs if with_hand else [{k: v for k, v in c.items() if k != "link"} for c in cs]
    if with_hand and (draw(st.booleans()) or "contacts" not in b):
        b["object"] = draw(primitive)
        b["close"] = draw(st.booleans())
    if not with_hand:
        b.pop("torque_limits", None)
        b.pop("hand_gravity", None)
    return b


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    return TestClient(create_app(Settings(data_dir=tmp_path_factory.mktemp("data"), compute_timeout=30.0)))


@settings(
    max_examples=80,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(request=grasp_plans())
def test_well_formed_plans_never_fail_on_the_server(client, request):
    r = client.post(f"{API}/grasp-plans", json=request)
    if r.status_code not in (200, 422):
        print("FAILING REQUEST", request)
    assert r.status_code in (200, 422), r.text
    if r.status_code == 200:
        plan = GraspPlanResponse.model_validate(r.json())
        assert plan.status in ("feasible", "infeasible", "penetrating")
        assert (plan.status == "feasible") == (plan.reason == "")
        assert plan.max_penetration >= 0.0 and (plan.status == "penetrating") == bool(plan.penetrating_links)
        assert all(d.depth <= plan.max_penetration for d in plan.penetrating_links)
    else:
        assert set(r.json()["error"]) == {"code", "message", "field"}


@settings(
    max_examples=60,
    deadline=None,
    derandomize=True,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(
    q=joint_values,
    link=st.sampled_from(LINKS + ["left/tip"]),
    point=vec3,
    force=st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
    finger=st.sampled_from(["left", "middle"]),
    torques=st.dictionaries(st.sampled_from(["left_mcp", "left_ip", "left_spread"]), st.floats(-1.0, 1.0)),
    ask_load=st.booleans(),
)
def test_well_formed_statics_never_fail_on_the_server(client, q, link, point, force, finger, torques, ask_load):
    question = (
        {"load": {"link": link, "point": point, "force": force}}
        if ask_load
        else {"finger_torques": {"finger": finger, "torques": torques}}
    )
    r = client.post(f"{API}/hands/tri8/statics", json={"q": q, **question})
    assert r.status_code in (200, 422), r.text
    if r.status_code == 200:
        StaticsResponse.model_validate(r.json())
