"""Several properties of one viser scene node in ONE message.

viser's property setters send one `SceneNodeUpdateMessage` per assignment and re-derive the props'
type hints on each (see DESIGN.md's viser quirks); a batched node moved every pass has 2–4 array props. The
message's `updates` is a dict the client applies as a whole (`MessageHandler.tsx`:
`propsUpdates: message.updates`), so one message can carry them all. This reaches into the handle's
state (`_impl`), the one place the workbench does: viser 1.1's layout, checked by
tests/workbench/test_props.py; with another layout it falls back to the public setters.
"""

from __future__ import annotations

import contextlib
import itertools
import threading
from collections.abc import Sequence
from typing import Any

import numpy as np
import viser
from viser import _messages


def set_props(handle: viser.SceneNodeHandle, **values: Any) -> int:
    """Assign `values` to `handle`'s props; unchanged ones are skipped. Returns the number sent."""
    impl: Any = getattr(handle, "_impl", None)
    props = getattr(impl, "props", None)
    if impl is None or props is None or not hasattr(impl, "api"):  # not the layout we know: one message per prop
        for name, value in values.items():
            setattr(handle, name, value)
        return len(values)
    if impl.removed:
        raise RuntimeError(f"cannot assign to a removed {type(handle).__name__}")
    updates: dict[str, Any] = {}
    for name, value in values.items():
        current = getattr(props, name)
        if isinstance(current, np.ndarray):
            array = np.array(value, dtype=current.dtype)  # a private copy, at the dtype viser keeps
            if array.shape == current.shape and np.array_equal(array, current):
                continue
            setattr(props, name, array)
            updates[name] = array.copy()  # the wire gets its own copy (serialised on viser's thread)
        elif current != value:
            setattr(props, name, value)
            updates[name] = value
    if updates:
        impl.api._queue_scene_message(_messages.SceneNodeUpdateMessage(impl.name, updates))
    return len(updates)


_serial = itertools.count()


def fresh_name(name: str) -> str:
    """`name` with a serial number: a node replacing a retired one must not share its name (removing the
    retired node later would remove the new one)."""
    return f"{name}_{next(_serial)}"


RETIRE_DELAY_S = 0.5  # s between hiding a batched node and removing it


def retire(handles: Sequence[viser.SceneNodeHandle]) -> None:
    """Hide these nodes now, remove them RETIRE_DELAY_S later.

    viser 1.1.1's client can draw a removed batched mesh one more frame after disposing it, with its
    uint `instanceIndex` attribute already unbound: Chromium logs GL_INVALID_OPERATION "Vertex shader
    input type does not match the type of the bound vertex attribute" once per removed node (12 for a
    hand of 12 batches). An invisible node is not drawn, so by the time it is removed no frame uses it."""
    handles = list(handles)
    if not handles:
        return
    for handle in handles:
        handle.visible = False

    def remove() -> None:
        for handle in handles:
            with contextlib.suppress(Exception):  # the tab closed meanwhile: nothing left to remove
                handle.remove()

    timer = threading.Timer(RETIRE_DELAY_S, remove)
    timer.daemon = True
    timer.start()
