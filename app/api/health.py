"""`GET /api/v1/health`: can the server serve plans now, and which version is it.

The answer is the compute pool's state (`app.api.compute.PoolState`): threads busy, calls queued,
calls stuck past their deadline (native code that never reached a checkpoint), calls stopped on
timeout. `status` is "ok" when a plan can start at once, "degraded" when some threads are stuck or
every thread is busy (plans queue). When every thread is stuck the server cannot plan until they
finish: the answer is then 503 with the uniform error body (code `unavailable`, the pool's numbers in
its message), so the docker healthcheck (which wants a 200) sees it.
`uploads` counts what the upload parsers (separate processes) went through: crashes and
kills there never touch the server. It runs on the event loop and reads counters only, so it answers
while the pool is saturated.
"""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from app import __version__
from app.api.compute import PoolState
from app.api.deps import ApiDep
from app.api.errors import error_response
from app.api.errors import responses as errors

router = APIRouter(tags=["health"])


class ComputeHealth(BaseModel):
    """The compute pool that runs every plan and analysis."""

    threads: int = Field(description="threads of the pool (HANDBENCH_COMPUTE_THREADS)")
    running: int = Field(description="calls running now")
    queued: int = Field(description="calls waiting for a thread")
    stuck: int = Field(description="running calls more than a grace period past their time limit")
    oldest_s: float = Field(description="s, age of the oldest running call (0: none)")
    completed: int = Field(description="calls finished since start")
    timed_out: int = Field(description="calls answered 503 because they ran out of time")
    cancelled: int = Field(description="calls stopped at a checkpoint after their time ran out")


class SandboxHealth(BaseModel):
    """The processes that parse uploaded files apart from the server (app.storage.sandbox)."""

    workers: int = Field(description="parsing processes allowed (HANDBENCH_SANDBOX_WORKERS)")
    alive: int = Field(description="parsing processes running now (they start on demand, exit when idle)")
    busy: int = Field(description="parses in progress")
    parses: int = Field(description="parses finished with an answer since start")
    crashes: int = Field(description="parsing processes that died while parsing (a file that crashes its parser)")
    timeouts: int = Field(description="parsing processes killed for taking longer than HANDBENCH_SANDBOX_TIMEOUT")
    over_memory: int = Field(description="parses stopped by the memory limit (HANDBENCH_SANDBOX_MEMORY_MB)")
    cancelled: int = Field(description="parses stopped because their request ran out of time")
    restarts: int = Field(description="parsing processes started to replace a killed or crashed one")


class Health(BaseModel):
    """What the server can do now."""

    status: Literal["ok", "degraded"] = Field(
        description="ok: a plan starts at once; degraded: plans queue or some threads are stuck "
        "(every thread stuck: 503 with the error body instead)"
    )
    version: str = Field(description="handbench version")
    compute: ComputeHealth = Field(description="the compute pool")
    uploads: SandboxHealth = Field(description="the upload parsers: a crashed parser costs only its process")


def status_of(pool: PoolState) -> Literal["ok", "degraded", "unavailable"]:
    """The health status of a compute pool in state `pool`."""
    if not pool.serving:
        return "unavailable"
    if pool.stuck or pool.running + pool.queued > pool.threads:
        return "degraded"
    return "ok"


@router.get("/health", response_model=Health, responses=errors(503))
async def health(api: ApiDep) -> JSONResponse:
    """Report whether the server can serve plans now (503 when it cannot), its version and its compute pool."""
    pool = api.compute.state()
    status = status_of(pool)
    if status == "unavailable":
        return error_response(
            503,
            "unavailable",
            f"cannot serve plans: all {pool.threads} compute threads are held by calls past their time limit "
            f"(oldest {pool.oldest_s:.1f} s); {pool.queued} calls queued",
            headers={"Retry-After": "5"},
        )
    sandbox = SandboxHealth(**api.store.sandbox.state().__dict__)
    body = Health(status=status, version=__version__, compute=ComputeHealth(**pool.__dict__), uploads=sandbox)
    return JSONResponse(body.model_dump())
