"""`GET /api/v1/health`: is the server up, and which version is it."""

from __future__ import annotations

from typing import Literal

from fastapi import APIRouter
from pydantic import BaseModel

from app import __version__

router = APIRouter(tags=["health"])


class Health(BaseModel):
    """Liveness answer."""

    status: Literal["ok"] = "ok"
    version: str


@router.get("/health", response_model=Health)
def health() -> Health:
    """Report that the server answers, and its version."""
    return Health(version=__version__)
