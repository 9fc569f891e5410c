"""Nothing is lost: uploads survive a restart, a crash leaves no half hand, concurrent uploads of one id don't clash."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.core.errors import ConflictError
from app.main import create_app
from app.settings import Settings
from app.storage import HandCatalogue, Store, default_data_dir
from tests.api.conftest import API, box_stl, gripper_urdf, upload_hand

ROOT = Path(__file__).resolve().parents[2]


def test_a_restarted_app_finds_the_uploads(tmp_path):
    settings = Settings(data_dir=tmp_path)
    first = TestClient(create_app(settings))
    assert upload_hand(first, gripper_urdf("kept").encode(), "kept.urdf").status_code == 201
    r = first.post(f"{API}/objects", files={"file": ("palm.stl", box_stl())}, data={"id": "palm"})
    assert r.status_code == 201
    second = TestClient(create_app(Settings(data_dir=tmp_path)))  # a new process would do the same
    assert "kept" in [h["id"] for h in second.get(f"{API}/hands").json()["hands"]]
    assert second.get(f"{API}/hands/kept").status_code == 200
    assert second.get(f"{API}/objects/palm").json()["faces"] == 12


def test_layout_on_disk(tmp_path):
    store = Store(tmp_path)
    manifest = store.add_hand(gripper_urdf().encode(), "g.urdf")
    folder = tmp_path / "hands" / manifest["id"]
    assert json.loads((folder / "manifest.json").read_text())["id"] == "gripper"
    assert (folder / manifest["urdf"]).is_file() and manifest["urdf"].startswith("files/")
    assert list((tmp_path / "staging").iterdir()) == []  # nothing left behind


def test_default_data_dir_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("HANDBENCH_DATA_DIR", str(tmp_path / "x"))
    assert default_data_dir() == tmp_path / "x"
    monkeypatch.delenv("HANDBENCH_DATA_DIR")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "xdg"))
    if sys.platform.startswith("linux"):
        assert default_data_dir() == tmp_path / "xdg" / "handbench"


def test_concurrent_uploads_of_one_id_exactly_one_wins(tmp_path):
    store = Store(tmp_path)
    n = 8
    barrier = threading.Barrier(n)
    results: list[object] = [None] * n

    def upload(k: int) -> None:
        data = gripper_urdf("same", effort=1.0 + k).encode()  # different content per contender
        barrier.wait()
        try:
            results[k] = store.add_hand(data, f"same{k}.urdf")
        except ConflictError as exc:
            results[k] = exc

    threads = [threading.Thread(target=upload, args=(k,)) for k in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    winners = [r for r in results if isinstance(r, dict)]
    assert len(winners) == 1 and sum(isinstance(r, ConflictError) for r in results) == n - 1
    stored = store.hand_manifest("same")
    assert stored["sha256"] == winners[0]["sha256"]  # the folder holds the winner's files, whole
    urdf = tmp_path / "hands" / "same" / stored["urdf"]
    assert urdf.read_bytes().decode() == gripper_urdf("same", effort=float(stored["filename"][4:-5]) + 1.0)
    assert HandCatalogue(store).get_hand("same").n_act == 4


def test_concurrent_api_uploads_201_and_409(tmp_path):
    """Two app instances on one data folder (as two workers would be), racing on one id."""
    clients = [TestClient(create_app(Settings(data_dir=tmp_path))) for _ in range(2)]
    barrier = threading.Barrier(2)
    codes = []

    def post(client):
        barrier.wait()
        codes.append(upload_hand(client, gripper_urdf("race").encode(), "race.urdf").status_code)

    threads = [threading.Thread(target=post, args=(c,)) for c in clients]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(codes) == [201, 409]


CRASH = """
import os, sys
import app.storage.store as store
store._fsync_tree = lambda root: os._exit(3)   # die hard right before the commit rename
store.Store(sys.argv[1]).add_hand(open(sys.argv[2], 'rb').read(), 'crash.urdf')
"""


def test_a_crash_mid_upload_leaves_no_half_hand(tmp_path):
    urdf = tmp_path / "crash.urdf"
    urdf.write_text(gripper_urdf("crash"))
    data = tmp_path / "data"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", CRASH, str(data), str(urdf)], env=env, timeout=120)
    assert proc.returncode == 3
    assert list((data / "staging").iterdir())  # the half-written upload is there, in staging only
    assert not (data / "hands" / "crash").exists()
    client = TestClient(create_app(Settings(data_dir=data)))
    assert "crash" not in [h["id"] for h in client.get(f"{API}/hands").json()["hands"]]
    assert upload_hand(client, urdf.read_bytes(), "crash.urdf").status_code == 201  # the id is free
    old = time.time() - 7200
    for leftover in (data / "staging").iterdir():
        os.utime(leftover, (old, old))
    assert Store(data).clean_staging() >= 1 and list((data / "staging").iterdir()) == []


def test_a_failure_before_the_commit_leaves_nothing(tmp_path, monkeypatch):
    store = Store(tmp_path)

    def broken(*args):
        raise OSError("disk full")

    monkeypatch.setattr("app.storage.store.os.rename", broken)
    with pytest.raises(OSError):
        store.add_hand(gripper_urdf().encode(), "g.urdf")
    monkeypatch.undo()
    assert store.hand_manifests() == [] and list((tmp_path / "staging").iterdir()) == []
