"""One JSON request path: the raw body, capped per endpoint, parsed and validated by pydantic in one pass.

FastAPI's own body handling reads the body, decodes it with `json.loads` and then validates the Python
objects, all on the event loop: a body of a few megabytes freezes every other request and every workbench
tab for as long as that takes. A route made with `JsonBodyRoute` instead

- refuses a body over its endpoint's cap before reading it (declared Content-Length) or as soon as the
  bytes read pass it (chunked): 413 with the uniform error body naming the cap and its setting;
- validates the raw bytes with `Model.model_validate_json` (Rust JSON parsing and validation in one
  pass, faster than `json.loads` + validation): on the event loop when the body is at most
  `json_inline_bytes` (a few ms at most), else in a separate parser process, so the loop never waits on
  a big body. Not on a thread: pydantic (like `json` and orjson) holds the GIL for the whole parse, so a
  5 MB trajectory validated on a compute thread still stops the event loop for its ~0.3 s. The process
  sends the model back with its large rectangular number arrays as numpy arrays, which unpickle as one
  buffer each (a list of 240,000 floats takes ~30 ms to unpickle, an array well under 1 ms).

The endpoint keeps its ordinary `body: Model` parameter, so /docs and /openapi.json document the body
exactly as before (a `$ref` to the model's component schema); only the way it is filled changes.
Validation errors are the usual 422 (RequestValidationError with locations under "body").
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any, TypeVar

import numpy as np
from fastapi import Request
from fastapi import routing as fastapi_routing
from fastapi.exceptions import RequestValidationError
from fastapi.routing import APIRoute
from pydantic import BaseModel, ValidationError
from starlette.exceptions import HTTPException

from app.api.errors import ServiceBusyError

F = TypeVar("F", bound=Callable[..., Any])
BODY_CAP_ATTRIBUTE = "__handbench_body_cap__"
PARSER_NICE = 10  # added to the parser process's nice value (lower CPU priority than the server's loop)
PARENT_POLL_S = 1.0  # s, how often the parser process checks that the server process is still there
REQUEST_KWARG = "_handbench_request"  # the name under which FastAPI hands the wrapper the Request


def parse(model: type[BaseModel], raw: bytes) -> BaseModel:
    """Validate a JSON body; errors become the usual 422 (RequestValidationError, locations under 'body')."""
    try:
        return model.model_validate_json(raw)
    except ValidationError as exc:
        errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors(include_url=False, include_input=False)]
        raise RequestValidationError(errors) from None


def _array_or_list(value: Any) -> Any:
    """A non-empty rectangular list of lists of numbers as a float ndarray (one buffer to pickle), else as is."""
    if not (isinstance(value, list) and value and isinstance(value[0], list) and value[0]):
        return value
    width = len(value[0])
    if not all(isinstance(row, list) and len(row) == width for row in value):
        return value
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return value


def parse_compact(model: type[BaseModel], raw: bytes) -> tuple[str, Any]:
    """In the parser process: ("ok", the validated model with its top-level rectangular number arrays as
    ndarrays) or ("errors", the validation errors with locations under "body"), both cheap to pickle."""
    try:
        parsed = model.model_validate_json(raw)
    except ValidationError as exc:
        errors = [{**e, "loc": ("body", *e["loc"])} for e in exc.errors(include_url=False, include_input=False)]
        return "errors", errors
    arrays = {name: _array_or_list(value) for name, value in parsed.__dict__.items()}
    return "ok", parsed.model_copy(update={k: v for k, v in arrays.items() if isinstance(v, np.ndarray)})


def _child_start(server_pid: int) -> None:
    """In the parser process: Ctrl-C (sent to the whole process group) is the server's to handle; the process
    ends when the server shuts its pool down, or (a watch thread) when the server process is gone — a server
    killed with SIGKILL never shuts its pool down, and the pool's worker would wait on its queue for good (seen:
    orphaned 190 MB parser processes after the test runs). The server's pid is passed in, not read here: a
    server killed while this process was still starting (imports take seconds on a loaded machine) has already
    handed it to init, and `os.getppid()` read now would be init's pid, which never changes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == server_pid:
            time.sleep(PARENT_POLL_S)
        os._exit(0)

    threading.Thread(target=watch, name="handbench-parent-watch", daemon=True).start()


