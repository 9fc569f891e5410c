"""hand.toml's `[[linkages]]`: fingers driven by one motor through document 003's four-bars, checked on load.

    [[linkages]]
    finger = "thumb"                                   # a finger of [[fingers]]
    motor = "thumb_motor"                              # the motor's name (its torque limit: the θ1 joint's)
    joints = ["thumb_theta1", "thumb_theta2", "thumb_theta3"]  # θ1, θ2, θ3: actuated revolute joints
    mode = "enveloping"                                # optional: "enveloping" (default) or "pinch"
    phalanges = [0.045, 0.030, 0.024]                  # l1, l2, l3, m (l1, l2 must match the URDF)
    ternary = 1.18983326                               # δ, rad
    distal_offset = 5.32713721                         # ψ3, rad
    springs = [{stiffness = 0.025}, {stiffness = 0.0175}, {stiffness = 0.03}]  # N·m/rad, preload N·m
    linkage1 = {crank = 0.03292, coupler = 0.04057, rocker = 0.01782}   # a1, b1, c1, m (branch ±1)
    linkage2 = {crank = 0.03014, coupler = 0.03681, rocker = 0.01314}   # a2, b2, c2, m

The stops (`lower`, `upper`, rad) default to the URDF limits of the three joints. Every problem is a
UrdfError whose field is the key (`linkages[0].linkage1.crank`), with the valid choices where there are some.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from app.core.errors import HandbenchError, UrdfError
from app.core.hand.transmission import MODES, LinkageDrive
from app.core.linkage.table import finger_from_table
from app.core.urdf import UrdfDoc

OWN_KEYS = ("finger", "motor", "joints", "mode")
PHALANX_TOLERANCE = 1e-6  # m: a linkage's l1, l2 against the URDF's joint offsets


def linkage_drives(doc: UrdfDoc, meta: Mapping[str, Any], actuated: Sequence[str]) -> tuple[LinkageDrive, ...]:
    """The `[[linkages]]` of a hand.toml table as LinkageDrives (coordinates indexed in `actuated`)."""
    raw = meta.get("linkages", [])
    if not isinstance(raw, list) or not all(isinstance(t, Mapping) for t in raw):
        raise UrdfError("hand.toml: linkages must be an array of tables ([[linkages]])", field="linkages")
    fingers = {f["name"] for f in meta.get("fingers", []) if isinstance(f, Mapping) and "name" in f}
    drives: list[LinkageDrive] = []
    used: set[str] = set()
    for n, table in enumerate(raw):
        where = f"linkages[{n}]"
        drives.append(_drive(doc, table, actuated, fingers, where, used))
    motors = [d.motor for d in drives]
    clash = sorted({m for m in motors if motors.count(m) > 1 or m in actuated})
    if clash:
        raise UrdfError(f"hand.toml: motor name {clash[0]!r} is used twice (or is a joint's name)", field="linkages")
    return tuple(drives)


def _drive(
    doc: UrdfDoc, table: Mapping[str, Any], actuated: Sequence[str], fingers: set[str], where: str, used: set[str]
) -> LinkageDrive:
    for key in ("motor", "joints"):
        if key not in table:
            raise UrdfError(f"hand.toml {where}: missing {key}", field=f"{where}.{key}")
    motor, joints, mode = table["motor"], table["joints"], table.get("mode", "enveloping")
    if not isinstance(motor, str) or not motor:
        raise UrdfError(f"hand.toml {where}.motor must be a name, got {motor!r}", field=f"{where}.motor")
    if "finger" in table and table["finger"] not in fingers:
        raise UrdfError(
            f"hand.toml {where}.finger {table['finger']!r} is not a finger; fingers: {', '.join(sorted(fingers))}",
            field=f"{where}.finger",
        )
    if mode not in MODES:
        raise UrdfError(f"hand.toml {where}.mode {mode!r} unknown; valid: {', '.join(MODES)}", field=f"{where}.mode")
    if not isinstance(joints, list) or len(joints) != 3 or not all(isinstance(j, str) for j in joints):
        raise UrdfError(f"hand.toml {where}.joints must name 3 joints (θ1, θ2, θ3)", field=f"{where}.joints")
    by_name = {j.name: j for j in doc.joints}
    for j in joints:
        if j not in actuated:
            raise UrdfError(
                f"hand.toml {where}.joints: {j!r} is not an actuated joint; actuated: {', '.join(actuated)}",
                field=f"{where}.joints",
            )
        if by_name[j].type != "revolute" or j in used:
            raise UrdfError(
                f"hand.toml {where}.joints: {j!r} must be a revolute joint of one linkage only", field=f"{where}.joints"
            )
        used.add(j)
    spec = {k: v for k, v in table.items() if k not in OWN_KEYS}
    spec.setdefault("lower", [by_name[j].lower for j in joints])
    spec.setdefault("upper", [by_name[j].upper for j in joints])
    try:
        finger = finger_from_table(spec, where)
    except HandbenchError as exc:
        raise UrdfError(f"hand.toml {exc.message}", field=exc.field) from None
    for k, child in enumerate(joints[1:]):  # l1 = θ2's offset from θ1, l2 = θ3's from θ2
        urdf_length = float(np.linalg.norm(by_name[child].origin[:3, 3]))
        if abs(urdf_length - finger.phalanges[k]) > PHALANX_TOLERANCE:
            raise UrdfError(
                f"hand.toml {where}.phalanges[{k}] = {finger.phalanges[k]} m, but the URDF puts {child} "
                f"{urdf_length:.6g} m from the joint before it",
                field=f"{where}.phalanges",
            )
    index = tuple(list(actuated).index(j) for j in joints)
    return LinkageDrive(motor, (joints[0], joints[1], joints[2]), finger, mode, (index[0], index[1], index[2]))
