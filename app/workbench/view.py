"""`ClientView`: one viser client (browser tab) as a `SessionView` — its panels plus its drawing."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import viser

from app.workbench.drawing import HandDrawing
from app.workbench.hands import HandModel
from app.workbench.panels import Panels, result_detail, status_markdown
from app.workbench.session import SessionInputs, SessionResult


class ClientView:
    """Glue between a `Session` and the tab's own GUI (`client.gui`) and scene (`client.scene`)."""

    def __init__(self, client: viser.ClientHandle, hand_ids: Sequence[str], initial_hand_id: str):
        self.client = client
        self.panels = Panels(client.gui, hand_ids, initial_hand_id)
        self.drawing = HandDrawing(client)

    def bind(self, on_change: Callable[[], None]) -> None:
        self.panels.bind(on_change)

    def read_inputs(self) -> SessionInputs:
        return self.panels.read_inputs()

    def show_hand(self, hand: HandModel, q: np.ndarray) -> None:
        self.panels.show_hand(hand, q)
        self.drawing.show_hand(hand)

    def show_result(self, session_id: int, hand: HandModel, result: SessionResult) -> None:
        with self.client.atomic():  # the pose and its status line arrive in the same frame
            self.drawing.show_pose(result.joint_values)
            self.panels.show_status(status_markdown(session_id, hand, result_detail(result)))

    def show_error(self, session_id: int, message: str, hand: HandModel | None) -> None:
        if hand is not None:
            self.panels.select_hand(hand.id)
        self.panels.show_status(status_markdown(session_id, hand, f"**Error:** {message}"))
