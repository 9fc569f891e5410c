"""Where scenes wait between page loads (app/workbench/scene_store.py), the tab key in the websocket path
(app/workbench/tabkey.py) and the page's script that puts it there (app/workbench/page.py)."""

from __future__ import annotations

import hashlib

import pytest

from app.core.errors import InvalidInputError
from app.workbench import page, scene_file, tabkey
from app.workbench.scene_file import Scene
from app.workbench.scene_store import SharedScenes, TabScenes


def test_a_shared_scene_is_kept_on_disk_by_the_hash_of_its_file(tmp_path) -> None:
    scene = Scene("tri8", {"middle_mcp": -0.3})
    scene_id = SharedScenes(tmp_path).put(scene)
    assert scene_id == hashlib.sha256(scene_file.dumps(scene)).hexdigest()[:16]
    assert SharedScenes(tmp_path).put(scene) == scene_id, "the same scene, the same link"
    assert SharedScenes(tmp_path).get(scene_id) == scene, "another worker (or a restart) reads it"
    assert [p.name for p in tmp_path.iterdir()] == [f"{scene_id}.json"], "no temporary file left"
    with pytest.raises(InvalidInputError, match="16 hex digits"):
        SharedScenes(tmp_path).get("../../etc/passwd")
    with pytest.raises(InvalidInputError, match="no shared scene 'ffffffffffffffff'"):
        SharedScenes(tmp_path).get("f" * 16)
    memory = SharedScenes(None)
    assert memory.get(memory.put(scene)) == scene


def test_tab_scenes_keep_the_most_recent_tabs() -> None:
    tabs = TabScenes(capacity=2)
    for i in range(3):
        tabs.put(f"tab{i}", Scene("tri8", {"j": float(i)}))
    tabs.put("tab1", Scene("tri8", {"j": 9.0}))
    assert tabs.get("tab0") is None and tabs.get("tab1") == Scene("tri8", {"j": 9.0})
    assert tabs.get("tab2") is not None


def test_only_a_tab_path_gives_handshake_headers() -> None:
    key = "a1b2c3d4e5f6a7b8c9d0e1f2"
    assert tabkey.tab_of(f"tab/{key}") == (key, None, 1.0)
    assert tabkey.headers(f"tab/{key}/scene/0123456789abcdef") == {
        tabkey.TAB_HEADER: key,
        tabkey.SCENE_HEADER: "0123456789abcdef",
        tabkey.DPR_HEADER: "100",
    }
    assert tabkey.tab_of(f"tab/{key}/dpr/250") == (key, None, 2.5)
    assert tabkey.tab_of(f"tab/{key}/scene/0123456789abcdef/dpr/900").pixel_ratio == tabkey.MAX_PIXEL_RATIO
    for rest in (
        "",
        "tab/short",
        f"tab/{key}/scene/XYZ",
        f"tab/{key}\r\nX-Evil: 1",
        f"tab/{key}/../x",
        f"tab/{key}/dpr/0",
        f"tab/{key}/dpr/1e3",
    ):
        assert tabkey.headers(rest) == {}, rest


def test_the_page_is_viser_client_with_the_tab_script_first() -> None:
    html = page.page_html().decode()
    head = html.index("<head>")
    assert html.index(page.page_script()) == head + len("<head>"), "before viser's own script reads the URL"
    assert html.count("<script") == 1 + (page.CLIENT_DIR / "index.html").read_text().count("<script")


def test_a_new_tab_shows_its_last_scene_else_the_shared_one_else_the_default() -> None:
    from app.core import library
    from app.workbench.server import Workbench

    bench = Workbench("tri9", library=library)  # not started: what a connecting tab is given
    shared = Scene("tri8", {"middle_mcp": -0.2})
    scene_id = bench.shared.put(shared)
    assert bench._initial_scene(None, None) == (None, "")
    assert bench._initial_scene("tabkey01", scene_id) == (shared, "")
    latest = Scene("quad4", {})
    bench.tabs.put("tabkey01", latest)
    assert bench._initial_scene("tabkey01", scene_id) == (latest, ""), "a reload: the tab's own latest"
    scene, why = bench._initial_scene("tabkey02", "0123456789abcdef")
    assert scene is None and why.startswith("the shared scene cannot be opened: no shared scene")
    bench.tabs.put("tabkey03", Scene("gone_hand", {}))
    scene, why = bench._initial_scene("tabkey03", None)
    assert scene is None and "the tab's last scene cannot be opened" in why and "gone_hand" in why
