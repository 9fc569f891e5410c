"""Hostile uploads (issue 11): every attack gets a 4xx/5xx with the uniform error body, nothing is committed,
and the server still plans a library hand's grasp afterwards. Every file is generated here.

The crash case runs against a real server process (`python -m app.cli serve`): a 5,000-link chain URDF,
which segfaults Pinocchio's URDF parser, is refused by the link cap; with the caps raised it reaches the
parser in the sandbox, which crashes there, and the same server process goes on planning.
"""

from __future__ import annotations

import io
import os
import socket
import struct
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import httpx
import pytest
import trimesh
from fastapi.testclient import TestClient

from app.core.budget import Budget, within
from app.core.errors import WorkCancelledError
from app.core.objects import header_counts
from app.main import create_app
from app.settings import Settings
from app.storage import Sandbox, SandboxLimits, Store
from app.storage.caps import urdf_shape
from app.storage.handfiles import hand_facts
from tests.api.conftest import API, box_stl, gripper_urdf, zip_bytes

REPO = Path(__file__).resolve().parents[2]


# ---- generated files ---------------------------------------------------------------------------------
def chain_urdf(n: int) -> str:
    """A serial chain of `n` revolute joints (n + 1 links), 1 cm apart."""
    inertial = (
        '<inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>'
    )
    links = "".join(f'<link name="l{i}">{inertial}</link>' for i in range(n + 1))
    joints = "".join(
        f'<joint name="j{i}" type="revolute"><parent link="l{i}"/><child link="l{i + 1}"/>'
        f'<origin xyz="0 0 0.01"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
        for i in range(n)
    )
    return f'<robot name="chain">{links}{joints}</robot>'


def raw_zip(members: list[tuple[str, bytes]]) -> bytes:
    """A zip with members in this order (zip_bytes takes a dict: no duplicates, no order control)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, data in members:
            zf.writestr(name, data)
    return buf.getvalue()


def lying_glb(faces: int) -> bytes:
    """A GLB whose JSON chunk declares a triangle list of `faces` faces over a 36-byte buffer."""
    doc = (
        '{"asset":{"version":"2.0"},"buffers":[{"byteLength":36}],'
        '"bufferViews":[{"buffer":0,"byteLength":36}],'
        f'"accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3"}},'
        f'{{"bufferView":0,"componentType":5125,"count":{3 * faces},"type":"SCALAR"}}],'
        '"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":1}]}],"nodes":[{"mesh":0}]}'
    ).encode()
    doc += b" " * (-len(doc) % 4)
    body = b"\0" * 36
    chunks = struct.pack("<II", len(doc), 0x4E4F534A) + doc + struct.pack("<II", len(body), 0x004E4942) + body
    return b"glTF" + struct.pack("<II", 2, 12 + len(chunks)) + chunks


def lying_stl(faces: int) -> bytes:
    """A binary STL header declaring `faces` triangles, followed by one."""
    return b"\0" * 80 + struct.pack("<I", faces) + b"\0" * 50


# ---- helpers ------------------------------------------------------------------------------------------
def post_hand(client, data: bytes | str, filename: str, **form) -> httpx.Response:
    data = data.encode() if isinstance(data, str) else data
    return client.post(f"{API}/hands", files={"file": (filename, data)}, data=form)


def post_object(client, data: bytes, filename: str, **form) -> httpx.Response:
    return client.post(f"{API}/objects", files={"file": (filename, data)}, data=form)


def assert_error(r: httpx.Response, status: int, code: str, *words: str) -> dict:
    """The status, the uniform body `{"error": {"code", "message", "field"}}`, and words of the message."""
    assert r.status_code == status, r.text
    body = r.json()
    assert set(body) == {"error"} and set(body["error"]) == {"code", "message", "field"}
    assert body["error"]["code"] == code, body
    for word in words:
        assert word in body["error"]["message"], (word, body)
    return body["error"]


def still_plans(client) -> None:
    """The library hand tri8's first grasp preset (its plan request, from GET /hands/tri8) still plans."""
    preset = client.get(f"{API}/hands/tri8").json()["grasp_presets"][0]
    r = client.post(f"{API}/grasp-plans", json=preset["plan"])
    assert r.status_code == 200, r.text
    assert len(r.json()["contacts"]) >= 2


