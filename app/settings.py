"""Server settings: `HANDBENCH_*` environment variables, overridden by `handbench serve` flags."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any
from urllib.parse import urlsplit

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, NoDecode, SettingsConfigDict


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
    max_design_evaluations: int = Field(
        80_000, gt=0, description="population × generations of one design optimization (003's run: 40000)"
    )
    compute_timeout: float = Field(
        10.0, gt=0, description="s a request's numerical work may take before it is answered with 503"
    )
    compute_threads: int = Field(
        8, gt=0, le=64, description="threads per process running numerical work other than grasp plans (plan_threads)"
    )
    plan_threads: int = Field(
        2,
        gt=0,
        le=64,
        description="threads per process running grasp plans (POST /grasp-plans), apart from the other numerical "
        "work: a plan is short and CPU-bound, so more threads than cores only wait for the GIL, and uploads or long "
        "analyses on the other pool never hold a plan up",
    )
    freeze_heap: bool = Field(
        True,
        description="move the objects alive after start-up to the garbage collector's permanent generation "
        "(gc.freeze): a full collection of them (~190k, the imported libraries) paused every request 0.4-0.9 s",
    )
    gil_switch_interval: float = Field(
        0.001,
        gt=0,
        le=0.1,
        description="s, the interpreter's thread switch interval in a server process (sys.setswitchinterval; "
        "Python's default 0.005): how long a compute thread may hold the GIL while the event loop waits for it. "
        "Measured: /health during a 10,000-sample inverse dynamics waited up to 7-12 ms at 0.005, 2-4 ms at 0.001",
    )
    keepalive_requests: int = Field(
        100,
        ge=0,
        description="responses per keep-alive connection before it is closed (spreads clients over workers); 0 = never",
    )
    # ---- security (issue 11) ----
    token: str | None = Field(
        None,
        description="token required for writes, the workbench and the sessions view (env HANDBENCH_TOKEN); "
        "unset: none on a loopback bind, one generated at start and printed on any other bind",
    )
    allowed_hosts: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Host header names served besides localhost, 127.0.0.1 and [::1] (comma-separated or JSON); "
        "'*' allows any; unset: none on a loopback bind, '*' on any other (the token protects it)",
    )
    allowed_origins: Annotated[list[str], NoDecode] = Field(
        default_factory=list,
        description="Origins (scheme://host[:port]) besides the server's own whose writes and websockets are accepted",
    )
    public_reads: bool = Field(
        False,
        description="token mode: GETs of hands and objects, POST /grasp-plans and the hand analyses need no token",
    )
    rate_limit: float = Field(
        5000.0, ge=0, description="requests/s per client address (token bucket; 0 = off); not for loopback clients"
    )
    rate_burst: int = Field(10_000, gt=0, description="requests a client may send at once before rate_limit applies")
    write_rate_limit: float = Field(
        1.0, ge=0, description="uploads and deletes/s per client address (0 = off); not for loopback clients"
    )
    write_rate_burst: int = Field(20, gt=0, description="uploads and deletes a client may send at once")
    rate_limit_loopback: bool = Field(False, description="apply the rate limits to loopback clients too")
    rate_limit_clients: int = Field(10_000, gt=0, description="client addresses remembered by the rate limiter (LRU)")

    # ---- isolate: upload parsing in a sandbox, structural caps, storage quota (issue 11) ----
    max_links: int = Field(500, gt=0, description="<link> elements of an uploaded URDF (counted before parsing)")
    max_joints: int = Field(500, gt=0, description="<joint> elements of an uploaded URDF (counted before parsing)")
    max_tree_depth: int = Field(
        64, gt=0, description="links on the longest root-to-leaf chain of an uploaded URDF (scanned before parsing)"
    )
    max_hand_mesh_faces: int = Field(
        1_000_000, gt=0, description="triangles of all meshes of an uploaded hand zip together (from file headers)"
    )
    max_storage_bytes: int = Field(
        2 * 1024**3, gt=0, description="bytes all uploads (hands unpacked, meshes) may take in the data folder"
    )
    max_uploads: int = Field(1000, gt=0, description="uploaded hands and meshes the data folder may hold")
    sandbox_workers: int = Field(
        2, gt=0, le=16, description="processes parsing uploaded files (URDF, hand.toml, meshes) apart from the server"
    )
    sandbox_memory_mb: int = Field(
        1536, ge=256, description="address space (MB, RLIMIT_AS) of one upload-parsing process"
    )
    sandbox_timeout: float = Field(20.0, gt=0, description="s one upload's parse may take before its process is killed")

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

    @field_validator("allowed_hosts", "allowed_origins", mode="before")
    @classmethod
    def _split_list(cls, value: object) -> object:
        """Accept `a,b` and `["a", "b"]` from the environment as well as a list."""
        if isinstance(value, str):
            text = value.strip()
            if text.startswith("["):
                return json.loads(text)
            return [part.strip() for part in text.split(",") if part.strip()]
        return value

    @field_validator("allowed_origins")
    @classmethod
    def _origins_are_urls(cls, value: list[str]) -> list[str]:
        """Each origin is `scheme://host[:port]`, as browsers send it in the Origin header."""
        for origin in value:
            parts = urlsplit(origin)
            if parts.scheme not in ("http", "https") or not parts.hostname or parts.path not in ("", "/"):
                raise ValueError(f"allowed_origins: {origin!r} is not an origin like https://example.com:8443")
        return value


def get_settings(**overrides: Any) -> Settings:
    """Settings from the environment, with explicit `overrides` (None values ignored) taking precedence."""
    return Settings(**{key: value for key, value in overrides.items() if value is not None})
