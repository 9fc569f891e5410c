"""What the routers share: the per-app `Api` state (settings, store, compute pool) as one `Annotated` dependency."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, FastAPI, Path, Request

from app.api.compute import ComputePool
from app.core.store import Store, UploadLimits, default_data_dir, set_default_store
from app.settings import Settings


@dataclass(frozen=True)
class Api:
    """Everything a handler needs besides its request: one dependency, resolved without a thread hop."""

    settings: Settings
    store: Store
    compute: ComputePool

    async def run(self, fn, *args):
        """`fn(*args)` on the compute pool, with the time limit (see `ComputePool.run`)."""
        return await self.compute.run(fn, *args)

    @property
    def limits(self) -> UploadLimits:
        """The store's upload caps from the settings."""
        s = self.settings
        return UploadLimits(s.max_upload_bytes, s.max_unzipped_bytes, s.max_zip_files, s.max_mesh_faces)


def init_api(app: FastAPI, settings: Settings) -> None:
    """Attach the `Api` state to `app.state.api`: the store (uploads under `settings.data_dir`), the compute pool.

    The store also becomes the process's default, so that `app.core.library` (and with it the
    workbench's hand picker) lists the same uploads.
    """
    store = Store(settings.data_dir or default_data_dir())
    store.clean_staging()
    set_default_store(store)
    app.state.api = Api(settings, store, ComputePool(settings.compute_threads, settings.compute_timeout))


async def get_api(request: Request) -> Api:
    # `async def` though it does not await: FastAPI runs a sync dependency on the thread pool, one hop each.
    return request.app.state.api


ApiDep = Annotated[Api, Depends(get_api)]
HandId = Annotated[str, Path(min_length=1, max_length=200, description="hand id (GET /hands)", examples=["tri9"])]
ObjectId = Annotated[str, Path(min_length=1, max_length=200, description="uploaded mesh id (GET /objects)")]
