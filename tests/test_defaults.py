"""One set of defaults: the REST API, the core's request types and the workbench agree with app.core.defaults.

The REST defaults are read from the published `/openapi.json` (what a client sees), the workbench's from
the widgets of a freshly built tab (what a user sees), the core's from its request types; all must equal
`app.core.defaults`, so they cannot drift apart again. A REST plan without a margin must then also be
planned with λ = defaults.MARGIN: its reported cone margins are recomputed from its forces.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.core import defaults
from app.core.library import get_hand
from app.core.objects import primitive
from app.core.plan import GraspRequest
from app.core.presets import read_preset
from app.main import create_app
from app.settings import Settings
from app.workbench.panels import Panels
from app.workbench.session import PlanSettings
from tests.workbench.headless import headless_client


@pytest.fixture(scope="module")
def client():
    with tempfile.TemporaryDirectory() as folder:
        yield TestClient(create_app(Settings(data_dir=Path(folder) / "data")))


@pytest.fixture(scope="module")
def openapi(client) -> dict:
    response = client.get("/openapi.json")
    assert response.status_code == 200
    return response.json()


def gravity_defaults(node) -> list:
    """The default of every `gravity` property anywhere in the document (components and inlined bodies)."""
    found = []
    if isinstance(node, dict):
        gravity = node.get("properties", {}).get("gravity") if isinstance(node.get("properties"), dict) else None
        if isinstance(gravity, dict):
            found.append(gravity.get("default"))
        for value in node.values():
            found += gravity_defaults(value)
    elif isinstance(node, list):
        for value in node:
            found += gravity_defaults(value)
    return found


def test_rest_defaults_are_the_core_defaults(openapi) -> None:
    schemas = openapi["components"]["schemas"]
    friction, iterative, plan = (
        schemas["Friction"]["properties"],
        schemas["Iterative"]["properties"],
        schemas["GraspPlanRequest"]["properties"],
    )
    assert friction["margin"]["default"] == defaults.MARGIN
    assert f"else {defaults.MU}" in friction["mu"]["description"]  # mu: the request's, else the object's, else MU
    assert iterative["alpha0"]["default"] == defaults.ALPHA0 and iterative["beta"]["default"] == defaults.BETA
    assert plan["method"]["default"] == defaults.METHOD
    gravities = gravity_defaults(openapi)
    assert len(gravities) >= 2 and all(g == list(defaults.GRAVITY) for g in gravities)  # grasp plans, dynamics


def test_the_core_request_types_use_the_defaults() -> None:
    request = GraspRequest()
    assert request.margin == defaults.MARGIN and np.array_equal(request.gravity, defaults.GRAVITY)
    assert (request.method, request.objective) == (defaults.METHOD, defaults.OBJECTIVE)
    assert (request.alpha0, request.beta, request.band) == (defaults.ALPHA0, defaults.BETA, defaults.CONTACT_BAND)
    assert primitive("sphere", (0.03,), mass=0.1).mu == defaults.MU
    hand = get_hand("tri8")
    bare = read_preset(hand, {"name": "bare", "object": "sphere", "size": [0.03], "mass": 0.1, "xyz": [0, 0, 0.13]})
    assert (bare.mu, bare.margin, bare.gravity) == (defaults.MU, defaults.MARGIN, defaults.GRAVITY)
    assert defaults.GRAVITY == (0.0, 0.0, -defaults.STANDARD_G)


def test_the_mu_rule_request_then_object_then_default() -> None:
    assert defaults.mu_for(0.2, 0.7) == 0.2
    assert defaults.mu_for(0.0, 0.7) == 0.0  # an explicit zero is the request's, not "missing"
    assert defaults.mu_for(None, 0.7) == 0.7
    assert defaults.mu_for(None, None) == defaults.MU


def test_the_workbench_starts_with_the_defaults() -> None:
    assert PlanSettings().margin == defaults.MARGIN and PlanSettings().gravity == defaults.GRAVITY
    assert PlanSettings().method == defaults.METHOD
    with headless_client() as (_, client):
        panels = Panels(client.gui, ["tri8"], "tri8")
        forces = panels.forces.read()
        assert forces["margin"] == defaults.MARGIN and forces["method"] == defaults.METHOD
        assert forces["gravity"] == defaults.GRAVITY
        assert float(panels.object.mu.value) == defaults.MU


def test_a_rest_plan_without_a_margin_is_tightened_by_the_default_margin(client) -> None:
    contacts = []
    for deg in (30.0, 150.0, 270.0):
        a = math.radians(deg)
        p = [0.03 * math.cos(a), 0.03 * math.sin(a), 0.0]
        contacts.append({"position": p, "normal": [-x / 0.03 for x in p]})
    body = {"contacts": contacts, "object_center": [0, 0, 0], "friction": {"mu": 0.3}, "mass": 0.05}
    response = client.post("/api/v1/grasp-plans", json=body)
    assert response.status_code == 200
    plan = response.json()
    assert plan["status"] == "feasible"
    for c in plan["contacts"]:
        fx, fy, fn = c["force_local"]
        assert c["cone_margin"] == pytest.approx(0.3 / defaults.MARGIN * fn - math.hypot(fx, fy), abs=1e-9)
