"""`set_props`: several props of a viser node in one message, on viser 1.1's handle layout."""

from __future__ import annotations

import numpy as np
import pytest
from viser import _messages

from app.workbench.props import set_props
from app.workbench.shapes import unit_mesh
from tests.workbench.headless import headless_client


@pytest.fixture(scope="module")
def client():
    with headless_client() as (_, c):
        yield c


def test_one_message_carries_every_changed_prop(client, monkeypatch) -> None:
    cone = unit_mesh("cone")
    node = client.scene.add_batched_meshes_simple(
        "/t/cones",
        cone.vertices,
        cone.faces,
        batched_wxyzs=np.tile([1.0, 0, 0, 0], (2, 1)),
        batched_positions=np.zeros((2, 3)),
        batched_scales=np.ones((2, 3)),
    )
    sent: list[_messages.Message] = []
    api = node._impl.api
    original = api._queue_scene_message
    monkeypatch.setattr(api, "_queue_scene_message", lambda m: (sent.append(m), original(m)))

    positions = np.array([[0.1, 0.0, 0.0], [0.0, 0.2, 0.0]])
    assert set_props(node, batched_positions=positions, batched_scales=np.full((2, 3), 0.5)) == 2
    assert len(sent) == 1 and isinstance(sent[0], _messages.SceneNodeUpdateMessage)
    assert set(sent[0].updates) == {"batched_positions", "batched_scales"}
    assert np.allclose(node.batched_positions, positions) and node.batched_positions.dtype == np.float32
    positions[0, 0] = 9.0  # the caller's array is not aliased
    assert node.batched_positions[0, 0] == pytest.approx(0.1)

    assert set_props(node, batched_positions=[[0.1, 0.0, 0.0], [0.0, 0.2, 0.0]]) == 0, "unchanged: nothing sent"
    assert len(sent) == 1
    node.remove()
    with pytest.raises(RuntimeError, match="removed"):
        set_props(node, batched_positions=np.zeros((2, 3)))


def test_handles_of_another_layout_fall_back_to_the_setters() -> None:
    class Plain:
        pass

    handle = Plain()
    assert set_props(handle, visible=False, scale=2.0) == 2  # type: ignore[arg-type]
    assert handle.visible is False and handle.scale == 2.0  # type: ignore[attr-defined]
