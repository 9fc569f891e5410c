"""The one app: landing page, API docs, workbench routes, error mapping, settings, CLI."""

from __future__ import annotations

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.api.errors import error_body, register_error_handlers, status_for
from app.cli import build_parser
from app.core.errors import HandbenchError, HandNotFoundError, InvalidInputError, UrdfError
from app.settings import Settings, get_settings


def test_landing_page_links_to_workbench_and_docs(client: TestClient) -> None:
    response = client.get("/")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/html")
    assert 'href="/workbench/"' in response.text
    assert 'href="/docs"' in response.text
    assert "dexterous robotic hands" in response.text


def test_landing_stylesheet_is_served(client: TestClient) -> None:
    response = client.get("/style.css")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/css")


def test_api_docs_are_served(client: TestClient) -> None:
    assert client.get("/docs").status_code == 200


def test_sessions_endpoint_needs_the_running_workbench(client: TestClient) -> None:
    response = client.get("/api/v1/workbench/sessions")
    assert response.status_code == 503


def test_workbench_client_is_served_gzipped(client: TestClient) -> None:
    response = client.get("/workbench/", headers={"Accept-Encoding": "gzip"})
    assert response.status_code == 200
    assert response.headers.get("content-encoding") == "gzip"


@pytest.mark.parametrize(
    ("exc", "status"),
    [
        (HandNotFoundError("hand 'x' not found; available: a, b", field="hand_id"), 404),
        (InvalidInputError("q has 3 values; tri8 has 8 actuated joints", field="q"), 422),
        (UrdfError("malformed"), 422),
        (HandbenchError("something"), 400),
    ],
)
def test_handbench_errors_map_to_status_and_body(exc: HandbenchError, status: int) -> None:
    app = FastAPI()
    register_error_handlers(app)

    @app.get("/boom")
    def boom() -> None:
        raise exc

    response = TestClient(app).get("/boom")
    assert response.status_code == status == status_for(exc)
    assert response.json() == error_body(exc)
    assert response.json()["error"]["code"] == exc.code


def test_settings_defaults(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("HOST", "PORT", "HAND", "VISER_PORT", "STATIC_DIR"):
        monkeypatch.delenv(f"HANDBENCH_{name}", raising=False)
    settings = Settings()
    assert (settings.host, settings.port, settings.hand, settings.viser_port) == ("127.0.0.1", 8000, "tri8", 0)


def test_settings_from_env_then_flags(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HANDBENCH_HOST", "0.0.0.0")
    monkeypatch.setenv("HANDBENCH_PORT", "9001")
    monkeypatch.setenv("HANDBENCH_HAND", "quad4")
    settings = get_settings(port=9002, hand=None)
    assert (settings.host, settings.port, settings.hand) == ("0.0.0.0", 9002, "quad4")


def test_cli_serve_takes_host_port_hand_and_keeps_the_other_commands() -> None:
    parser = build_parser()
    args = parser.parse_args(["serve", "--host", "0.0.0.0", "--port", "8123", "--hand", "tri9"])
    assert (args.command, args.host, args.port, args.hand) == ("serve", "0.0.0.0", 8123, "tri9")
    assert parser.parse_args(["serve"]).port is None, "unset flags fall back to the environment"
    assert parser.parse_args(["hands"]).command == "hands"
    assert parser.parse_args(["check", "x.urdf"]).command == "check"
