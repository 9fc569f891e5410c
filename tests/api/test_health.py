"""`GET /api/v1/health`."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app import __version__


def test_health_says_ok_and_the_version(client: TestClient) -> None:
    response = client.get("/api/v1/health")
    assert response.status_code == 200
    assert response.json() == {"status": "ok", "version": __version__}


def test_health_is_documented(client: TestClient) -> None:
    response = client.get("/openapi.json")
    assert response.status_code == 200
    assert "/api/v1/health" in response.json()["paths"]
