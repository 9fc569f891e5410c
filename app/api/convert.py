"""Between the core's arrays and the API's JSON: poses, quaternions (w, x, y, z), undefined numbers as null.

Responses on the hot path are built as plain dicts and lists and encoded once (`json_response`);
pydantic validation of large responses costs more than it is worth there, so the response models
document the shape and the tests check the answers against them.
"""

from __future__ import annotations

import json

import numpy as np
from fastapi.responses import Response

try:  # faster than the standard library on these float-heavy bodies (bench_load); optional
    import orjson
except ImportError:  # pragma: no cover - depends on the environment
    orjson = None  # type: ignore[assignment]  # the module or None: the usual optional-import idiom

from app.api.schemas import Pose
from app.core.objects import pose_from
from app.core.plan_json import column, num, quats_wxyz, rows  # noqa: F401  (re-exported: one definition)
from app.core.rotations import wxyz_from_matrices


def quat_wxyz(R: np.ndarray) -> list[float]:
    """Unit quaternion [w, x, y, z] (w >= 0) of a rotation matrix, as a JSON list."""
    return wxyz_from_matrices(R)[0].tolist()


_IDENTITY_POSITION = [0.0, 0.0, 0.0]
_IDENTITY_QUATERNION = [1.0, 0.0, 0.0, 0.0]


def transform(pose: Pose) -> np.ndarray:
    """(4, 4) homogeneous transform of a request pose (the default pose, the usual case, without arithmetic)."""
    if pose.position == _IDENTITY_POSITION and pose.quaternion == _IDENTITY_QUATERNION:
        return np.eye(4)
    return pose_from(pose.position, pose.quaternion)


def frame_pose(T: np.ndarray) -> dict:
    """{"position", "quaternion"} of a (4, 4) transform."""
    return {"position": T[:3, 3].tolist(), "quaternion": quat_wxyz(T[:3, :3])}


def nums(a) -> list[float | None]:
    """A list of floats with NaN / inf as None."""
    values = np.asarray(a, dtype=float).reshape(-1)
    if np.all(np.isfinite(values)):
        return values.tolist()
    return [num(x) for x in values]


def json_response(content: dict, status_code: int = 200, headers: dict | None = None) -> Response:
    """A JSON response from plain data (encoded once; NaN / inf must already be None)."""
    if orjson is not None:
        body = orjson.dumps(content)
    else:
        body = json.dumps(content, separators=(",", ":"), allow_nan=False).encode()
    return Response(body, status_code=status_code, media_type="application/json", headers=headers)