def uploads(client) -> list[str]:
    hands = [h["id"] for h in client.get(f"{API}/hands").json()["hands"] if h["origin"] == "upload"]
    objects = [o["id"] for o in client.get(f"{API}/objects").json()["objects"] if o["origin"] == "upload"]
    return hands + objects


@pytest.fixture
def client(tmp_path):
    app = create_app(Settings(data_dir=tmp_path / "data"))
    yield TestClient(app)
    app.state.api.store.sandbox.close()


def client_with(tmp_path, **settings) -> TestClient:
    return TestClient(create_app(Settings(data_dir=tmp_path / "data", **settings)))


# ---- structural caps before parsing --------------------------------------------------------------------
def test_the_shape_scan_counts_what_the_parser_reads():
    text = gripper_urdf().encode()
    shape = urdf_shape(text)
    from app.core.urdf import parse_urdf

    doc = parse_urdf(text)
    # independent reference: the parsed document; depth by walking its joints from each leaf
    parent = {j.child: j.parent for j in doc.joints}

    def depth(link: str) -> int:
        return 1 if link not in parent else 1 + depth(parent[link])

    assert (shape.links, shape.joints) == (len(doc.links), len(doc.joints))
    assert shape.depth == max(depth(link) for link in doc.links) == 4  # palm, proximal, distal, tip
    assert urdf_shape(chain_urdf(100).encode()).depth == 101
    n = 20_000  # a cycle l0 -> l1 -> ... -> l0: the walk ends where it closes, once per link
    cycle = "".join(f'<joint name="j{i}"><parent link="l{i}"/><child link="l{(i + 1) % n}"/></joint>' for i in range(n))
    started = time.monotonic()
    assert urdf_shape(cycle.encode()).depth <= n + 1
    assert time.monotonic() - started < 2.0  # linear, not a walk per link


@pytest.mark.parametrize("ext", ["stl", "obj", "ply", "glb"])
def test_header_counts_match_what_trimesh_reads(ext):
    mesh = trimesh.creation.icosphere(subdivisions=3)
    data = mesh.export(file_type=ext)
    data = data.encode() if isinstance(data, str) else data
    loaded = trimesh.load(io.BytesIO(data), file_type=ext, force="mesh", process=False)
    faces, vertices = header_counts(data, ext)
    assert faces == len(loaded.faces) == 1280
    assert vertices == len(loaded.vertices)  # STL stores 3 vertices per face, unmerged


def test_header_counts_of_text_formats():
    mesh = trimesh.creation.icosphere(subdivisions=2)
    ascii_stl = trimesh.exchange.stl.export_stl_ascii(mesh).encode()
    assert header_counts(ascii_stl, "stl")[0] == len(trimesh.load(io.BytesIO(ascii_stl), file_type="stl").faces)
    ascii_ply = mesh.export(file_type="ply", encoding="ascii")
    assert header_counts(ascii_ply, "ply") == (len(mesh.faces), len(mesh.vertices))
    assert header_counts(b"garbage", "glb") is None and header_counts(b"ply\nformat", "ply") is None


@pytest.mark.parametrize(
    ("settings", "text", "setting"),
    [
        ({}, chain_urdf(600), "HANDBENCH_MAX_LINKS"),  # 601 links
        ({"max_joints": 5}, gripper_urdf(), "HANDBENCH_MAX_JOINTS"),  # 6 joints
        ({}, chain_urdf(100), "HANDBENCH_MAX_TREE_DEPTH"),  # 101 links deep, under the link cap
    ],
)
def test_urdf_over_a_structural_cap_is_413_naming_the_setting(tmp_path, settings, text, setting):
    client = client_with(tmp_path, **settings)
    assert_error(post_hand(client, text, "h.urdf"), 413, "payload_too_large", setting, "cap")
    assert_error(post_hand(client, zip_bytes({"h/h.urdf": text}), "h.zip"), 413, "payload_too_large", setting)
    assert uploads(client) == []
    still_plans(client)


def test_lying_mesh_headers_are_refused_before_parsing(client):
    # 5M faces declared in a few hundred bytes: trimesh is never asked to read them
    assert_error(post_object(client, lying_glb(5_000_000), "big.glb"), 422, "invalid_mesh", "5000000", "cap")
    assert_error(post_object(client, lying_stl(10**9), "big.stl"), 422, "invalid_mesh", "HANDBENCH_MAX_MESH_FACES")
    assert uploads(client) == []
    still_plans(client)


