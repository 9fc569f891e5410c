"""Several properties of one viser scene node in ONE message.

viser's property setters send one `SceneNodeUpdateMessage` per assignment and re-derive the props'
type hints on each (see DESIGN.md's viser quirks); a batched node moved every pass has 2–4 array props. The
message's `updates` is a dict the client applies as a whole (`MessageHandler.tsx`:
`propsUpdates: message.updates`), so one message can carry them all. This reaches into the handle's
state (`_impl`), the one place the workbench does: viser 1.1's layout, checked by
tests/workbench/test_props.py; with another layout it falls back to the public setters.
"""

from __future__ import annotations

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
