"""Issue 11, item 6: 200 upload -> plan -> delete cycles leave the process's memory flat.

Each cycle uploads a hand (a zip of a URDF and a palm mesh) under a new id, reads it (the catalogue
builds its model), plans a grasp with it, deletes it; then uploads an object mesh, plans tri8 around it,
deletes it. Issue 11 measured ~325 MB over 150 cycles before the caches forgot deletions. Reference:
the resident set size after a warm-up of `WARM` cycles vs after all of them (allocator arenas trimmed
before each reading; measured growth ~1 MB, and 24 MB with the hand catalogue made to keep every model),
and the catalogue's own listing, which must hold no deleted id.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.api.conftest import API, box_stl, gripper_urdf, zip_bytes

CYCLES = 200
WARM = 30
BOUND_MB = 10.0  # growth allowed after the warm-up; measured: ~1 MB. A catalogue that keeps every model: 24 MB


def rss_mb() -> float:
    """MB resident, after a collection and (glibc) returning free arenas to the system."""
    gc.collect()
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def _cycle(client: TestClient, k: int, hand_zip: bytes, mesh: bytes, sphere_plan: dict) -> None:
    hand_id, object_id = f"soak{k}", f"soakbox{k}"  # new ids each cycle: a cache that never forgets grows
    r = client.post(f"{API}/hands", files={"file": ("soak.zip", hand_zip)}, data={"id": hand_id})
    assert r.status_code == 201, r.text
    detail = client.get(f"{API}/hands/{hand_id}")
    assert detail.status_code == 200
    plan = sphere_plan | {"hand_id": hand_id, "q": {}, "close_fingers": None}
    plan["object"] = plan["object"] | {"size": [0.012], "pose": {"position": [0.0, 0.0, 0.06]}}
    assert client.post(f"{API}/grasp-plans", json=plan).status_code == 200
    assert client.delete(f"{API}/hands/{hand_id}").status_code == 204
    r = client.post(f"{API}/objects", files={"file": (f"box{k}.stl", mesh)}, data={"id": object_id})
    assert r.status_code == 201, r.text
    obj = {"kind": "mesh", "mesh_id": object_id, "mass": 0.05, "pose": sphere_plan["object"]["pose"]}
    mesh_plan = sphere_plan | {"object": obj}
    assert client.post(f"{API}/grasp-plans", json=mesh_plan).status_code == 200
    assert client.delete(f"{API}/objects/{object_id}").status_code == 204


@pytest.mark.skipif(not Path("/proc/self/status").exists(), reason="needs /proc for the resident set size")
def test_upload_plan_delete_cycles_keep_memory_flat(tmp_path) -> None:
    app = create_app(Settings(data_dir=tmp_path / "data"))
    client = TestClient(app)
    hand_zip = zip_bytes({"soak/soak.urdf": gripper_urdf("soak", mesh="palm.stl"), "soak/palm.stl": box_stl()})
    sphere_plan = client.get(f"{API}/hands/tri8").json()["grasp_presets"][0]["plan"]
    readings = []
    for k in range(CYCLES):
        _cycle(client, k, hand_zip, box_stl((0.04 + 1e-5 * k, 0.03, 0.03)), sphere_plan)
        if k + 1 in (WARM, CYCLES):
            readings.append(rss_mb())
    growth = readings[1] - readings[0]
    print(f"soak: RSS {readings[0]:.1f} MB after {WARM} cycles, {readings[1]:.1f} MB after {CYCLES}")
    assert growth < BOUND_MB, f"memory grew {growth:.1f} MB over {CYCLES - WARM} cycles"
    assert not [i for i in app.state.api.hands.cached_ids() if i.startswith("soak")]
