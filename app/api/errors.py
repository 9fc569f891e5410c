"""Map the core's `HandbenchError`s to JSON error responses with a status code per error kind."""

from __future__ import annotations

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from app.core.errors import (
    HandbenchError,
    HandNotFoundError,
    InvalidInputError,
    MeshError,
    ObjectNotFoundError,
    SingularConfigurationError,
    UnreachableError,
    UrdfError,
)

#: HTTP status per error class; the most derived class listed wins, unknown subclasses get 400.
STATUS_BY_ERROR: dict[type[HandbenchError], int] = {
    HandNotFoundError: 404,
    ObjectNotFoundError: 404,
    InvalidInputError: 422,
    UrdfError: 422,
    MeshError: 422,
    UnreachableError: 422,
    SingularConfigurationError: 422,
}


def status_for(exc: HandbenchError) -> int:
    """The HTTP status code for `exc`, walking its class hierarchy."""
    for cls in type(exc).__mro__:
        if cls in STATUS_BY_ERROR:
            return STATUS_BY_ERROR[cls]
    return 400


def error_body(exc: HandbenchError) -> dict[str, dict[str, str | None]]:
    """The JSON body: `{"error": {"code", "message", "field"}}`."""
    return {"error": {"code": exc.code, "message": exc.message, "field": exc.field}}


async def _handle(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, HandbenchError)
    return JSONResponse(status_code=status_for(exc), content=error_body(exc))


def register_error_handlers(app: FastAPI) -> None:
    """Install the `HandbenchError` handler on `app`."""
    app.add_exception_handler(HandbenchError, _handle)
