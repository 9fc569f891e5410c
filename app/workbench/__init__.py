"""The viser workbench: one `Session` per browser tab, its panels and drawing, served on the API's port."""

from app.workbench.server import Workbench
from app.workbench.session import (
    PlanSettings,
    Session,
    SessionInputs,
    SessionResult,
    SessionSnapshot,
    SessionView,
    compute,
)

__all__ = ["PlanSettings", "Session", "SessionInputs", "SessionResult", "SessionSnapshot", "SessionView", "Workbench",
           "compute"]
