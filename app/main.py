"""`create_app()`: the one ASGI app on the one public port — REST API, landing page, workbench.

    /api/v1/...     REST API (routers in app/api/); /docs and /openapi.json document it
                    (Swagger UI's assets served by us, from fastapi-offline, under /static-offline-docs)
    /workbench/     the viser client; its websocket is relayed to viser on loopback (app/workbench/relay.py)
    /               the landing page (static/)

viser runs in the same process; FastAPI's lifespan starts it on startup and stops it on shutdown.

This is the composition root: `build_parts` makes the long-lived objects (the store of uploads, the hand
catalogue, the compute pool) once per app, and `create_app` hands them to the API (`app.state.api`,
read by `app.api.deps.ApiDep`) and to the workbench (`Workbench(library=...)`). Nothing below imports
this module (only `app.cli` does), and there is no process-wide default of any of them.
"""

from __future__ import annotations

import gc
import json
import logging
import os
import sys
import threading
import time
import urllib.request
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import uvicorn
from fastapi import FastAPI
from fastapi.middleware.gzip import GZipMiddleware
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from starlette.concurrency import run_in_threadpool

from app import __version__
from app.api import analysis, design_optimizations, grasp_plans, grasp_searches, hands, health, objects, simulations
from app.api.body import ParserProcess
from app.api.compute import ComputePool
from app.api.deps import Api
from app.api.errors import (
    DesignNotFoundError,
    GraspSearchNotFoundError,
    SimulationNotFoundError,
    register_error_handlers,
)
from app.api.jobs import JobRegistry
from app.api.keepalive import KeepAliveRecycleMiddleware
from app.api.limits import BodyLimitMiddleware
from app.api.protocol import JsonErrorHttpToolsProtocol
from app.api.security import SecurityMiddleware, SecurityPolicy, generate_token, token_needed
from app.settings import Settings, get_settings
from app.storage import HandCatalogue, HandUploader, Sandbox, SandboxLimits, Store, default_data_dir
from app.workbench import page, relay, routes
from app.workbench.hands import HandLibrary
from app.workbench.server import Workbench

API_PREFIX = "/api/v1"
log = logging.getLogger(__name__)


def static_dir(settings: Settings) -> Path:
    """The landing page folder: the setting, else `static/` beside the `app` package, else in the cwd."""
    if settings.static_dir is not None:
        return settings.static_dir
    beside_package = Path(__file__).resolve().parent.parent / "static"
    return beside_package if beside_package.is_dir() else Path.cwd() / "static"


def build_store(settings: Settings) -> Store:
    """The uploads under `settings.data_dir` (default: `default_data_dir()`), parsed first in a sandbox."""
    limits = SandboxLimits(settings.sandbox_workers, settings.sandbox_memory_mb, settings.sandbox_timeout)
    return Store(settings.data_dir or default_data_dir(), Sandbox(limits))


def build_catalogue(settings: Settings) -> HandCatalogue:
    """The hand catalogue (seed hands + the uploads of `settings`' data folder), e.g. for `handbench hands`."""
    return HandCatalogue(build_store(settings))


def build_api(settings: Settings) -> Api:
    """The API's long-lived parts: the store (its crash leftovers cleaned), its catalogue, the compute pools, the
    process validating big JSON bodies, the simulation and grasp-search jobs."""
    store = build_store(settings)
    store.clean_staging()
    compute = ComputePool(settings.compute_threads, settings.compute_timeout)
    plans = ComputePool(settings.plan_threads, settings.compute_timeout)
    simulations = JobRegistry("simulation", SimulationNotFoundError)
    designs = JobRegistry("design optimization", DesignNotFoundError, prefix="design", timeout=600.0)
    searches = JobRegistry("grasp search", GraspSearchNotFoundError, prefix="search")
    return Api(settings, store, HandCatalogue(store), compute, plans, ParserProcess(), simulations, designs, searches)


