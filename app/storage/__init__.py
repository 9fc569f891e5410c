"""Persistence: the uploaded hands and meshes under the data folder, and the hand catalogue.

    store.py       Store: atomic writes, manifests, the hands/ objects/ staging/ folders; ids; upload caps
    zipsafe.py     unpacking an uploaded zip safely (links, '..', bombs, special files)
    handfiles.py   an uploaded hand's hand.toml tables, the check of a staged upload, loading a committed one
    catalogue.py   HandCatalogue: the one owner of "id -> HandModel" (seed hands and uploads), with its LRU
    sandbox.py     Sandbox: worker processes that parse uploads first, under memory and time limits
    caps.py        structural caps on an upload's bytes (links, joints, tree depth, mesh faces) before parsing
    meshcache.py   MeshCache: the bounded LRU of uploaded meshes and the objects built from them

Imports the core only (tests/core/test_architecture.py checks); the API and the workbench get these
objects from the composition root, `app.main`.
"""

from app.storage.catalogue import MAX_HANDS, HandCatalogue, HandUploader
from app.storage.sandbox import Sandbox, SandboxLimits, SandboxState
from app.storage.store import Store, UploadLimits, default_data_dir

__all__ = [
    "MAX_HANDS",
    "HandCatalogue",
    "HandUploader",
    "Sandbox",
    "SandboxLimits",
    "SandboxState",
    "Store",
    "UploadLimits",
    "default_data_dir",
]
