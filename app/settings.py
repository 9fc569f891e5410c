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
    data_dir: Path | None = Field(
        None, description="uploaded hands and meshes; default: the user data folder, ~/.local/share/handbench"
    )
    max_upload_bytes: int = Field(32 * 1024 * 1024, gt=0, description="bytes of one uploaded file (URDF, zip, mesh)")
    max_unzipped_bytes: int = Field(128 * 1024 * 1024, gt=0, description="bytes of an uploaded zip once unpacked")
    max_zip_files: int = Field(1000, gt=0, description="files in an uploaded zip")
    max_mesh_faces: int = Field(200_000, gt=0, description="triangles of an uploaded object mesh")
    max_body_bytes: int = Field(16 * 1024 * 1024, gt=0, description="bytes of a JSON request body")
    max_contacts: int = Field(64, gt=0, description="explicit contacts in one grasp-plan request")
    max_samples: int = Field(10_000, gt=0, description="samples of one inverse-dynamics trajectory")
    compute_timeout: float = Field(
        10.0, gt=0, description="s a request's numerical work may take before it is answered with 503"
    )
    compute_threads: int = Field(8, gt=0, le=64, description="threads per process running numerical work")
    keepalive_requests: int = Field(
        100,
        ge=0,
        description="responses per keep-alive connection before it is closed (spreads clients over workers); 0 = never",
    )
    # ---- perf: the JSON request path (issue 11) ----
    max_plan_body_bytes: int = Field(
        256 * 1024, gt=0, description="bytes of a grasp-plan request body (64 contacts need about 20 KB)"
    )
    max_analysis_body_bytes: int = Field(
        64 * 1024, gt=0, description="bytes of a kinematics, statics, IK, STEP-torque or force-map request body"
    )
    json_inline_bytes: int = Field(
        64 * 1024,
        ge=0,
        description="bytes up to which a JSON body is validated on the event loop; larger ones in a parser process",
    )


def get_settings(**overrides: Any) -> Settings:
    """Settings from the environment, with explicit `overrides` (None values ignored) taking precedence."""
    return Settings(**{key: value for key, value in overrides.items() if value is not None})
