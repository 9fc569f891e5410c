"""Property-based tests over the whole OpenAPI document (schemathesis): no 5xx, every answer as documented.

Every operation gets a bounded number of generated requests, valid and invalid ones; each response must
not be a server error, must have a documented status code and content type, and must match the documented
schema (error bodies included).
"""

from __future__ import annotations

import tempfile

import pytest

schemathesis = pytest.importorskip("schemathesis")  # a test dependency (see the report: pyproject's test extra)
from hypothesis import HealthCheck, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from schemathesis import checks  # noqa: E402

from app.main import create_app  # noqa: E402
from app.settings import Settings  # noqa: E402

MAX_EXAMPLES = 30  # per operation and generation phase; keeps the whole run well under a minute

# design optimisations: at most 20 designs a run (bigger ones are a 422, as documented), and no queue cap (the
# generated runs then finish at once instead of piling up; the caps are tested in test_design_optimizations.py)
app = create_app(
    Settings(data_dir=tempfile.mkdtemp(prefix="handbench-fuzz-"), compute_timeout=20.0, max_design_evaluations=20)
)
app.state.api.designs.max_pending = 10**6
# simulations likewise: no queue cap (a loaded machine otherwise queues 4 and answers the 5th 503, busy), and a
# 0.5 s budget each, so the generated runs cost little and stop (the caps: tests/api/test_simulations.py)
app.state.api.simulations.max_pending = 10**6
app.state.api.simulations.timeout = 0.5

schema = schemathesis.openapi.from_asgi("/openapi.json", app).exclude(path_regex="^/api/v1/workbench")

HANDS = ("tri8", "quad4", "dhmn5", "linkage3")  # real ids, so generated requests also reach the numerics


@schema.hook
def flatmap_path_parameters(context, path_parameters):
    """Half of the generated hand ids are real ones."""
    if not path_parameters or "hand_id" not in path_parameters:
        return st.just(path_parameters)
    return st.sampled_from((path_parameters["hand_id"], *HANDS)).map(lambda h: {**path_parameters, "hand_id": h})


# generated searches that reach a real hand stay short (and hold at most one grasp in simulation)
SEARCH_BUDGETS = {"time_limit": 0.5, "max_candidates": 4, "physics_check": 1}
app.state.api.searches.max_pending = 1_000  # ... and queue: a busy registry's 503: tests/api/test_grasp_searches.py


def _short(body: dict) -> dict:
    """A grasp-search body whose budgets are at most SEARCH_BUDGETS (the caps themselves are tested in
    tests/api/test_grasp_searches.py); an invalid value is left as generated."""
    short = dict(body)
    for key, cap in SEARCH_BUDGETS.items():
        value = short.get(key, cap)
        if isinstance(value, int | float) and not isinstance(value, bool) and value > cap:
            short[key] = cap
        short.setdefault(key, cap)
    return short


@schema.hook
def flatmap_body(context, body):
    """Grasp-plan and grasp-search bodies name a real hand half of the time (searches kept short); design
    optimisations are small (10 × 2) half of the time, so generated runs reach the optimiser."""
    path = None if context.operation is None else context.operation.path
    if path == "/api/v1/design-optimizations" and isinstance(body, dict):
        return st.sampled_from((body, {**body, "population": 10, "generations": 2}))
    if path not in ("/api/v1/grasp-plans", "/api/v1/grasp-searches") or not isinstance(body, dict):
        return st.just(body)
    if path == "/api/v1/grasp-searches":
        body = _short(body)
    return st.sampled_from((body.get("hand_id"), *HANDS)).map(lambda h: {**body, "hand_id": h})


CHECKS = [
    checks.not_a_server_error,
    checks.status_code_conformance,
    checks.content_type_conformance,
    checks.response_schema_conformance,
]


@schema.parametrize()
@settings(
    max_examples=MAX_EXAMPLES, deadline=None, derandomize=True, database=None, suppress_health_check=list(HealthCheck)
)
def test_no_server_error_and_every_response_as_documented(case):
    case.call_and_validate(checks=CHECKS)


OTHERS = {
    "Health",
    "SessionInfo",
    "SceneInfo",
    "SessionList",
    "HTTPValidationError",  # not this API's models
    "ValidationError",
}


def test_every_field_and_parameter_is_described():
    doc = app.openapi()
    ours = {name: s for name, s in doc["components"]["schemas"].items() if name not in OTHERS}
    missing = [
        f"{name}.{prop}"
        for name, s in ours.items()
        for prop, p in s.get("properties", {}).items()
        if "description" not in p
    ]
    missing += [
        f"{path} {p['name']}"
        for path, ops in doc["paths"].items()
        for op in ops.values()
        for p in op.get("parameters", [])
        if "description" not in p
    ]
    assert missing == []
    for path, ops in doc["paths"].items():
        for op in ops.values():
            for status, response in op["responses"].items():
                if int(status) >= 400 and not path.startswith("/api/v1/workbench"):
                    ref = response["content"]["application/json"]["schema"]["$ref"]
                    assert ref.endswith("/ErrorResponse"), (path, status)  # every error body documented
