"""`GET /api/v1/health`."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app import __version__


def test_health_says_ok_the_version_and_the_idle_pool(client: TestClient, settings) -> None:
    response = client.get("/api/v1/health")
    assert response.status_code == 200
    body = response.json()
    assert (body["status"], body["version"]) == ("ok", __version__)
    for pool, threads in (("compute", settings.compute_threads), ("plans", settings.plan_threads)):
        state = body[pool]
        assert state["threads"] == threads
        assert (state["running"], state["queued"], state["stuck"]) == (0, 0, 0)


def test_health_is_documented(client: TestClient) -> None:
    response = client.get("/openapi.json")
    assert response.status_code == 200
    assert "/api/v1/health" in response.json()["paths"]
