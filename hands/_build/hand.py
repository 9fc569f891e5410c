"""`Hand`, the builder each `hands/<id>/build.py` fills in: parameters with provenance, links, joints,
and the hand.toml tables; it writes the hand's three files.

Every dimension is recorded once through `Hand.p(...)`, which keeps the value as the document (or the
assumption) writes it, its unit and its provenance, converts it to SI once, and lists it in the README.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .maths import DEG, G, origin_of, quat_wxyz_of
from .readme import readme_text
from .spec import ActuatorSpec, Counts, FingerSpec, GraspPresetSpec, HandSpec, JointSpec, SensorSpec, toml_text
from .urdf import Joint, Link, Prim, urdf_text

_UNITS = {  # unit as written -> (factor to SI, SI unit)
    "mm": (1e-3, "m"),
    "m": (1.0, "m"),
    "deg": (DEG, "rad"),
    "rad": (1.0, "rad"),
    "N·mm": (1e-3, "N·m"),
    "N·m": (1.0, "N·m"),
    "mN·m": (1e-3, "N·m"),
    "g": (1e-3, "kg"),
    "kg": (1.0, "kg"),
    "N/mm": (1e3, "N/m"),
    "N": (1.0, "N"),
    "rad/s": (1.0, "rad/s"),
    "kg/m^3": (1.0, "kg/m^3"),
    "-": (1.0, "-"),
}


@dataclass(frozen=True)
class Param:
    """One number the builder uses, as written and in SI (a README row)."""

    name: str
    value: float | list[float]  # SI
    si_unit: str
    as_written: str  # value and unit as the document (or the assumption) writes it
    provenance: str


class Hand:
    """The mutable description of one hand while its builder runs; `spec()` freezes the hand.toml part."""

    def __init__(self, hid: str, title: str, source: str, summary: str):
        self.id, self.title, self.source, self.summary = hid, title, source, summary
        self.links: dict[str, Link] = {}
        self.joints: list[Joint] = []
        self.fingers: list[FingerSpec] = []
        self.joint_specs: dict[str, JointSpec] = {}
        self.actuators: list[ActuatorSpec] = []
        self.sensors: list[SensorSpec] = []
        self.presets: list[GraspPresetSpec] = []
        self.extra: dict = {}
        self.linkages: list[dict] = []
        self.params: list[Param] = []
        self.notes: list[str] = []  # README prose, markdown lines

    # -- parameters ------------------------------------------------------------------------
    def p(self, name: str, value, unit: str, provenance: str):
        """Record a parameter as written (value in `unit`) and return it in SI."""
        if unit not in _UNITS:
            raise ValueError(f"unknown unit {unit!r}; valid: {', '.join(_UNITS)}")
        factor, si = _UNITS[unit]
        if isinstance(value, (list, tuple)):
            shown = "[" + ", ".join(f"{v:g}" for v in value) + "] " + unit
            si_value = [v * factor for v in value]
        else:
            shown = f"{value:g} {unit}"
            si_value = value * factor
        self.params.append(Param(name, si_value, si, shown, provenance))
        return si_value

    # -- structure -------------------------------------------------------------------------
    def link(self, name: str, prims=(), mass=None, com=(0, 0, 0), inertia=None) -> Link:
        """Add a link (massless frame when `mass` is None); names are unique."""
        if name in self.links:
            raise ValueError(f"link {name!r} defined twice")
        lk = Link(name, list(prims), mass, tuple(com), inertia)
        self.links[name] = lk
        return lk

    def fixed(self, name: str, parent: str, child: str, T: np.ndarray) -> None:
        """Add a fixed joint placing `child` at transform `T` in `parent`."""
        self.joints.append(Joint(name, "fixed", parent, child, *origin_of(T)))

    def revolute(self, name, parent, child, T, lower, upper, effort, velocity, axis=(0, 0, 1), mimic=None):
        """Add a revolute joint at transform `T` in `parent` (limits rad, effort N·m, velocity rad/s)."""
        xyz, rpy = origin_of(T)
        self.joints.append(
            Joint(name, "revolute", parent, child, xyz, rpy, tuple(axis), lower, upper, effort, velocity, mimic)
        )

    def movable(self) -> list[Joint]:
        """The revolute joints in URDF order."""
        return [j for j in self.joints if j.type == "revolute"]

    # -- hand.toml -------------------------------------------------------------------------
    def meta(self, joint: str, drive: str, range_provenance: str, torque=None, torque_provenance=None) -> None:
        """The `[[joints]]` entry of a movable joint: its drive, torque limit (N·m) and provenance."""
        self.joint_specs[joint] = JointSpec(joint, drive, torque, torque_provenance or None, range_provenance)

    def add_finger(self, name: str, links: list[str], tip_link: str) -> None:
        """A `[[fingers]]` entry; its joints are those that move `links` (added before the finger)."""
        by_child = {j.child: j.name for j in self.movable()}
        missing = [lk for lk in links if lk not in by_child]
        if missing:
            raise ValueError(f"finger {name!r}: no movable joint moves {missing}; movable joints: {list(by_child)}")
        self.fingers.append(FingerSpec(name, tuple(links), tuple(by_child[lk] for lk in links), tip_link))

    def add_actuator(self, name: str, joints: list[str]) -> None:
        """An `[[actuators]]` entry."""
        self.actuators.append(ActuatorSpec(name, tuple(joints)))

    def add_motors(self, joints: list[str], prefix: str = "M") -> None:
        """One actuator per joint, named `<prefix>1`, `<prefix>2`, … after those already listed."""
        for jn in joints:
            self.add_actuator(f"{prefix}{len(self.actuators) + 1}", [jn])

    def add_sensor(self, name: str, link: str, xyz, rpy) -> None:
        """A `[[sensors]]` entry (xyz m, rpy rad in the frame of `link`)."""
        self.sensors.append(SensorSpec(name, link, tuple(xyz), tuple(rpy)))

    def add_preset(
        self, name, obj, size, mass, xyz, R, open_q, fingers, note, *, mu, margin=1.2, gravity=(0.0, 0.0, -G),
        load_case=None,
    ):
        """One `[[grasp_presets]]` entry: the document's object (size m, mass kg, centre `xyz` m, rotation
        `R`), its open pose `open_q` (rad) and load case — friction coefficient `mu`, cone margin `margin`
        (λ, document 000's 1.2 by default) and the gravity vector in the hand base frame (m/s², default:
        fingers pointing up, weight along −z), with a short name `load_case` (default: none)."""
        self.presets.append(
            GraspPresetSpec(
                name, obj, tuple(float(s) for s in size), float(mass), tuple(float(v) for v in xyz),
                tuple(float(v) for v in quat_wxyz_of(R)), {k: float(v) for k, v in open_q.items()},
                tuple(fingers), float(mu), float(margin), tuple(float(g) for g in gravity), load_case, note,
            )
        )

    # -- output ----------------------------------------------------------------------------
    def spec(self) -> HandSpec:
        """The hand.toml content, frozen; joints in URDF order."""
        mov = self.movable()
        counts = Counts(len(mov), sum(1 for j in mov if j.mimic is None), len(self.actuators))
        return HandSpec(
            self.id, self.title, self.source, f"{self.id}.urdf", self.summary, counts, tuple(self.fingers),
            tuple(self.joint_specs[j.name] for j in mov), tuple(self.actuators), tuple(self.sensors),
            tuple(self.presets), self.extra, tuple(self.linkages),
        )

    def urdf(self) -> str:
        """The URDF file's text."""
        return urdf_text(self.id, self.title, self.source, self.links.values(), self.joints)

    def write(self, out: Path) -> Path:
        """Write `<out>/<id>/{<id>.urdf, hand.toml, README.md}`; returns the hand's folder."""
        d = out / self.id
        d.mkdir(parents=True, exist_ok=True)
        (d / f"{self.id}.urdf").write_text(self.urdf(), encoding="utf-8")
        (d / "hand.toml").write_text(toml_text(self.spec()), encoding="utf-8")
        (d / "README.md").write_text(readme_text(self), encoding="utf-8")
        return d