def test_the_meshes_of_a_hand_zip_are_capped_together(tmp_path):
    client = client_with(tmp_path, max_hand_mesh_faces=2000)
    sphere = trimesh.creation.icosphere(subdivisions=3).export(file_type="stl")  # 1280 faces each
    one = {"g.urdf": gripper_urdf(mesh="a.stl"), "a.stl": sphere}
    assert post_hand(client, zip_bytes(one), "one.zip", id="one").status_code == 201  # 1280 <= 2000
    two = {"g.urdf": gripper_urdf(mesh="a.stl"), "a.stl": sphere, "b.stl": sphere}  # 2560 together
    assert_error(post_hand(client, zip_bytes(two), "two.zip", id="two"), 422, "invalid_mesh", "2560", "HAND_MESH")
    assert uploads(client) == ["one"]
    still_plans(client)


# ---- zip shapes: no 500 ----------------------------------------------------------------------------------
DEEP = "/".join(["d"] * 1500)
ZIP_SHAPES = {
    "1500 nested folders": raw_zip([(DEEP + "/h.urdf", gripper_urdf().encode())]),
    "1500 nested folder entries": raw_zip(
        [("/".join(["d"] * k) + "/", b"") for k in range(1, 1501)] + [("h.urdf", gripper_urdf().encode())]
    ),
    "a 300-byte path part": raw_zip([("a" * 300 + ".urdf", gripper_urdf().encode()), ("b.txt", b"x")]),
    "a 5000-byte path": raw_zip([("/".join(["p" * 200] * 25) + "/h.urdf", gripper_urdf().encode())]),
    "file x, then folder x/": raw_zip([("x", b"1"), ("x/h.urdf", gripper_urdf().encode())]),
    "folder x/, then file x": raw_zip([("x/h.urdf", gripper_urdf().encode()), ("x", b"1")]),
}


@pytest.mark.parametrize("shape", list(ZIP_SHAPES))
def test_zip_shapes_are_4xx_with_the_uniform_body(client, shape):
    r = post_hand(client, ZIP_SHAPES[shape], "h.zip")
    assert 400 <= r.status_code < 500, r.text
    assert_error(r, r.status_code, r.json()["error"]["code"], "zip member")
    assert r.json()["error"]["code"] in ("payload_too_large", "invalid_input")
    assert uploads(client) == []
    still_plans(client)


# ---- absurd values -----------------------------------------------------------------------------------------
ABSURD = {
    "origin": ('<origin xyz="0 0.02 0.01"/>', '<origin xyz="0 1e308 0.01"/>', "joint 'index_j0' origin xyz"),
    "limit": ('lower="-1.5" upper="1.5" effort="2.0"', 'lower="-1.5" upper="1e308" effort="2.0"', "index_j0"),
    "effort": ('effort="2.0"', 'effort="1e308"', "effort"),
    "mass": ('<mass value="0.01"/>', '<mass value="1e308"/>', "mass"),
    "inertia": ('ixx="1e-6"', 'ixx="1e308"', "inertia"),
    "negative mass": ('<mass value="0.01"/>', '<mass value="-0.01"/>', "negative mass"),
}


@pytest.mark.parametrize("where", list(ABSURD))
def test_absurd_urdf_values_are_refused_naming_where(client, where):
    old, new, words = ABSURD[where]
    text = gripper_urdf()
    assert old in text
    error = assert_error(post_hand(client, text.replace(old, new, 1), "g.urdf"), 422, "invalid_urdf", words)
    assert "index_" in error["message"]  # the first finger's joint or link is named
    assert uploads(client) == []
    still_plans(client)


def test_a_negative_principal_inertia_is_flagged_not_silent(client):
    text = gripper_urdf().replace('ixx="1e-6"', 'ixx="-1e-7"', 1)
    r = post_hand(client, text, "g.urdf")
    assert r.status_code == 201, r.text
    [flag] = [f for f in r.json()["flags"] if f["kind"] == "inertia"]
    assert flag["link"] == "index_proximal" and "negative" in flag["message"]


