"""The plan a tab shows, as files: JSON in the REST answer's shape, CSV tables with units in their headers.

`plan_json` is `POST /api/v1/grasp-plans`'s body for the same plan (`app.core.plan_json.plan_answer`)
with the scene it was planned for beside it; `contacts_csv` has one row per contact (position, normal,
forces in the contact and world frames, friction use, gap), `torques_csv` one row per actuated joint.
Empty cells are undefined numbers (an unknown limit, a force not known).
"""

from __future__ import annotations

import csv
import io
import json
from typing import Any

from app.workbench.scene_file import Scene, to_document

CONTACT_COLUMNS = (
    "contact",
    "link",
    "finger",
    "x [m]",
    "y [m]",
    "z [m]",
    "normal_x [1]",
    "normal_y [1]",
    "normal_z [1]",
    "f_x [N]",
    "f_y [N]",
    "f_n [N]",
    "f_world_x [N]",
    "f_world_y [N]",
    "f_world_z [N]",
    "cone_margin [N]",
    "friction_use [1]",
    "gap [m]",
)
TORQUE_COLUMNS = ("joint", "torque [N·m]", "limit [N·m]", "utilisation [1]")


def plan_json(body: dict[str, Any], scene: Scene | None) -> bytes:
    """{"plan": <the REST answer body>, "scene": <the scene document>} as indented JSON."""
    doc = {"plan": body, "scene": None if scene is None else to_document(scene)}
    return (json.dumps(doc, indent=2, ensure_ascii=False, allow_nan=False) + "\n").encode()


def contacts_csv(body: dict[str, Any]) -> bytes:
    """One row per contact of a REST answer `body`; SI units named in the header."""
    rows = []
    for i, c in enumerate(body["contacts"]):
        rows.append(
            [i, c["link"], c["finger"], *c["position"], *c["normal"], *c["force_local"], *c["force_world"]]
            + [c["cone_margin"], c["friction_use"], c["gap"]]
        )
    return _csv(CONTACT_COLUMNS, rows)


def torques_csv(body: dict[str, Any]) -> bytes:
    """One row per actuated joint of a REST answer `body`: torque, limit (N·m) and |τ| / τ_max."""
    rows = [[name, t["torque"], t["limit"], t["utilisation"]] for name, t in body["joint_torques"].items()]
    return _csv(TORQUE_COLUMNS, rows)


def _csv(header: tuple[str, ...], rows: list[list[Any]]) -> bytes:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    writer.writerows([["" if v is None else (repr(v) if isinstance(v, float) else v) for v in row] for row in rows])
    return out.getvalue().encode()
