"""Server settings: `HANDBENCH_*` environment variables, overridden by `handbench serve` flags."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class Settings(BaseSettings):
    """What `handbench serve` needs to know; every field can be set as `HANDBENCH_<FIELD>`."""

    model_config = SettingsConfigDict(env_prefix="HANDBENCH_", extra="ignore")

    host: str = Field("127.0.0.1", description="interface the one public port binds to")
    port: int = Field(8000, ge=0, le=65535, description="the one public port: API, landing page, workbench")
    hand: str = Field("tri8", description="hand id a new workbench tab starts with")
    viser_port: int = Field(
        0, ge=0, le=65535, description="loopback port of the internal viser server; 0 picks a free one"
    )
    static_dir: Path | None = Field(None, description="landing page folder; default: static/ of the source tree")


def get_settings(**overrides: Any) -> Settings:
    """Settings from the environment, with explicit `overrides` (None values ignored) taking precedence."""
    return Settings(**{key: value for key, value in overrides.items() if value is not None})