def freeze_heap() -> None:
    """Collect, then move every object alive now (the imported libraries, the app's long-lived parts) to the
    garbage collector's permanent generation, which full collections skip. Measured on 2026-12-21: ~190k tracked
    objects after start-up, a full collection of them 0.4-0.9 s on a 2-core box, once per ~2,000 plan requests,
    pausing every request in flight (the load benchmark's p99); after the freeze a full collection of what is
    left takes 0.3 ms (a hand model adds ~600 tracked objects: its numbers live in Pinocchio's C++). Frozen objects
    are still freed by reference counting; only cycles among them would stay, and the start-up heap lives as long
    as the process."""
    gc.collect()
    gc.freeze()


def create_app(settings: Settings | None = None, *, library: HandLibrary | None = None) -> FastAPI:
    """Build the app and its parts. The workbench lists the API's hand catalogue, unless `library` replaces it
    (tests give the workbench a tiny one; the REST API keeps the catalogue)."""
    settings = settings or get_settings()
    if token_needed(settings) and not settings.token:  # never open on a non-loopback bind, even if not from serve()
        settings = settings.model_copy(update={"token": generate_token()})
        log.warning("bound to %s without HANDBENCH_TOKEN: generated the token %s", settings.host, settings.token)
    parts = build_api(settings)
    workbench_library: HandLibrary = library if library is not None else parts.hands
    # a tab adds hands to the catalogue it lists, under the API's caps (none for a test's own library)
    workbench_uploads = HandUploader(parts.hands, parts.limits) if library is None else None

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        scenes = parts.store.root / "scenes"  # shared scene links, beside the uploads
        workbench = Workbench(
            settings.hand,
            library=workbench_library,
            viser_port=settings.viser_port,
            scenes_dir=scenes,
            uploads=workbench_uploads,
        )
        await run_in_threadpool(workbench.start)
        app.state.workbench = workbench
        parts.store.sandbox.warm()  # a parsing process ready before the first upload
        parts.parser.warm()  # and one for the first big JSON body
        if settings.freeze_heap:
            freeze_heap()
        sys.setswitchinterval(settings.gil_switch_interval)  # the loop's wait for the GIL (see the setting)
        try:
            yield
        finally:
            app.state.workbench = None
            await run_in_threadpool(workbench.stop)
            parts.store.sandbox.close()
            parts.parser.shutdown()
            parts.compute.shutdown()
            parts.plans.shutdown()
            parts.simulations.shutdown()
            parts.designs.shutdown()
            parts.searches.shutdown()

    app = FastAPIOffline(  # /docs loads Swagger UI from this server (offline, the docker demo)
        redoc_url=None,  # ReDoc's page still fetches its logo from a CDN: not served
        title="handbench",
        version=__version__,
        summary="Kinematics, contacts and grasp forces of dexterous robotic hands.",
        lifespan=lifespan,
    )
    app.state.settings = settings
    app.state.api = parts
    app.state.workbench_library = workbench_library
    app.state.workbench = None
    app.add_middleware(GZipMiddleware, minimum_size=1024, compresslevel=5)  # 9 (the default) costs ~4x the CPU
    app.add_middleware(
        BodyLimitMiddleware,
        max_body_bytes=settings.max_body_bytes,
        max_upload_bytes=settings.max_upload_bytes,
        upload_paths=(f"{API_PREFIX}/hands", f"{API_PREFIX}/objects"),
    )
    app.add_middleware(KeepAliveRecycleMiddleware, every=settings.keepalive_requests)
    app.state.security = SecurityPolicy.from_settings(settings)
    app.add_middleware(SecurityMiddleware, policy=app.state.security)  # outermost: refusals cost nothing else
    register_error_handlers(app)
    app.include_router(health.router, prefix=API_PREFIX)
    # the hot route first: matched in order
    for api in (grasp_plans, hands, analysis, objects, simulations, design_optimizations, grasp_searches):
        app.include_router(api.router, prefix=API_PREFIX)
    app.include_router(routes.router, prefix=API_PREFIX)
    app.include_router(relay.router)  # the websocket route must come before the /workbench mount
    app.include_router(page.router)  # the page with its tab-key script, before the mount too
    app.mount(relay.PREFIX, relay.client_files(), name="workbench")
    app.mount("/", StaticFiles(directory=static_dir(settings), html=True), name="landing")
    return app


