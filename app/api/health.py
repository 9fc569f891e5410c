"""`GET /api/v1/health`: can the server serve plans now, and which version is it.

The answer is the state of the two compute pools (`app.api.compute.PoolState`): `plans`, the grasp plans'
own lane, and `compute`, every other handler's numerical work (analyses, uploads, job set-up): threads
busy, calls queued, calls stuck past their deadline (native code that never reached a checkpoint), calls
stopped on timeout. `status` is "ok" when work can start at once, "degraded" when some threads of either
pool are stuck or every thread is busy (calls queue). When every thread of a pool is stuck the server cannot
serve that pool's work until they finish: the answer is then 503 with the uniform error body (code
`unavailable`, the pool's numbers in its message), so the docker healthcheck (which wants a 200) sees it.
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
    """A compute pool: the grasp plans' own, or the one of every other handler's numerical work."""

    threads: int = Field(description="threads of the pool (HANDBENCH_PLAN_THREADS or HANDBENCH_COMPUTE_THREADS)")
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
        description="ok: work starts at once; degraded: calls queue or some threads are stuck, in either pool "
        "(every thread of a pool stuck: 503 with the error body instead)"
    )
    version: str = Field(description="handbench version")
    plans: ComputeHealth = Field(description="the grasp plans' pool (HANDBENCH_PLAN_THREADS)")
    compute: ComputeHealth = Field(description="the pool of every other handler's numerical work")
    uploads: SandboxHealth = Field(description="the upload parsers: a crashed parser costs only its process")


def status_of(pool: PoolState) -> Literal["ok", "degraded", "unavailable"]:
    """The health status of a compute pool in state `pool`."""
    if not pool.serving:
        return "unavailable"
    if pool.stuck or pool.running + pool.queued > pool.threads:
        return "degraded"
    return "ok"


_SERVES = {"plans": ("plans", "plan"), "compute": ("analyses and uploads", "compute")}  # pool -> (work, threads)


@router.get("/health", response_model=Health, responses=errors(503))
async def health(api: ApiDep) -> JSONResponse:
    """Report whether the server can serve plans and its other work now (503 when a pool cannot), its version and
    its compute pools."""
    pools = {"plans": api.plans.state(), "compute": api.compute.state()}
    statuses = {name: status_of(pool) for name, pool in pools.items()}
    for name, pool in pools.items():
        if statuses[name] == "unavailable":
            work, threads = _SERVES[name]
            return error_response(
                503,
                "unavailable",
                f"cannot serve {work}: all {pool.threads} {threads} threads are held by calls past their time limit "
                f"(oldest {pool.oldest_s:.1f} s); {pool.queued} calls queued",
                headers={"Retry-After": "5"},
            )
    status: Literal["ok", "degraded"] = "degraded" if "degraded" in statuses.values() else "ok"
    sandbox = SandboxHealth(**api.store.sandbox.state().__dict__)
    body = Health(
        status=status,
        version=__version__,
        plans=ComputeHealth(**pools["plans"].__dict__),
        compute=ComputeHealth(**pools["compute"].__dict__),
        uploads=sandbox,
    )
    return JSONResponse(body.model_dump())
