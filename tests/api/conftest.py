"""API fixtures: an app on a temporary data folder, a client, small upload files built in memory."""

from __future__ import annotations

import io
import math
import zipfile
from collections.abc import Iterator

import pytest
import trimesh
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings

API = "/api/v1"


@pytest.fixture
def settings(tmp_path) -> Settings:
    return Settings(data_dir=tmp_path / "data")


@pytest.fixture
def client(settings) -> Iterator[TestClient]:
    """A client on the app without its lifespan (no viser): the REST API only; its upload sandbox is closed after."""
    app = create_app(settings)
    yield TestClient(app)
    app.state.api.store.sandbox.close()


def gripper_urdf(name: str = "gripper", *, mesh: str | None = None, effort: float = 2.0) -> str:
    """A two-finger gripper: palm box, two fingers of two revolute joints each, optional mesh on the palm."""
    palm_geometry = f'<mesh filename="{mesh}"/>' if mesh else '<box size="0.06 0.03 0.02"/>'
    links = [f'<link name="palm"><collision><geometry>{palm_geometry}</geometry></collision></link>']
    joints = []
    for side, y in (("index", 0.02), ("thumb", -0.02)):
        parent = "palm"
        for k, part in enumerate(("proximal", "distal")):
            link = f"{side}_{part}"
            links.append(
                f'<link name="{link}"><inertial><origin xyz="0 0 0.02"/><mass value="0.01"/>'
                f'<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>'
                f'<collision><origin xyz="0 0 0.02"/><geometry><box size="0.01 0.01 0.04"/></geometry></collision>'
                f"</link>"
            )
            origin = f"0 {y} 0.01" if k == 0 else "0 0 0.04"
            joints.append(
                f'<joint name="{side}_j{k}" type="revolute"><parent link="{parent}"/><child link="{link}"/>'
                f'<origin xyz="{origin}"/><axis xyz="1 0 0"/>'
                f'<limit lower="-1.5" upper="1.5" effort="{effort}" velocity="1"/></joint>'
            )
            parent = link
        links.append(f'<link name="{side}_tip"/>')
        joints.append(
            f'<joint name="{side}_tip_joint" type="fixed"><parent link="{parent}"/>'
            f'<child link="{side}_tip"/><origin xyz="0 0 0.04"/></joint>'
        )
    return f'<robot name="{name}">' + "".join(links + joints) + "</robot>"


def box_stl(extents=(0.06, 0.03, 0.02)) -> bytes:
    return trimesh.creation.box(extents=extents).export(file_type="stl")


def zip_bytes(members: dict[str, bytes | str], *, symlinks: dict[str, str] | None = None) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
        for name, target in (symlinks or {}).items():
            info = zipfile.ZipInfo(name)
            info.external_attr = 0o120777 << 16
            zf.writestr(info, target)
    return buffer.getvalue()


def upload_hand(client: TestClient, data: bytes, filename: str, **form):
    return client.post(f"{API}/hands", files={"file": (filename, data)}, data=form)


def document_000_body(method: str = "iterative") -> dict:
    """Document 000's example: three contacts on the Ø60 mm sphere's great circle, F0 the whole wrench."""
    contacts = []
    for deg in (30.0, 150.0, 270.0):
        a = math.radians(deg)
        p = [0.03 * math.cos(a), 0.03 * math.sin(a), 0.0]
        contacts.append({"position": p, "normal": [-x / 0.03 for x in p]})
    return {
        "contacts": contacts,
        "object_center": [0.0, 0.0, 0.0],
        "friction": {"mu": 0.3, "margin": 1.2},
        "external_wrench": [0.15, 0.173, 0.3, 0.0, 0.0, 0.0],
        "gravity": [0.0, 0.0, 0.0],
        "method": method,
    }
