"""What the routers share: the per-app `Api` state (settings, store, hand catalogue, compute pool, job
registries), built by the composition root (`app.main`) and handed to every handler as one `Annotated` dependency."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Path, Request

from app.api.body import ParserProcess
from app.api.compute import ComputePool
from app.api.jobs import JobRegistry
from app.settings import Settings
from app.storage import HandCatalogue, Store, UploadLimits


@dataclass(frozen=True)
class Api:
    """Everything a handler needs besides its request: one dependency, resolved without a thread hop."""

    settings: Settings
    store: Store
    """The uploads' files (object meshes are read from it directly)."""
    hands: HandCatalogue
    """id -> HandModel for library and uploaded hands (the same catalogue the workbench lists)."""
    compute: ComputePool
    """Every handler's numerical work but the grasp plans: analyses, uploads, job set-up."""
    plans: ComputePool
    """The grasp plans' own lane (`plan_threads`): short CPU-bound calls, never queued behind an upload."""
    parser: ParserProcess
    """Validates JSON bodies over `json_inline_bytes` in a child process (app.api.body)."""
    simulations: JobRegistry
    """The simulation jobs (app.api.simulations): their own threads, budgets and results."""
    designs: JobRegistry
    """The design optimization jobs (app.api.design_optimizations)."""
    searches: JobRegistry
    """The grasp searches (app.api.grasp_searches): their own threads, so a search never stalls a plan."""

    async def run(self, fn, *args):
        """`fn(*args)` on the compute pool, with the time limit (see `ComputePool.run`)."""
        return await self.compute.run(fn, *args)

    async def run_plan(self, fn, *args):
        """`fn(*args)` on the grasp plans' pool, with the same time limit."""
        return await self.plans.run(fn, *args)

    @property
    def limits(self) -> UploadLimits:
        """The store's upload caps from the settings."""
        s = self.settings
        return UploadLimits(
            max_bytes=s.max_upload_bytes,
            max_unzipped_bytes=s.max_unzipped_bytes,
            max_files=s.max_zip_files,
            max_faces=s.max_mesh_faces,
            max_links=s.max_links,
            max_joints=s.max_joints,
            max_tree_depth=s.max_tree_depth,
            max_hand_faces=s.max_hand_mesh_faces,
            max_storage_bytes=s.max_storage_bytes,
            max_uploads=s.max_uploads,
        )


async def get_api(request: Request) -> Api:
    # `async def` though it does not await: FastAPI runs a sync dependency on the thread pool, one hop each.
    return request.app.state.api


ApiDep = Annotated[Api, Depends(get_api)]
HandId = Annotated[str, Path(min_length=1, max_length=200, description="hand id (GET /hands)", examples=["tri9"])]
ObjectId = Annotated[str, Path(min_length=1, max_length=200, description="uploaded mesh id (GET /objects)")]
