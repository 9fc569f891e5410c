"""Where scenes are kept between page loads: shared scenes by id, and each tab's latest scene.

- `SharedScenes`: the "Share link" button stores the tab's scene and gets an id; `/workbench/?scene=<id>`
  opens it. The id is the first 16 hex digits of the SHA-256 of the scene file, so sharing the same
  scene twice gives the same link. Kept as `<folder>/<id>.json` (written atomically; the data folder,
  so links survive a restart and every worker reads them), at most `MAX_SHARED` files (the oldest go).
- `TabScenes`: each tab's scene after every pass, by the tab's key (the page makes one per tab and
  keeps it in its URL, `app.workbench.page`), so a reload shows the same state. In memory, per worker
  process, the `MAX_TABS` most recent.
"""

from __future__ import annotations

import hashlib
import os
import re
import tempfile
import threading
from collections import OrderedDict
from pathlib import Path

from app.core.errors import InvalidInputError
from app.workbench import scene_file
from app.workbench.scene_file import Scene

MAX_SHARED = 10_000
MAX_TABS = 1_000
SCENE_ID = re.compile(r"^[0-9a-f]{16}$")


class SharedScenes:
    def __init__(self, folder: Path | None):
        self._folder = folder
        self._memory: OrderedDict[str, bytes] = OrderedDict()  # without a folder (tests)
        self._lock = threading.Lock()

    def put(self, scene: Scene) -> str:
        """Store `scene`; its id."""
        data = scene_file.dumps(scene)
        scene_id = hashlib.sha256(data).hexdigest()[:16]
        with self._lock:
            if self._folder is None:
                self._memory[scene_id] = data
                while len(self._memory) > MAX_SHARED:
                    self._memory.popitem(last=False)
                return scene_id
            self._folder.mkdir(parents=True, exist_ok=True)
            target = self._folder / f"{scene_id}.json"
            if not target.exists():
                fd, tmp = tempfile.mkstemp(dir=self._folder, suffix=".tmp")
                with os.fdopen(fd, "wb") as f:
                    f.write(data)
                os.replace(tmp, target)
                self._forget_oldest()
        return scene_id

    def get(self, scene_id: str) -> Scene:
        """The scene `scene_id`; InvalidInputError if the id is malformed or unknown (field scene)."""
        if not SCENE_ID.match(scene_id):
            raise InvalidInputError(f"scene id {scene_id!r} is not one: 16 hex digits expected", field="scene")
        with self._lock:
            if self._folder is None:
                data = self._memory.get(scene_id)
            else:
                path = self._folder / f"{scene_id}.json"
                data = path.read_bytes() if path.is_file() else None
        if data is None:
            raise InvalidInputError(
                f"no shared scene {scene_id!r} on this server (never shared, or forgotten)", field="scene"
            )
        return scene_file.loads(data)

    def _forget_oldest(self) -> None:
        assert self._folder is not None
        files = sorted(self._folder.glob("*.json"), key=lambda p: p.stat().st_mtime)
        for old in files[: max(0, len(files) - MAX_SHARED)]:
            old.unlink(missing_ok=True)


class TabScenes:
    """The latest scene of each tab key (bounded, least recent forgotten)."""

    def __init__(self, capacity: int = MAX_TABS):
        self._scenes: OrderedDict[str, Scene] = OrderedDict()
        self._capacity = capacity
        self._lock = threading.Lock()

    def put(self, key: str, scene: Scene) -> None:
        with self._lock:
            self._scenes[key] = scene
            self._scenes.move_to_end(key)
            while len(self._scenes) > self._capacity:
                self._scenes.popitem(last=False)

    def get(self, key: str) -> Scene | None:
        with self._lock:
            return self._scenes.get(key)
