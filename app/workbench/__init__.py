"""The viser workbench: one `Session` per browser tab, its panels and drawing, served on the API's port."""

from app.workbench.contract import PlanSettings, SessionInputs, SessionResult, SessionSnapshot, SessionView
from app.workbench.pipeline import compute
from app.workbench.server import Workbench
from app.workbench.session import Session

__all__ = [
    "PlanSettings",
    "Session",
    "SessionInputs",
    "SessionResult",
    "SessionSnapshot",
    "SessionView",
    "Workbench",
    "compute",
]