UVICORN_OPTIONS: dict[str, object] = {
    "http": JsonErrorHttpToolsProtocol,  # uvicorn's own 400s in the uniform error body (app/api/protocol.py)
    "ws_max_size": relay.MAX_MESSAGE_BYTES,
    "ws_per_message_deflate": False,  # viser's frames are compact msgpack; deflate only costs CPU
    "timeout_graceful_shutdown": 5,
    "log_level": "info",
}


def uvicorn_config(app: FastAPI, host: str, port: int) -> uvicorn.Config:
    """The uvicorn settings the relay needs, shared by `handbench serve` and the tests."""
    return uvicorn.Config(app, host=host, port=port, **UVICORN_OPTIONS)  # type: ignore[arg-type]


def public_url(host: str, port: int) -> str:
    """The base URL a user opens for a server bound to `host:port` (any-address binds: this machine's loopback)."""
    shown = "localhost" if host in ("0.0.0.0", "::", "") else (f"[{host}]" if ":" in host else host)
    return f"http://{shown}:{port}"


def announce_when_ready(
    host: str, port: int, *, token: str | None = None, timeout_s: float = 120.0
) -> threading.Thread:
    """Print the one URL to open once the server answers its health check, after uvicorn's own lines.

    A daemon thread polls `GET /api/v1/health` on loopback (the supervisor's, for several workers), so the
    line comes last whatever the number of workers; it says nothing if the server never comes up. With a
    `token`, the workbench URL carries it (`?token=...`, as Jupyter prints it): opening it sets the cookie."""
    base = public_url(host, port)
    query = f"?token={token}" if token else ""
    probe = f"http://127.0.0.1:{port}" if host in ("0.0.0.0", "::", "") else base

    def run() -> None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            try:
                with urllib.request.urlopen(f"{probe}{API_PREFIX}/health", timeout=2) as response:
                    if response.status == 200:
                        break
            except OSError:
                time.sleep(0.2)
        else:
            return
        sys.stdout.write(
            f"\nhandbench is ready: open {base}/workbench/{query} in your browser\n"
            f"  (landing page {base}/{query} · API documentation {base}/docs)\n"
            + (f"  API clients send the header 'Authorization: Bearer {token}'\n" if token else "")
        )
        sys.stdout.flush()

    thread = threading.Thread(target=run, name="announce", daemon=True)
    thread.start()
    return thread


def serve(settings: Settings, workers: int = 1) -> None:
    """Run the app on `settings.host:settings.port` until interrupted.

    With `workers` > 1, uvicorn's supervisor starts that many processes on the one port, each building
    its own app from the environment, so `settings` are exported as HANDBENCH_* variables first. Each
    process has its own compute pool and workbench (a browser tab lives in the process that took its
    websocket); they share the data folder, whose writes are atomic.

    In token mode (a non-loopback bind, or HANDBENCH_TOKEN set) a missing token is generated here, before
    any worker starts, so every worker gets the same one (exported as HANDBENCH_TOKEN), and printed in the URL.
    """
    if token_needed(settings) and not settings.token:
        settings = settings.model_copy(update={"token": generate_token()})
    announce_when_ready(settings.host, settings.port, token=settings.token)
    if workers <= 1:
        uvicorn.Server(uvicorn_config(create_app(settings), settings.host, settings.port)).run()
        return
    for name, value in settings.model_dump(exclude_none=True).items():
        os.environ[f"HANDBENCH_{name.upper()}"] = json.dumps(value) if isinstance(value, list) else str(value)
    uvicorn.run(
        "app.main:create_app",
        factory=True,
        workers=workers,
        host=settings.host,
        port=settings.port,
        **UVICORN_OPTIONS,  # type: ignore[arg-type]
    )