def _ready() -> bool:
    """In the parser process: import the request models (a body's model unpickles by reference to its module),
    so a process that answers is ready to validate."""
    import app.api.schemas  # noqa: F401

    # Then lower this process's CPU priority (nice +PARSER_NICE): parsing a big body is batch work, while the
    # server's event loop is latency-bound (live updates, /health) and should win the cores when both run.
    # Measured with tests/api/test_event_loop.py on a quiet machine, worst /health: 6-28 ms at +10, 10-57 ms at 0.
    # Not before the imports: at +10 on a loaded machine the start-up took past a client's 10 s timeout.
    with contextlib.suppress(OSError):
        os.nice(PARSER_NICE)
    return True


STARTUP_TIMEOUT_S = 60.0  # s, for a new parser process to start (spawn + imports: ~1 s idle, 10 s and more loaded)


class ParserProcess:
    """One child process that validates large JSON bodies (started by `warm()` or on first use, replaced if it
    dies). One per app, made by the composition root (`app.main.build_api`, `Api.parser`), shut down with it.
    A body's time limit counts from when the process is up: its start-up is not the body's fault."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pool: ProcessPoolExecutor | None = None
        self._started: Future[bool] | None = None  # the new process's first answer (`_ready`)

    def _executor(self) -> tuple[ProcessPoolExecutor, Future[bool]]:
        with self._lock:
            if self._pool is None or self._started is None:
                # spawn, not fork: the server process has threads (compute pool, viser) a fork would copy mid-work
                self._pool = ProcessPoolExecutor(
                    1,
                    mp_context=multiprocessing.get_context("spawn"),
                    initializer=_child_start,
                    initargs=(os.getpid(),),
                )
                self._started = self._pool.submit(_ready)
            return self._pool, self._started

    def warm(self) -> None:
        """Start the process now (in the background), so the first big body does not wait for it."""
        self._executor()

    async def parse(self, model: type[BaseModel], raw: bytes, timeout: float) -> BaseModel:
        pool, started = self._executor()
        try:
            await asyncio.wait_for(asyncio.shield(asyncio.wrap_future(started)), STARTUP_TIMEOUT_S)
        except (BrokenProcessPool, TimeoutError):
            self.restart(pool)
            raise ServiceBusyError(
                f"the process that validates large request bodies did not start within {STARTUP_TIMEOUT_S:g} s; "
                "retry later"
            ) from None
        try:
            future = asyncio.get_running_loop().run_in_executor(pool, parse_compact, model, raw)
            kind, value = await asyncio.wait_for(future, timeout)
        except (BrokenProcessPool, TimeoutError):
            self.restart(pool)
            raise ServiceBusyError(
                f"the request body could not be validated within {timeout:g} s; send a smaller body or retry"
            ) from None
        if kind == "errors":
            raise RequestValidationError(value)
        return value

    def restart(self, pool: ProcessPoolExecutor) -> None:
        """Drop `pool` (dead or stuck: its process is killed) so the next body starts a fresh one."""
        with self._lock:
            if self._pool is pool:
                self._pool = self._started = None
        for process in list(getattr(pool, "_processes", {}).values()):
            process.kill()
        pool.shutdown(wait=False, cancel_futures=True)

    def shutdown(self) -> None:
        with self._lock:
            pool, self._pool, self._started = self._pool, None, None
        if pool is not None:
            pool.shutdown(wait=False, cancel_futures=True)


def _is_json(content_type: str | None) -> bool:
    """True for application/json and application/*+json (parameters such as charset ignored)."""
    if not content_type:
        return False
    kind = content_type.split(";", 1)[0].strip().lower()
    return kind == "application/json" or (kind.startswith("application/") and kind.endswith("+json"))


def _too_large(size: int | str, cap: int, setting: str) -> HTTPException:
    return HTTPException(
        413,
        f"request body of {size} bytes is over this endpoint's cap of {cap} bytes (HANDBENCH_{setting.upper()})",
        headers={"Connection": "close"},
    )


async def read_capped(request: Request, cap: int, setting: str) -> bytes:
    """The raw body, at most `cap` bytes: a declared larger one is refused unread, a chunked one when it passes."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.isdigit() and int(declared) > cap:
        raise _too_large(int(declared), cap, setting)
    chunks: list[bytes] = []
    seen = 0
    async for chunk in request.stream():
        seen += len(chunk)
        if seen > cap:
            raise _too_large(f"more than {cap}", cap, setting)
        chunks.append(chunk)
    return b"".join(chunks)


async def json_body(request: Request, model: type[BaseModel], cap_setting: str) -> BaseModel:
    """The request's body as `model`: capped by the setting `cap_setting`, validated on the loop when it is
    small and in the parser process when it is larger than `json_inline_bytes`."""
    settings = request.app.state.settings
    raw = await read_capped(request, getattr(settings, cap_setting), cap_setting)
    if not raw:
        raise RequestValidationError([{"type": "missing", "loc": ("body",), "msg": "Field required"}])
    if not _is_json(request.headers.get("content-type")):
        raise RequestValidationError(
            [
                {
                    "type": "model_attributes_type",
                    "loc": ("body",),
                    "msg": "the body must be JSON (Content-Type: application/json)",
                }
            ]
        )
    if len(raw) <= settings.json_inline_bytes:
        return parse(model, raw)
    return await request.app.state.api.parser.parse(model, raw, settings.compute_timeout)


class JsonBodyRoute(APIRoute):
    """An APIRoute whose endpoint's one pydantic-model body parameter is filled by `json_body`.

    The body cap is the settings field named by the endpoint's `@body_cap(...)`, else `max_body_bytes`.
    Use it as a router's `route_class`; routes without exactly one model body behave as usual."""

    def get_route_handler(self) -> Callable[[Request], Any]:
        # FastAPI builds one handler per inclusion of the router (the "effective" route of that inclusion,
        # with the prefix applied); swap that route's dependant for one without the body parameter and with
        # a call that parses the body itself, build the handler, then put the documented dependant back.
        context = getattr(fastapi_routing, "_effective_route_context_var", None)
        effective = context.get() if context is not None else None
        route = effective if effective is not None and effective.original_route is self else self
        dependant = route.dependant
        if dependant is None or len(dependant.body_params) != 1:
            return super().get_route_handler()
        field = dependant.body_params[0]
        model, name, endpoint = field.field_info.annotation, field.name, dependant.call
        cap = getattr(self.endpoint, BODY_CAP_ATTRIBUTE, "max_body_bytes")
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return super().get_route_handler()
        own_request = dependant.request_param_name is None
        request_kwarg: str = REQUEST_KWARG if own_request else str(dependant.request_param_name)
        assert endpoint is not None  # a route's dependant always has its endpoint

        async def call(**values: Any) -> Any:
            request = values.pop(request_kwarg) if own_request else values[request_kwarg]
            values[name] = await json_body(request, model, cap)
            return await endpoint(**values)

        body_field = route.body_field
        route.dependant = dataclasses.replace(dependant, body_params=[], call=call, request_param_name=request_kwarg)
        route.body_field = None
        try:
            return super().get_route_handler()
        finally:
            route.dependant, route.body_field = dependant, body_field


def body_cap(setting: str) -> Callable[[F], F]:
    """Mark an endpoint's JSON body cap: the settings field `setting` (bytes), read per request."""

    def mark(endpoint: F) -> F:
        setattr(endpoint, BODY_CAP_ATTRIBUTE, setting)
        return endpoint

    return mark