@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "1e308", "0.5"])
def test_non_finite_or_absurd_hand_toml_numbers_are_refused(client, value):
    toml = f'title = "g"\n[[joints]]\nname = "index_j0"\ntorque_limit = {value}\n'
    r = post_hand(client, zip_bytes({"g.urdf": gripper_urdf(), "hand.toml": toml}), "g.zip")
    if value == "0.5":  # the same file with a sane number is taken, so the refusals are the number's
        assert r.status_code == 201, r.text
        return
    error = assert_error(r, 422, "invalid_urdf", "hand.toml joints[0].torque_limit")
    assert error["field"] == "hand.toml:joints[0].torque_limit"
    assert uploads(client) == []
    still_plans(client)


# ---- quota ----------------------------------------------------------------------------------------------
def test_the_storage_quota_is_507(tmp_path):
    urdf = gripper_urdf().encode()
    client = client_with(tmp_path, max_storage_bytes=len(urdf) + len(box_stl()) + 10)
    assert post_hand(client, urdf, "g.urdf").status_code == 201
    assert post_object(client, box_stl(), "a.stl", id="a").status_code == 201
    error = assert_error(post_object(client, box_stl(), "b.stl", id="b"), 507, "insufficient_storage")
    assert "HANDBENCH_MAX_STORAGE_BYTES" in error["message"]
    assert client.delete(f"{API}/objects/a").status_code == 204  # deleting frees the quota
    assert post_object(client, box_stl(), "b.stl", id="b").status_code == 201
    still_plans(client)


def test_the_upload_count_cap_is_507(tmp_path):
    client = client_with(tmp_path, max_uploads=2)
    assert post_object(client, box_stl(), "a.stl", id="a").status_code == 201
    assert post_hand(client, gripper_urdf(), "g.urdf").status_code == 201
    assert_error(post_object(client, box_stl(), "b.stl", id="b"), 507, "insufficient_storage", "HANDBENCH_MAX_UPLOADS")
    assert sorted(uploads(client)) == ["a", "gripper"]


def test_usage_counts_a_zip_unpacked(tmp_path):
    store = Store(tmp_path)
    padding = b"x" * 100_000
    data = zip_bytes({"g.urdf": gripper_urdf(), "notes.txt": padding})  # compresses to a few hundred bytes
    manifest = store.add_hand(data, "g.zip")
    assert manifest["stored_bytes"] == len(gripper_urdf()) + len(padding) > 50 * len(data)
    assert store.usage() == (manifest["stored_bytes"], 1)
    store.sandbox.close()


# ---- an upload answered with an error is never committed ------------------------------------------------
class SlowParse:
    """Stands in for the sandbox: parses in-process (the real `hand_facts`) after a delay, ignoring budgets,
    so only the store's own checkpoint can stop the commit."""

    def __init__(self, delay_s: float):
        self.delay_s = delay_s

    def check_hand(self, urdf: Path, files: Path) -> dict:
        time.sleep(self.delay_s)
        return hand_facts(urdf, files)


def test_an_upload_whose_budget_ran_out_is_not_committed(tmp_path):
    store = Store(tmp_path, SlowParse(0.4))  # type: ignore[arg-type]
    with within(Budget(0.2)), pytest.raises(WorkCancelledError):
        store.add_hand(gripper_urdf().encode(), "g.urdf")
    assert store.hand_manifests() == [] and list(store.staging_dir.iterdir()) == []
    store.sandbox = SlowParse(0.0)  # type: ignore[assignment]
    assert store.add_hand(gripper_urdf().encode(), "g.urdf")["id"] == "gripper"  # the id is free


def test_a_503_upload_is_not_listed_and_its_retry_is_not_a_409(tmp_path):
    app = create_app(Settings(data_dir=tmp_path / "data", compute_timeout=1.0))
    client = TestClient(app)
    store = app.state.api.store
    store.sandbox = Sandbox(SandboxLimits(workers=1, timeout_s=20.0), test_hooks=True, test_delay_s=3.0)
    store.sandbox.call("pid", delay_s=0.01)  # a warm worker: the delay below is the parse's only wait
    started = time.monotonic()
    r = post_hand(client, gripper_urdf(), "g.urdf")
    assert_error(r, 503, "timeout")
    assert time.monotonic() - started < 2.5  # answered at the budget, not after the slow parse
    time.sleep(3.0)  # past the moment the slow parse would have finished
    assert uploads(client) == [] and store.hand_manifests() == []
    state = store.sandbox.state()
    assert (state.cancelled, state.busy, state.parses) == (1, 0, 1)  # the slow parse was killed, not waited for
    store.sandbox.close()
    store.sandbox = Sandbox(SandboxLimits(workers=1))
    assert post_hand(client, gripper_urdf(), "g.urdf").status_code == 201
    still_plans(client)
    store.sandbox.close()


