"""Map errors to one JSON body, `{"error": {"code", "message", "field"}}`, with a status code per kind.

The core's `HandbenchError`s, FastAPI's request validation (422, the offending field as a dotted path),
Starlette's HTTP errors (404 unknown route, 405 ...) and anything unexpected (500) all answer the same shape.
"""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.core.errors import (
    ConflictError,
    ForbiddenError,
    HandbenchError,
    HandNotFoundError,
    InsufficientStorageError,
    InvalidInputError,
    MeshError,
    ObjectNotFoundError,
    PayloadTooLargeError,
    SingularConfigurationError,
    UnreachableError,
    UnsupportedMediaError,
    UrdfError,
)

log = logging.getLogger(__name__)


class ServiceBusyError(HandbenchError):
    """The server's numerical work did not finish in time, or too much of it is queued (503)."""

    code = "timeout"


class SimulationNotFoundError(HandbenchError):
    """No simulation with that id (unknown, cancelled, or forgotten) (404)."""

    code = "simulation_not_found"


class DesignNotFoundError(HandbenchError):
    """No design optimization with that id (unknown, cancelled, or forgotten) (404)."""

    code = "design_optimization_not_found"


class GraspSearchNotFoundError(HandbenchError):
    """No grasp search with that id (unknown, cancelled, or forgotten) (404)."""

    code = "grasp_search_not_found"


#: HTTP status per error class; the most derived class listed wins, unknown subclasses get 400.
STATUS_BY_ERROR: dict[type[HandbenchError], int] = {
    HandNotFoundError: 404,
    ObjectNotFoundError: 404,
    SimulationNotFoundError: 404,
    DesignNotFoundError: 404,
    GraspSearchNotFoundError: 404,
    InvalidInputError: 422,
    UrdfError: 422,
    MeshError: 422,
    UnreachableError: 422,
    SingularConfigurationError: 422,
    ForbiddenError: 403,
    ConflictError: 409,
    PayloadTooLargeError: 413,
    UnsupportedMediaError: 415,
    ServiceBusyError: 503,
    InsufficientStorageError: 507,
}

HTTP_CODES = {
    400: "bad_request",
    403: "forbidden",
    404: "not_found",
    405: "method_not_allowed",
    409: "conflict",
    413: "payload_too_large",
    415: "unsupported_media_type",
    422: "invalid_input",
    503: "service_unavailable",
    507: "insufficient_storage",
}


class ErrorDetail(BaseModel):
    """What went wrong."""

    code: str = Field(description="machine-readable kind, e.g. invalid_input, hand_not_found, conflict, timeout")
    message: str = Field(description="what is wrong and, where possible, the valid choices")
    field: str | None = Field(description="the offending input (dotted path into the body, a joint, a file) or null")


class ErrorResponse(BaseModel):
    """The body of every error response."""

    error: ErrorDetail = Field(description="the one error")


_MEANING = {
    400: "malformed multipart body",
    403: "not allowed",
    404: "unknown id",
    409: "id already taken",
    413: "body or upload over a cap",
    415: "file type not accepted",
    422: "invalid input",
    503: "computation timed out or server busy",
    507: "the uploads' storage quota is used up",
}


def responses(*codes: int) -> dict:
    """OpenAPI `responses` entries documenting the uniform error body for these status codes."""
    return {code: {"model": ErrorResponse, "description": _MEANING[code]} for code in codes}


def status_for(exc: HandbenchError) -> int:
    """The HTTP status code for `exc`, walking its class hierarchy."""
    for cls in type(exc).__mro__:
        if cls in STATUS_BY_ERROR:
            return STATUS_BY_ERROR[cls]
    return 400


def error_body(exc: HandbenchError) -> dict[str, dict[str, str | None]]:
    """The JSON body: `{"error": {"code", "message", "field"}}`."""
    return {"error": {"code": exc.code, "message": exc.message, "field": exc.field}}


def error_response(status: int, code: str, message: str, field: str | None = None, headers=None) -> JSONResponse:
    """A JSONResponse with the uniform error body."""
    body = {"error": {"code": code, "message": message, "field": field}}
    return JSONResponse(status_code=status, content=body, headers=headers)


def _field(loc: tuple) -> str | None:
    parts = (
        [str(p) for p in loc[1:]]
        if loc and loc[0] in ("body", "path", "query", "header", "cookie")
        else [str(p) for p in loc]
    )
    return ".".join(parts) or (str(loc[0]) if loc else None)


def _message(error: dict) -> str:
    msg = str(error.get("msg", "invalid value"))
    return msg.removeprefix("Value error, ").removeprefix("Assertion failed, ")


def validation_response(exc: RequestValidationError) -> JSONResponse:
    """422 for a body or parameter that fails validation: the first error's field, up to three messages."""
    errors = list(exc.errors())
    if not errors:
        return error_response(422, "invalid_input", "invalid request")
    field = _field(tuple(errors[0].get("loc", ())))
    if errors[0].get("type") == "json_invalid":
        return error_response(422, "invalid_json", f"the body is not valid JSON: {_message(errors[0])}", "body")
    parts = [f"{_field(tuple(e.get('loc', ()))) or 'body'}: {_message(e)}" for e in errors[:3]]
    more = f" (and {len(errors) - 3} more)" if len(errors) > 3 else ""
    return error_response(422, "invalid_input", "; ".join(parts) + more, field)


async def _handle(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, HandbenchError)
    headers = {"Retry-After": "1"} if isinstance(exc, ServiceBusyError) else None
    return JSONResponse(status_code=status_for(exc), content=error_body(exc), headers=headers)


async def _handle_validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    return validation_response(exc)


async def _handle_http(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    if exc.status_code == 400 and isinstance(exc.__cause__, UnicodeDecodeError):  # a JSON body that is not UTF-8
        return error_response(422, "invalid_json", f"the body is not valid JSON: {exc.__cause__}", "body")
    code = HTTP_CODES.get(exc.status_code, "http_error")
    message = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
    return error_response(exc.status_code, code, message, headers=getattr(exc, "headers", None))


async def _handle_unexpected(request: Request, exc: Exception) -> JSONResponse:
    log.exception("unexpected error on %s %s", request.method, request.url.path, exc_info=exc)
    return error_response(500, "internal_error", f"internal error ({type(exc).__name__}); this is a bug")


def register_error_handlers(app: FastAPI) -> None:
    """Install the handlers on `app`: core errors, validation, HTTP errors, anything else."""
    app.add_exception_handler(HandbenchError, _handle)
    app.add_exception_handler(RequestValidationError, _handle_validation)
    app.add_exception_handler(StarletteHTTPException, _handle_http)
    app.add_exception_handler(Exception, _handle_unexpected)
