"""An upload checked before it is added (the workbench's "Upload a hand", issue 13): the same caps, sandboxed
parse and errors as `add_hand`, nothing kept, and the report `handbench check` prints for the same files."""

from __future__ import annotations

import io
import zipfile

import pytest

from app.core.errors import PayloadTooLargeError, UrdfError
from app.core.hand import load_hand
from app.core.report import describe
from app.storage import HandCatalogue, HandUploader, Store, UploadLimits
from app.storage.handfiles import hand_tables
from tests.api.conftest import gripper_urdf

TOML = 'title = "Two-finger gripper"\n'


def gripper_zip() -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as z:
        z.writestr("grip/grip.urdf", gripper_urdf("grip"))
        z.writestr("grip/hand.toml", TOML)
    return buffer.getvalue()


@pytest.fixture
def catalogue(tmp_path) -> HandCatalogue:
    c = HandCatalogue(Store(tmp_path / "data"))
    yield c
    c.store.sandbox.close()


def test_the_preview_is_the_check_report_and_keeps_nothing(catalogue, tmp_path) -> None:
    before = [e.id for e in catalogue.list_hands()]
    preview = catalogue.preview_hand(gripper_zip(), "grip.zip")
    assert preview["id"] == "grip" and preview["id_taken"] == "" and preview["title"] == "Two-finger gripper"
    assert [e.id for e in catalogue.list_hands()] == before, "nothing added"
    assert not any(catalogue.store.staging_dir.iterdir()), "nothing left in staging"

    # the reference: the CLI's report of the same files, loaded in this process (no sandbox, no store)
    folder = tmp_path / "unpacked"
    with zipfile.ZipFile(io.BytesIO(gripper_zip())) as z:
        z.extractall(folder)
    urdf = folder / "grip" / "grip.urdf"
    tables, _ = hand_tables(urdf, urdf.parent)
    printed = describe(load_hand(urdf, metadata=tables)).split("\n")
    shown = preview["report"].split("\n")
    assert shown[:2] == ["hand: grip — Two-finger gripper", "source: upload: grip.zip"]
    assert printed[0].endswith("— Two-finger gripper")
    assert shown[2:-2] == printed[2:], "joints, fingers, thumb, closing directions, problems, flags"
    assert shown[-2:] == ["", "hand.toml: hand.toml"]

    added = catalogue.add_hand(gripper_zip(), "grip.zip")  # then added: the same id, and it is listed
    assert added["id"] == "grip" and [e.id for e in catalogue.list_hands()] == [*before, "grip"]
    again = catalogue.preview_hand(gripper_zip(), "grip.zip")
    assert again["id_taken"] == "hand id 'grip' is already taken (by the uploads); choose another id"
    library = catalogue.preview_hand(gripper_zip(), "grip.zip", "tri8")
    assert library["id_taken"] == "hand id 'tri8' is already taken (by the library); choose another id"


def test_the_preview_refuses_what_add_hand_refuses_with_the_same_message(catalogue) -> None:
    uploader = HandUploader(catalogue, UploadLimits(max_bytes=2_000))
    cases = [(b"<robot name='x'><link name='a'></robot", "broken.urdf"), (gripper_zip() * 3, "big.zip")]
    for data, name in cases:
        with pytest.raises((UrdfError, PayloadTooLargeError)) as added:
            uploader.add_hand(data, name)
        with pytest.raises(type(added.value)) as previewed:
            uploader.preview_hand(data, name)
        assert previewed.value.message == added.value.message
    assert isinstance(previewed.value, PayloadTooLargeError), "the uploader's caps apply to both"
    assert [e.id for e in catalogue.list_hands()] == ["dhmn5", "linkage3", "quad4", "tri8", "tri9"]