# ---- caches forget deleted uploads -----------------------------------------------------------------------
def test_upload_plan_delete_cycles_leave_no_cache_entries(client):
    store = client.app.state.api.store
    ball = trimesh.creation.icosphere(subdivisions=2, radius=0.03).export(file_type="stl")
    preset = client.get(f"{API}/hands/tri8").json()["grasp_presets"][0]["plan"]
    for k in range(50):
        oid = f"ball-{k}"
        assert post_object(client, ball, "ball.stl", id=oid).status_code == 201
        body = preset | {"object": {"kind": "mesh", "mesh_id": oid, "mass": 0.04, "pose": preset["object"]["pose"]}}
        assert client.post(f"{API}/grasp-plans", json=body).status_code == 200
        assert {key[0] for key in store.meshes.entries()} == {oid}  # the mesh and the object built from it
        assert client.delete(f"{API}/objects/{oid}").status_code == 204
        assert store.meshes.entries() == [] and store.meshes.faces == 0
    assert store.usage() == (0, 0)


def test_the_mesh_cache_is_bounded_by_faces(tmp_path):
    from app.storage.meshcache import MeshCache

    cache = MeshCache(max_entries=100, max_faces=1000)
    for k in range(10):
        cache.get((f"m{k}", "r", ()), lambda: object(), 300)
    assert [key[0] for key in cache.entries()] == ["m7", "m8", "m9"] and cache.faces == 900  # LRU order, oldest out


# ---- the crash, against a real server process --------------------------------------------------------------
def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def server_process(tmp_path):
    """`python -m app.cli serve` in its own process, with the URDF caps raised so a 5,000-link chain reaches
    the parser; yields (base URL, process)."""
    port = _free_port()
    env = os.environ | {
        "HANDBENCH_DATA_DIR": str(tmp_path / "data"),
        "HANDBENCH_MAX_LINKS": "10000",
        "HANDBENCH_MAX_JOINTS": "10000",
        "HANDBENCH_MAX_TREE_DEPTH": "10000",
        "HANDBENCH_SANDBOX_TIMEOUT": "120",
        "HANDBENCH_COMPUTE_TIMEOUT": "120",
        "PYTHONPATH": str(REPO),
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "app.cli", "serve", "--port", str(port)],
        cwd=REPO,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                if httpx.get(f"{url}{API}/health", timeout=2).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            assert process.poll() is None and time.monotonic() < deadline, "the server did not start"
            time.sleep(0.2)
        yield url, process
    finally:
        process.terminate()
        try:
            process.wait(15)
        except subprocess.TimeoutExpired:
            process.kill()


def test_a_urdf_that_crashes_the_parser_leaves_the_live_server_planning(server_process):
    url, process = server_process
    with httpx.Client(base_url=url, timeout=180) as http:
        data = chain_urdf(5000).encode()
        r = http.post(f"{API}/hands", files={"file": ("chain.urdf", data)})
        error = assert_error(r, 422, "invalid_urdf", "could not be parsed safely", "crashed (signal SIGSEGV)")
        assert error["field"] is None
        assert process.poll() is None  # the server process is alive
        health = http.get(f"{API}/health")
        assert health.status_code == 200 and health.json()["status"] == "ok"
        assert health.json()["uploads"]["crashes"] == 1  # health tells what happened, in its own process
        still_plans(http)
        assert uploads(http) == []
        assert post_hand(http, gripper_urdf(), "g.urdf").status_code == 201  # the replaced worker parses


def test_the_link_cap_refuses_the_chain_before_any_parser(client):
    started = time.monotonic()
    assert_error(post_hand(client, chain_urdf(5000), "chain.urdf"), 413, "payload_too_large", "HANDBENCH_MAX_LINKS")
    assert time.monotonic() - started < 2.0  # a byte scan, not a parse
    assert client.app.state.api.store.sandbox.state().parses == 0  # the sandbox never saw it
    still_plans(client)
