"""Generate the handbench hand library: hands/<id>/{<id>.urdf, hand.toml, README.md}.

Run from the repository root:  python hands/generate.py [OUT_DIR]   (default: the folder of this file)

Every dimension is written once, in the `build_<id>()` function of its hand, through `Hand.p(...)`,
which records the value as the document (or the assumption) states it, its unit and its provenance,
converts it to SI once, and lists it in the hand's README. The output is deterministic (no clocks,
no randomness, fixed float formatting), so tests/core/test_hand_files.py can regenerate it and
compare byte for byte. Plain Python + numpy only.

Finger kinematics, one convention for all five hands: every finger has a fixed frame `<finger>_base`
in which the document's fingertip formula holds, and a fixed frame `<finger>_tip` at the document's
fingertip / D-H end frame. Joint axes are the D-H z axes; each moving link's frame is the D-H frame
of its joint *after* the joint rotation, so a link's x axis runs along the phalanx and the chain
realises exactly T_base_tip = prod_i [constant offset_i] Rz(q_i) [constant offset after the last joint].
"""

from __future__ import annotations

import colorsys
import json
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

DEG = math.pi / 180.0
G = 9.81  # m/s^2, gravity used for derived masses / weights

# ----------------------------------------------------------------------------------------------
# small maths
# ----------------------------------------------------------------------------------------------


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def frame_from_axes(x_axis, z_hint) -> np.ndarray:
    """Rotation whose x axis is `x_axis` and whose z axis is `z_hint` made orthogonal to it."""
    x = np.asarray(x_axis, float)
    x = x / np.linalg.norm(x)
    z = np.asarray(z_hint, float)
    z = z - (z @ x) * x
    z = z / np.linalg.norm(z)
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def rpy_of(R: np.ndarray) -> tuple[float, float, float]:
    """URDF roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of a rotation matrix."""
    sp = -R[2, 0]
    sp = max(-1.0, min(1.0, sp))
    pitch = math.asin(sp)
    if abs(sp) < 1.0 - 1e-12:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock: put everything in yaw
        roll = 0.0
        yaw = math.atan2(-R[0, 1], R[1, 1])
    return roll, pitch, yaw


def quat_wxyz_of(R: np.ndarray) -> list[float]:
    w = math.sqrt(max(0.0, 1.0 + R[0, 0] + R[1, 1] + R[2, 2])) / 2.0
    if w > 1e-6:
        x = (R[2, 1] - R[1, 2]) / (4 * w)
        y = (R[0, 2] - R[2, 0]) / (4 * w)
        z = (R[1, 0] - R[0, 1]) / (4 * w)
    else:
        x = math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
        y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 1])
        z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[0, 2])
    return [w, x, y, z]


HALF_DEG = DEG / 2


def fmt(v: float) -> str:
    """Fixed float formatting for the files.

    Angles that are whole multiples of half a degree (joint limits, the D-H twists, axis-aligned
    frames) are written exactly (shortest round-trip repr), so a limit of 90° is π/2 to the last bit;
    every other number gets 12 significant digits, which keeps the files identical across platforms
    whose libm differ in the last bit. No negative zero.
    """
    v = float(v)
    if abs(v) < 5e-13:
        return "0"
    k = round(v / HALF_DEG)
    if k != 0 and abs(v - k * HALF_DEG) < 1e-9 and abs(v) <= 2 * math.pi + 1e-9:
        return repr(k * HALF_DEG)
    return f"{v:.12g}"


def cyl_inertia(m: float, r: float, length: float) -> np.ndarray:
    """Solid cylinder, axis along local z, about its centre."""
    a = m * (3 * r * r + length * length) / 12.0
    return np.diag([a, a, m * r * r / 2.0])


def box_inertia(m: float, size) -> np.ndarray:
    x, y, z = size
    return np.diag([m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12])


def sphere_inertia(m: float, r: float) -> np.ndarray:
    return np.eye(3) * (2.0 / 5.0) * m * r * r


def shade(hue: float, k: float) -> tuple[float, float, float, float]:
    """Colour of a finger segment: hue of the finger, k in [0, 1] from base (dark) to tip (light)."""
    sat = 0.80 - 0.45 * k
    val = 0.50 + 0.48 * k
    r, g, b = colorsys.hsv_to_rgb(hue, sat, val)
    return (round(r, 3), round(g, 3), round(b, 3), 1.0)


KNUCKLE_SHADE = -0.35  # knuckles / mounts: darker than the proximal phalanx
GREY_PALM = (0.62, 0.63, 0.66, 1.0)
GREY_BASE = (0.32, 0.33, 0.36, 1.0)
GREY_MOUNT = (0.45, 0.46, 0.50, 1.0)
# axis of a URDF cylinder is its local z; these rotations lay it along x / y
ALONG_X = (0.0, math.pi / 2, 0.0)
ALONG_Y = (math.pi / 2, 0.0, 0.0)

# ----------------------------------------------------------------------------------------------
# the hand description
# ----------------------------------------------------------------------------------------------


@dataclass
class Prim:
    kind: str  # box | cylinder | sphere
    size: tuple  # box (x, y, z) full extents; cylinder (radius, length); sphere (radius,)
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    rgba: tuple = GREY_PALM
    material: str = "grey"
    collide: bool = True


@dataclass
class Link:
    name: str
    prims: list = field(default_factory=list)
    mass: float | None = None
    com: tuple = (0.0, 0.0, 0.0)
    inertia: np.ndarray | None = None  # about the com, in link axes


@dataclass
class Joint:
    name: str
    type: str  # revolute | fixed
    parent: str
    child: str
    xyz: tuple = (0.0, 0.0, 0.0)
    rpy: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 0.0, 1.0)
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0
    velocity: float = 0.0
    mimic: tuple | None = None  # (source joint, multiplier, offset)


@dataclass
class Param:
    name: str
    value: float  # SI
    si_unit: str
    as_written: str
    provenance: str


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


class Hand:
    def __init__(self, hid: str, title: str, source: str, summary: str):
        self.id, self.title, self.source, self.summary = hid, title, source, summary
        self.links: dict[str, Link] = {}
        self.joints: list[Joint] = []
        self.fingers: list[dict] = []
        self.joint_meta: dict[str, dict] = {}
        self.actuators: list[dict] = []
        self.sensors: list[dict] = []
        self.presets: list[dict] = []
        self.extra: dict = {}
        self.params: list[Param] = []
        self.notes: list[str] = []  # README prose, markdown paragraphs

    # -- parameters ------------------------------------------------------------------------
    def p(self, name: str, value, unit: str, provenance: str):
        """Record a parameter as written (value in `unit`) and return it in SI."""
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
        assert name not in self.links, name
        lk = Link(name, list(prims), mass, tuple(com), inertia)
        self.links[name] = lk
        return lk

    def fixed(self, name: str, parent: str, child: str, T: np.ndarray) -> None:
        self.joints.append(Joint(name, "fixed", parent, child, *_origin(T)))

    def revolute(self, name, parent, child, T, lower, upper, effort, velocity, axis=(0, 0, 1), mimic=None):
        xyz, rpy = _origin(T)
        self.joints.append(
            Joint(name, "revolute", parent, child, xyz, rpy, tuple(axis), lower, upper, effort, velocity, mimic)
        )

    def meta(self, joint: str, drive: str, range_provenance: str, torque=None, torque_provenance=None):
        d = {"name": joint, "drive": drive}
        if torque is not None:
            d["torque_limit"] = torque
            d["torque_provenance"] = torque_provenance
        elif torque_provenance:
            d["torque_provenance"] = torque_provenance
        d["range_provenance"] = range_provenance
        self.joint_meta[joint] = d

    # -- output ----------------------------------------------------------------------------
    def urdf(self) -> str:
        out = [
            '<?xml version="1.0"?>',
            f"<!-- {self.title}. Generated by hands/generate.py from {self.source}; do not edit by hand. -->",
            "<!-- SI units (m, kg, rad, N·m). Provenance of every number: README.md next to this file. -->",
            f'<robot name="{self.id}">',
        ]
        for lk in self.links.values():
            out.extend(_link_xml(lk))
        for j in self.joints:
            out.extend(_joint_xml(j))
        out.append("</robot>")
        return "\n".join(out) + "\n"

    def finger_joints(self, f: dict) -> list[str]:
        """The movable joints of a finger, base to tip (the joint that moves each of its links)."""
        by_child = {j.child: j.name for j in self.movable()}
        return [by_child[lk] for lk in f["links"]]

    def movable(self) -> list[Joint]:
        return [j for j in self.joints if j.type == "revolute"]

    def toml(self) -> str:
        mov = self.movable()
        lines = [
            f"# {self.title}: hand metadata. Generated by hands/generate.py; SI units (m, kg, rad, N·m).",
            f"id = {_tv(self.id)}",
            f"title = {_tv(self.title)}",
            f"source = {_tv(self.source)}",
            f"urdf = {_tv(self.id + '.urdf')}",
            f"summary = {_tv(self.summary)}",
            "",
            "[counts]",
            f"joints = {len(mov)}",
            f"actuated = {sum(1 for j in mov if j.mimic is None)}",
            f"actuators = {len(self.actuators)}",
        ]
        for f in self.fingers:
            d = {"name": f["name"], "links": f["links"], "joints": self.finger_joints(f), "tip_link": f["tip_link"]}
            lines += ["", "[[fingers]]"] + [f"{k} = {_tv(v)}" for k, v in d.items()]
        for j in mov:
            lines += ["", "[[joints]]"] + [f"{k} = {_tv(v)}" for k, v in self.joint_meta[j.name].items()]
        for a in self.actuators:
            lines += ["", "[[actuators]]"] + [f"{k} = {_tv(v)}" for k, v in a.items()]
        for s in self.sensors:
            lines += ["", "[[sensors]]"] + [f"{k} = {_tv(v)}" for k, v in s.items()]
        for pr in self.presets:
            lines += ["", "[[grasp_presets]]"] + [f"{k} = {_tv(v)}" for k, v in pr.items()]
        if self.extra:
            lines += _toml_table("extra", self.extra)
        return "\n".join(lines) + "\n"

    def readme(self) -> str:
        mov = self.movable()
        md = [f"# `{self.id}` — {self.title}", "", self.summary, ""]
        md += [
            f"Source document: `{self.source}` (in /work/shared/seeds/). Files: `{self.id}.urdf`, "
            "`hand.toml`, this README — all three written by `hands/generate.py`; edit the generator, "
            "not these files, and re-run `python hands/generate.py`.",
            "",
        ]
        md += self.notes
        md += [
            "",
            "## Fingers",
            "",
            "| finger | joints (base → tip) | moving links (base → tip) | base frame | tip frame |",
            "|---|---|---|---|---|",
        ]
        for f in self.fingers:
            md.append(
                f"| {f['name']} | {', '.join(self.finger_joints(f))} | {', '.join(f['links'])} | "
                f"`{f['name']}_base` | `{f['tip_link']}` |"
            )
        md += [
            "",
            "## Joints",
            "",
            "Order = the URDF order (the hand's actuated-joint order skips the mimic joints).",
            "",
            "| joint | drive | range (deg) | range (rad) | torque limit (N·m) | coupling |",
            "|---|---|---|---|---|---|",
        ]
        for j in mov:
            m = self.joint_meta[j.name]
            tl = f"{m['torque_limit']:g}" if "torque_limit" in m else f"— (URDF effort {j.effort:g})"
            cp = f"= {j.mimic[1]:g}·{j.mimic[0]} + {j.mimic[2]:g}" if j.mimic else ""
            md.append(
                f"| `{j.name}` | {m['drive']} | {j.lower / DEG:.4g} … {j.upper / DEG:.4g} | "
                f"{j.lower:.4f} … {j.upper:.4f} | {tl} | {cp} |"
            )
        md += ["", "Range and torque provenance per joint:", ""]
        for j in mov:
            m = self.joint_meta[j.name]
            tp = m.get("torque_provenance", "")
            md.append(f"- `{j.name}`: range — {m['range_provenance']}" + (f"; torque — {tp}" if tp else ""))
        md += ["", "## Actuators", ""]
        for a in self.actuators:
            md.append(f"- `{a['name']}` drives {', '.join('`' + x + '`' for x in a['joints'])}")
        md += [
            "",
            "## Parameters and their provenance",
            "",
            "Every number the generator uses, as the document (or the assumption) writes it, and in SI.",
            "",
            "| parameter | as written | SI | provenance |",
            "|---|---|---|---|",
        ]
        for pa in self.params:
            if isinstance(pa.value, list):
                si = "[" + ", ".join(f"{v:.6g}" for v in pa.value) + f"] {pa.si_unit}"
            else:
                si = f"{pa.value:.6g} {pa.si_unit}"
            md.append(f"| {pa.name} | {pa.as_written} | {si} | {pa.provenance} |")
        if self.presets:
            md += ["", "## Grasp presets", ""]
            for pr in self.presets:
                md.append(
                    f"- `{pr['name']}`: {pr['object']} size {pr['size']} m, mass {pr['mass']:.4g} kg, centre "
                    f"{[round(v, 4) for v in pr['xyz']]} m, fingers that close onto it: {', '.join(pr['fingers'])}. "
                    f"{pr['note']}"
                )
        return "\n".join(md) + "\n"


def _origin(T: np.ndarray):
    xyz = tuple(float(v) for v in T[:3, 3])
    rpy = rpy_of(T[:3, :3])
    return xyz, rpy


def _v(vals) -> str:
    return " ".join(fmt(v) for v in vals)


def _geom_xml(p: Prim) -> str:
    if p.kind == "box":
        return f'<box size="{_v(p.size)}"/>'
    if p.kind == "cylinder":
        return f'<cylinder radius="{fmt(p.size[0])}" length="{fmt(p.size[1])}"/>'
    if p.kind == "sphere":
        return f'<sphere radius="{fmt(p.size[0])}"/>'
    raise ValueError(p.kind)


def _link_xml(lk: Link) -> list[str]:
    if lk.mass is None and not lk.prims:
        return [f'  <link name="{lk.name}"/>']
    out = [f'  <link name="{lk.name}">']
    if lk.mass is not None:
        I = lk.inertia
        out += [
            "    <inertial>",
            f'      <origin xyz="{_v(lk.com)}" rpy="0 0 0"/>',
            f'      <mass value="{fmt(lk.mass)}"/>',
            f'      <inertia ixx="{fmt(I[0, 0])}" ixy="{fmt(I[0, 1])}" ixz="{fmt(I[0, 2])}" '
            f'iyy="{fmt(I[1, 1])}" iyz="{fmt(I[1, 2])}" izz="{fmt(I[2, 2])}"/>',
            "    </inertial>",
        ]
    for i, p in enumerate(lk.prims):
        orig = f'<origin xyz="{_v(p.xyz)}" rpy="{_v(p.rpy)}"/>'
        out += [
            f'    <visual name="{lk.name}_v{i}">',
            f"      {orig}",
            f"      <geometry>{_geom_xml(p)}</geometry>",
            f'      <material name="{p.material}"><color rgba="{_v(p.rgba)}"/></material>',
            "    </visual>",
        ]
    for i, p in enumerate(q for q in lk.prims if q.collide):
        out += [
            f'    <collision name="{lk.name}_c{i}">',
            f'      <origin xyz="{_v(p.xyz)}" rpy="{_v(p.rpy)}"/>',
            f"      <geometry>{_geom_xml(p)}</geometry>",
            "    </collision>",
        ]
    out.append("  </link>")
    return out


def _joint_xml(j: Joint) -> list[str]:
    out = [
        f'  <joint name="{j.name}" type="{j.type}">',
        f'    <parent link="{j.parent}"/>',
        f'    <child link="{j.child}"/>',
        f'    <origin xyz="{_v(j.xyz)}" rpy="{_v(j.rpy)}"/>',
    ]
    if j.type == "revolute":
        out += [
            f'    <axis xyz="{_v(j.axis)}"/>',
            f'    <limit lower="{fmt(j.lower)}" upper="{fmt(j.upper)}" effort="{fmt(j.effort)}" '
            f'velocity="{fmt(j.velocity)}"/>',
        ]
        if j.mimic:
            out.append(f'    <mimic joint="{j.mimic[0]}" multiplier="{fmt(j.mimic[1])}" offset="{fmt(j.mimic[2])}"/>')
    out.append("  </joint>")
    return out


_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _tk(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k, ensure_ascii=False)


def _tv(v) -> str:
    """A value as TOML."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        s = fmt(v)
        return s if any(c in s for c in ".en") else s + ".0"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_tv(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_tk(k)} = {_tv(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def _toml_table(name: str, d: dict) -> list[str]:
    plain = {k: v for k, v in d.items() if not isinstance(v, dict)}
    subs = {k: v for k, v in d.items() if isinstance(v, dict)}
    lines = ["", f"[{name}]"] + [f"{_tk(k)} = {_tv(v)}" for k, v in plain.items()]
    for k, v in subs.items():
        lines += _toml_table(f"{name}.{_tk(k)}", v)
    return lines


# ----------------------------------------------------------------------------------------------
# building blocks
# ----------------------------------------------------------------------------------------------


def T_of(R=None, p=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = p
    return T


def Tx(a: float) -> np.ndarray:
    return T_of(p=(a, 0.0, 0.0))


def Rx_T(a: float) -> np.ndarray:
    return T_of(rot_x(a))


@dataclass
class Seg:
    """One joint + the link it moves. The link frame is the D-H frame after the joint rotation."""

    joint: str
    link: str
    origin: np.ndarray  # constant transform from the previous link frame to this joint frame
    lower: float
    upper: float
    effort: float
    velocity: float
    length: float  # extent of the link along its x axis (phalanx); 0 for a knuckle
    radius: float
    mass: float
    rgba: tuple
    material: str
    mimic: tuple | None = None
    fingertip: bool = False  # last phalanx: cylinder shortened by the radius + a fingertip sphere
    tip_rgba: tuple | None = None
    face: str = "+y"  # grasping face of the link (for sensor sites): +y for phalanges


def phalanx_link(h: Hand, s: Seg) -> None:
    """A phalanx: cylinder along +x from the joint to `length`; fingertip sphere on the last one."""
    r, L = s.radius, s.length
    prims = [Prim("sphere", (r,), (0, 0, 0), (0, 0, 0), s.rgba, s.material + "_joint", collide=False)]
    if L <= 0:  # knuckle between two intersecting joint axes
        prims = [Prim("sphere", (r,), (0, 0, 0), (0, 0, 0), s.rgba, s.material)]
        h.link(s.link, prims, s.mass, (0, 0, 0), sphere_inertia(s.mass, r))
        return
    body = L - r if s.fingertip else L
    prims.append(Prim("cylinder", (r, body), (body / 2, 0, 0), ALONG_X, s.rgba, s.material))
    if s.fingertip:
        prims.append(Prim("sphere", (r,), (L - r, 0, 0), (0, 0, 0), s.tip_rgba, s.material + "_tip"))
    R = rot_y(math.pi / 2)  # local z -> x
    I = R @ cyl_inertia(s.mass, r, L) @ R.T
    h.link(s.link, prims, s.mass, (L / 2, 0, 0), I)


def chain(h: Hand, parent: str, segs: list[Seg], tip_link: str, tip_T: np.ndarray) -> None:
    prev = parent
    for s in segs:
        phalanx_link(h, s)
        h.revolute(s.joint, prev, s.link, s.origin, s.lower, s.upper, s.effort, s.velocity, mimic=s.mimic)
        prev = s.link
    h.link(tip_link)
    h.fixed(tip_link + "_joint", prev, tip_link, tip_T)


def planar_segs(names, lengths, radii, masses, limits, efforts, velocity, hue, mimics=None, start=0.0):
    """Segments of a planar finger: T_base_tip = Rz(q1) Tx(l1) Rz(q2) Tx(l2) ... Tx(ln)."""
    n = len(lengths)
    segs = []
    for i in range(n):
        jn, ln, mat = names[i]
        segs.append(
            Seg(
                joint=jn,
                link=ln,
                origin=np.eye(4) if i == 0 else Tx(lengths[i - 1]),
                lower=limits[i][0],
                upper=limits[i][1],
                effort=efforts[i],
                velocity=velocity,
                length=lengths[i],
                radius=radii[i],
                mass=masses[i],
                rgba=shade(hue, start + (1 - start) * i / max(1, n - 1) * 0.8),
                material=mat,
                mimic=(mimics or [None] * n)[i],
                fingertip=i == n - 1,
                tip_rgba=shade(hue, 1.0),
            )
        )
    return segs


def base_frame(h: Hand, finger: str, parent: str, T: np.ndarray) -> str:
    name = f"{finger}_base"
    h.link(name)
    h.fixed(name + "_joint", parent, name, T)
    return name


def cyl_z_link(h: Hand, name, r, z0, z1, mass, rgba, material, extra=()):
    """A link whose main body is a vertical cylinder from z0 to z1 (link frame)."""
    length = z1 - z0
    prims = [Prim("cylinder", (r, length), (0, 0, (z0 + z1) / 2), (0, 0, 0), rgba, material)] + list(extra)
    return h.link(name, prims, mass, (0, 0, (z0 + z1) / 2), cyl_inertia(mass, r, length))


def preset(h: Hand, name, obj, size, mass, xyz, R, open_q, fingers, note, *, mu, margin=1.2, gravity=(0.0, 0.0, -G)):
    """One `[[grasp_presets]]` entry: the document's object, where it sits in the open hand, and its load
    case — friction coefficient `mu`, cone margin `margin` (λ, document 000's 1.2 by default) and the
    gravity vector in the hand base frame (m/s², default: fingers pointing up, weight along −z)."""
    h.presets.append(
        {
            "name": name,
            "object": obj,
            "size": [float(s) for s in size],
            "mass": float(mass),
            "xyz": [float(v) for v in xyz],
            "quat_wxyz": [float(v) for v in quat_wxyz_of(R)],
            "open_q": {k: float(v) for k, v in open_q.items()},
            "fingers": list(fingers),
            "mu": float(mu),
            "margin": float(margin),
            "gravity": [float(g) for g in gravity],
            "note": note,
        }
    )


# ----------------------------------------------------------------------------------------------
# 1. tri8 — document 000
# ----------------------------------------------------------------------------------------------


def build_tri8() -> Hand:
    h = Hand(
        "tri8",
        "Compact three-fingered hand, 8 DOF",
        "000_680ecb70eb6877ec.txt",
        "Fully actuated three-fingered hand (Maxon DC motors): a middle finger fixed to the palm with two "
        "flexion joints, and two outer fingers that each add a base side-sway (spread) joint about their "
        "long axis, Barrett-like (2 + 3 + 3 = 8 DOF).",
    )
    D = "document 000"
    l1 = h.p(
        "proximal phalanx length l1 (all fingers)",
        55,
        "mm",
        f"{D}: 'proximal joint length is 55mm'; 'the flexion joints of the three fingers are identical'",
    )
    l2 = h.p("distal phalanx length l2 (all fingers)", 35, "mm", f"{D}: 'distal joint length is 35mm'")
    a_op = h.p("operational range of A (proximal flexion)", [-30, 0], "deg", f"{D}: 'A ∈ [−30°, 0]'")
    b_op = h.p("operational range of B (distal flexion)", [30, 60], "deg", f"{D}: 'B ∈ [30°, 60°]'")
    a_lim = h.p(
        "mechanical range of the proximal flexion joint (= A)",
        [-45, 90],
        "deg",
        "assumed: wider than the operational A range on both sides so the hand can also wrap (power / "
        "enveloping grasps, which 000 claims)",
    )
    b_lim = h.p(
        "mechanical range of the distal flexion joint (= B)",
        [0, 90],
        "deg",
        "assumed: contains the operational B range; straight to a right angle",
    )
    sp_lim = h.p(
        "spread range of the outer fingers",
        [-90, 90],
        "deg",
        "assumed: 000 gives no number; ±90° lets the outer fingers face each other (two-finger pinch) "
        "or the middle finger (parallel) or the 120° layout (at +60°)",
    )
    r1 = h.p(
        "proximal phalanx radius (collision cylinder)",
        9,
        "mm",
        "assumed: a joint housing around a Ø10 mm Maxon motor + gearhead, '4mm clearance' (000)",
    )
    r2 = h.p("distal phalanx / fingertip radius", 8, "mm", "assumed")
    m1 = h.p(
        "proximal phalanx mass m1",
        15,
        "g",
        "assumed: aluminium housing + motor; chosen so 000's Lagrange gravity torque at a horizontal finger, "
        "(m1/2 + m2) g l1 + m2 g l2 / 2 = 11.2 mN·m, matches 000's peak torque 11.23 mN·m",
    )
    m2 = h.p("distal phalanx mass m2", 10, "g", "assumed (see m1)")
    mk = h.p("outer-finger knuckle (spread housing) mass", 20, "g", "assumed: worm-gear housing")
    mp = h.p("palm mass", 120, "g", "assumed")
    mb = h.p("base mass (houses the two spread motors)", 250, "g", "assumed")
    tau1 = h.p(
        "torque limit, proximal flexion motors",
        0.10,
        "N·m",
        "assumed: 000's grasp forces are ≈0.6 N at ≤0.09 m from the proximal axis (0.054 N·m) and its "
        "dynamic torques peak at 11.23 mN·m; 0.10 N·m leaves ≈1.8× margin on the static case",
    )
    tau2 = h.p(
        "torque limit, distal flexion motors",
        0.05,
        "N·m",
        "assumed: 0.6 N at ≤0.035 m from the distal axis is 0.021 N·m; 0.05 N·m ≈2.4× margin",
    )
    tau_s = h.p(
        "torque limit, spread motors (worm gear)",
        0.10,
        "N·m",
        "assumed: a 0.6 N tangential tip force at ≤0.09 m from the spread axis is 0.054 N·m",
    )
    vel = h.p("joint velocity limit", 3.0, "rad/s", "assumed (000's drives move through their range in ~3 s)")
    base_r = h.p("base radius", 45, "mm", "assumed")
    base_h = h.p("base height (hand base frame at its bottom face)", 35, "mm", "assumed")
    palm_h = h.p("palm plate thickness", 10, "mm", "assumed")
    palm_margin = h.p("palm plate overhang beyond the finger-base circle", 14, "mm", "assumed")
    kn_h = h.p("knuckle height: palm top to the proximal flexion axis", 13, "mm", "assumed")
    kn_r = h.p("knuckle (spread housing) radius", 11, "mm", "assumed")
    a_mid = h.p("design posture A for the finger-base circle", -15, "deg", "mid of 000's operational A range")
    b_mid = h.p("design posture B for the finger-base circle", 45, "deg", "mid of 000's operational B range")
    sphere_d = h.p("grasped sphere diameter", 60, "mm", f"{D}: 'grasping a sphere of diameter 60mm'")
    f0 = h.p("external wrench F0 (force part)", [0.15, 0.173, 0.3], "N", f"{D}: F0 = [0.15, 0.173, 0.3, 0, 0, 0]^T")
    mu = h.p("friction coefficient", 0.3, "-", f"{D}: μ = 0.3")

    # the finger-base circle: at A_mid, B_mid the fingertip sphere touches the Ø60 sphere on its
    # horizontal great circle (000: 'contact points ... placed uniformly on a great circle').
    R_obj = sphere_d / 2
    inward = l1 * math.sin(a_mid) + (l2 - r2) * math.sin(a_mid + b_mid)
    along = l1 * math.cos(a_mid) + (l2 - r2) * math.cos(a_mid + b_mid)
    R_b = R_obj + r2 + inward
    z_palm = base_h + palm_h
    z_flex = z_palm + kn_h
    h.notes += [
        "## Layout and frames",
        "",
        "Gripper-like: hand base frame at the bottom of the base, +z up through the palm; the fingers stand "
        "up along +z and close toward the hand's z axis over the palm (objects held above the palm, z > 0). "
        f"The middle finger sits at (x, y) = (−{R_b * 1000:.2f}, 0) mm and closes toward +x; the two outer "
        f"fingers sit side by side on the opposite side at ±60° on the same circle of radius {R_b * 1000:.2f} mm "
        "(`left` at +y, `right` at −y). At spread 0 they face the middle finger (parallel planes); positive "
        "spread turns both toward each other (the `left` spread axis is +z, the `right` one −z); at +60° the "
        "three fingers are in the 120° layout and all close toward the hand axis; at +90° the outer fingers "
        "face each other. The circle radius is derived, not chosen: at the middle of 000's operational ranges "
        f"(A = {a_mid / DEG:g}°, B = {b_mid / DEG:g}°) the fingertip sphere touches the Ø60 mm sphere on its "
        "horizontal great circle.",
        "",
        "**Mapping of 000's planar model onto the joints.** 000 models a finger as a planar two-link "
        "(x = l1 cos A + l2 cos(A+B), y = l1 sin A + l2 sin(A+B); its (J^T)^−1 is that model's). Here "
        "`<f>_mcp` = A and `<f>_ip` = B exactly (same zero, same sign): zero = straight finger along the "
        "base frame's x axis (+z of the hand), positive = toward the base frame's y axis = the closing side. "
        "`<f>_base` is the planar model's frame (x along the straight finger, y toward the closing side, z the "
        "flexion axis) and `<f>_tip` its end frame, so T_base_tip = Rz(A)·Tx(l1)·Rz(B)·Tx(l2). 000's planar "
        "frame has gravity along −y (its potential energy uses l1 sin A); in the hand here gravity is "
        "whatever the wrist pose makes it. The operational ranges A ∈ [−30°, 0], B ∈ [30°, 60°] therefore "
        "describe a fingertip (pinch) posture: proximal links leaning outward, distal links bent inward.",
        "",
        "Collision geometry: cylinders for the phalanges, a sphere at each fingertip (the distal cylinder "
        "stops one radius short of the tip and the sphere ends exactly at the tip frame). Masses and inertias "
        "are assumptions (uniform solid cylinders of the stated mass).",
        "",
        "## What 000 leaves open or gets wrong",
        "",
        "- 000 gives no spread range, no mechanical flexion limits, no masses and no motor torque ratings; "
        "all are assumed above.",
        "- 000's kinetic energy has m1 where the usual derivation has m2 in the two cross terms "
        "(½ m1 l1 l2 c2 Ȧ² and ½ m1 l1 l2 c2 ȦḂ), and it writes the distal kinetic energy with Ḃ instead of "
        "(Ȧ+Ḃ); its torque equations T1, T2 are nevertheless the standard two-link ones (with m2). The URDF "
        "is exact rigid-body dynamics, so it reproduces the torque equations, not the printed K.",
        "- The external wrench is written [0.15, 0.173, 0.3, 0, 0, 0] with 'forces in N, moments in Nmm'; "
        "its magnitude 0.378 N is the weight of 38.5 g, which is the preset's mass (assumed; 000 gives none).",
        "- 000's printed final forces are not checked here (grasp-force code's job; see DESIGN.md).",
    ]

    h.link(
        "base",
        [Prim("cylinder", (base_r, base_h), (0, 0, base_h / 2), (0, 0, 0), GREY_BASE, "base")],
        mb,
        (0, 0, base_h / 2),
        cyl_inertia(mb, base_r, base_h),
    )
    palm_r = R_b + palm_margin
    mid_block = Prim(
        "box", (2 * kn_r, 2 * kn_r, kn_h), (-R_b, 0, z_palm + kn_h / 2), (0, 0, 0), GREY_MOUNT, "middle_mount"
    )
    h.link(
        "palm",
        [Prim("cylinder", (palm_r, palm_h), (0, 0, base_h + palm_h / 2), (0, 0, 0), GREY_PALM, "palm"), mid_block],
        mp,
        (0, 0, base_h + palm_h / 2),
        cyl_inertia(mp, palm_r, palm_h),
    )
    h.fixed("palm_joint", "base", "palm", np.eye(4))

    hues = {"middle": 0.60, "left": 0.33, "right": 0.02}
    flex_prov_a = f"{D}: operational A ∈ [−30°, 0] (here the joint value is A); mechanical limits assumed wider"
    flex_prov_b = f"{D}: operational B ∈ [30°, 60°] (here the joint value is B); mechanical limits assumed wider"
    t1p = "assumed Maxon motor + gearhead rating (000: grasp ≈0.6 N at ≈0.09 m, torque peak 11.23 mN·m)"

    def finger(name, parent, T_base, knuckle_links):
        b = base_frame(h, name, parent, T_base)
        segs = planar_segs(
            [
                (f"{name}_mcp", f"{name}_proximal", f"{name}_proximal"),
                (f"{name}_ip", f"{name}_distal", f"{name}_distal"),
            ],
            [l1, l2],
            [r1, r2],
            [m1, m2],
            [a_lim, b_lim],
            [tau1, tau2],
            vel,
            hues[name],
        )
        chain(h, b, segs, f"{name}_tip", Tx(l2))
        h.fingers.append(
            {"name": name, "links": knuckle_links + [f"{name}_proximal", f"{name}_distal"], "tip_link": f"{name}_tip"}
        )
        h.meta(f"{name}_mcp", "motor", flex_prov_a, tau1, t1p)
        h.meta(f"{name}_ip", "motor", flex_prov_b, tau2, t1p)

    # middle finger: fixed to the palm; base frame x = +z (finger), y = +x (closing), z = +y (axis)
    R_mid = np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).astype(float)
    finger("middle", "palm", T_of(R_mid, (-R_b, 0, z_flex)), [])
    # outer fingers: spread joint at the palm top, knuckle, then the planar finger (closing toward -x at 0)
    R_out = np.column_stack([[0, 0, 1], [-1, 0, 0], [0, -1, 0]]).astype(float)
    for name, sy, axis in (("left", 1.0, (0, 0, 1)), ("right", -1.0, (0, 0, -1))):
        kn = f"{name}_knuckle"
        cyl_z_link(h, kn, kn_r, 0.0, kn_h, mk, shade(hues[name], KNUCKLE_SHADE), kn)
        pos = (R_b * math.cos(60 * DEG), sy * R_b * math.sin(60 * DEG), z_palm)
        h.revolute(f"{name}_spread", "palm", kn, T_of(None, pos), sp_lim[0], sp_lim[1], tau_s, vel, axis=axis)
        finger(name, kn, T_of(R_out, (0, 0, kn_h)), [kn])
    # order joints as the fingers: middle, left (spread, mcp, ip), right (...)
    h.meta(
        "left_spread",
        "motor",
        "assumed (000 gives no spread range)",
        tau_s,
        "assumed worm-gear drive (0.6 N at ≤0.09 m)",
    )
    h.meta(
        "right_spread",
        "motor",
        "assumed (000 gives no spread range)",
        tau_s,
        "assumed worm-gear drive (0.6 N at ≤0.09 m)",
    )
    for i, jn in enumerate(
        ["middle_mcp", "middle_ip", "left_spread", "left_mcp", "left_ip", "right_spread", "right_mcp", "right_ip"]
    ):
        h.actuators.append({"name": f"M{i + 1}", "joints": [jn]})

    # preset: the Ø60 sphere, three fingertips on its horizontal great circle, 120° layout
    z_obj = z_flex + along
    mass = float(np.linalg.norm(f0)) / G
    preset(
        h,
        "sphere60",
        "sphere",
        [R_obj],
        mass,
        (0.0, 0.0, z_obj),
        np.eye(3),
        {
            "middle_mcp": a_op[0],
            "middle_ip": b_op[0],
            "left_spread": 60 * DEG,
            "left_mcp": a_op[0],
            "left_ip": b_op[0],
            "right_spread": 60 * DEG,
            "right_mcp": a_op[0],
            "right_ip": b_op[0],
        },
        ["middle", "left", "right"],
        "000's sphere, centred on the hand axis at the height where the fingertips touch its "
        "horizontal great circle at A = −15°, B = 45°; spreads at 60° (120° layout), open pose A = −30°, "
        "B = 30° (both ends of 000's operational ranges); closing A first touches the sphere within the "
        "operational range. Mass = |F0|/g (assumed), weight along −z (the hand points up).",
        mu=mu,
    )
    h.extra = {
        "planar_model": {
            "l1": l1,
            "l2": l2,
            "A_operational": a_op,
            "B_operational": b_op,
            "A_joint": "mcp",
            "B_joint": "ip",
        },
        "grasp_000": {
            "sphere_diameter": sphere_d,
            "mu": mu,
            "F0": list(f0) + [0.0, 0.0, 0.0],
            "F0_note": "000: forces in N, moments in N·mm (all zero)",
            "alpha0": 0.3,
            "beta": 1.2,
            "lambda": 1.2,
            "printed_final_forces_N": {
                "F_P1": [-0.025, 0.1, 0.59],
                "F_P2": [0.075, 0.1, 0.54],
                "F_P3": [-0.05, 0.1, 0.46],
            },
        },
        "dynamics_000": {
            "torque_table_time_s": [0.5, 1.0, 1.5, 2.0, 2.5],
            "torque_theory_Nm": [0.00421, -0.00188, -0.00897, 0.00654, 0.01123],
            "torque_adams_Nm": [0.00435, -0.00201, -0.00912, 0.0064, 0.01108],
        },
        "layout": {"finger_base_circle_radius": R_b, "flexion_axis_height": z_flex},
    }
    return h


# ----------------------------------------------------------------------------------------------
# 2. quad4 — document 001
# ----------------------------------------------------------------------------------------------


def build_quad4() -> Hand:
    h = Hand(
        "quad4",
        "Anthropomorphic four-fingered hand (thumb, index, middle, ring), 9 actuated / 13 joints",
        "001_a67787d8d38f55fc.txt",
        "Four fingers of three phalanges each; thumb with a two-DOF MCP (abduction + flexion) and a PIP, the "
        "other fingers MCP + PIP flexion; every DIP follows its PIP 1:1 through the '∞-shaped' steel-wire "
        "coupling. Designed to hold a 3 kg aluminium cylinder in a power grasp.",
    )
    D = "document 001"
    # --- dimensions (001 prints no numbers: human proportions assumed) ---
    hum = "assumed: human-like proportions (001 only says the hand mirrors human proportions)"
    tL = h.p("thumb phalanx lengths L1, L2, L3 (proximal, medial, distal)", [45, 35, 28], "mm", hum)
    iL = h.p("index phalanx lengths (proximal, medial, distal)", [46, 27, 22], "mm", hum)
    mL = h.p("middle phalanx lengths (proximal, medial, distal)", [50, 31, 23], "mm", hum)
    rL = h.p("ring phalanx lengths (proximal, medial, distal)", [47, 30, 22], "mm", hum)
    t_r = h.p("thumb phalanx radius", 10, "mm", "assumed")
    f_r = h.p("finger phalanx radius (distal: 8 mm)", 9, "mm", "assumed: human finger ≈ Ø18 mm")
    f_rd = h.p("finger distal / fingertip radius", 8, "mm", "assumed")
    palm_size = h.p("palm box (thickness x, width y, length z)", [24, 76, 95], "mm", "assumed, human-like")
    wrist = h.p("wrist flange (radius, height); hand base frame at its bottom", [26, 20], "mm", "assumed")
    mcp_z = h.p(
        "finger MCP heights above the wrist (index, middle, ring)",
        [113, 115, 111],
        "mm",
        "assumed: palm length + a human-like stagger",
    )
    mcp_y = h.p(
        "finger MCP lateral positions y (index, middle, ring)",
        [23, 0, -23],
        "mm",
        "assumed: 23 mm pitch (Ø18 phalanges, 5 mm gaps); thumb side is +y (a right hand)",
    )
    th_pos = h.p(
        "thumb D-H base origin (x, y, z)",
        [24, 30, 42],
        "mm",
        "assumed: on the thenar block, in front of the palm at its lower radial corner",
    )
    th_x = h.p(
        "thumb D-H base x0 (thumb direction at θ1 = θ2 = 0), unnormalised",
        [1.0, 0.35, 0.25],
        "-",
        "assumed: pointing out of the palm (+x), a little radial and up",
    )
    th_z = h.p(
        "thumb D-H base z0 hint (abduction axis = flexion direction), unnormalised",
        [0.0, -0.35, 1.0],
        "-",
        "assumed: up the palm and a little across it, so flexion curls the thumb up toward the fingers",
    )
    # --- ranges: 001 prints none ---
    r_abd = h.p(
        "thumb θ1 (MCP abduction) range",
        [-20, 60],
        "deg",
        "assumed (001 gives no ranges): 0 = thumb out of the palm, + = toward the radial side",
    )
    r_flex = h.p("MCP flexion range (thumb θ2 and fingers)", [0, 90], "deg", "assumed (001 gives no ranges)")
    r_pip = h.p(
        "PIP flexion range (thumb θ3 and fingers); DIP = PIP",
        [0, 90],
        "deg",
        "assumed (001 gives no ranges); DIP range = PIP range through the 1:1 coupling (001)",
    )
    # --- torques: must allow 001's STEP torques ---
    t_abd = h.p(
        "torque limit, thumb abduction",
        1.0,
        "N·m",
        "assumed: ≥ 001's largest thumb STEP torque 700 N·mm, in case τ1,1 is the abduction joint",
    )
    t_tm = h.p(
        "torque limit, thumb MCP flexion",
        1.0,
        "N·m",
        "001: thumb STEP torque τ1,1 reaches −700 N·mm (sign: 001's frame); 1.0 N·m ≥ 0.7 N·m",
    )
    t_tp = h.p(
        "torque limit, thumb PIP (drives the DIP through the wire)",
        0.5,
        "N·m",
        "001: thumb STEP torque τ1,2 reaches −300 N·mm; 0.5 N·m ≥ 0.3 N·m",
    )
    t_fm = h.p("torque limit, finger MCP flexion", 0.3, "N·m", "001: τi,1 = STEP(.., 30, 5, 200) N·mm; 0.3 ≥ 0.2 N·m")
    t_fp = h.p(
        "torque limit, finger PIP (drives the DIP)", 0.1, "N·m", "001: τi,2 = STEP(.., 20, 1, 70) N·mm; 0.1 ≥ 0.07 N·m"
    )
    vel = h.p("joint velocity limit", 3.0, "rad/s", "assumed")
    tm = h.p(
        "thumb masses (knuckle, proximal, medial, distal)",
        [10, 40, 28, 16],
        "g",
        "assumed: LY12 aluminium phalange plates (001) with joint hardware",
    )
    fm = h.p("finger masses (proximal, medial, distal)", [30, 20, 12], "g", "assumed: LY12 aluminium plates")
    pm = h.p("palm mass (houses the motors)", 350, "g", "assumed")
    bm = h.p("wrist flange mass", 150, "g", "assumed")
    cyl_r = h.p("power-grasp cylinder radius", 35, "mm", "assumed (001 gives the mass only)")
    cyl_m = h.p("power-grasp cylinder mass", 3, "kg", f"{D}: 'a 3 kg aluminum cylinder'")
    rho = h.p("aluminium density", 2700, "kg/m^3", "assumed (001: 'aluminum cylinder'; LY12 ≈ 2780)")
    cyl_gap = h.p(
        "cylinder clearance to the palm front in the open pose",
        0.5,
        "mm",
        "assumed: resting on the palm, inside the 1 mm contact band (a power grasp loads the palm)",
    )
    cyl_mu = h.p("friction coefficient, phalanx pads on aluminium", 0.5, "-", "assumed (001 states no μ)")
    z_c = h.p(
        "cylinder centre height",
        100,
        "mm",
        "assumed: above the open thumb, in front of the palm's upper half (test: no overlap when open)",
    )

    h.notes += [
        "## Layout and frames",
        "",
        "Anthropomorphic right hand: hand base frame at the wrist, fingers along +z, palm facing +x (objects "
        "are held in front of the palm, x > 0), thumb on the +y side. Index, middle and ring flex about +y "
        "(positive flexion moves the finger toward +x, i.e. closes it); their `<f>_base` frames sit on the MCP "
        "axes with x = +z (along the straight finger), y = +x (closing side), z = +y (flexion axis), so "
        "T_base_tip = Rz(q_mcp)·Tx(l1)·Rz(q_pip)·Tx(l2)·Rz(q_dip)·Tx(l3) with q_dip = q_pip.",
        "",
        "**Thumb: 001's D-H, exactly.** `thumb_base` is 001's frame 0 and `thumb_tip` its frame 4: "
        "T_base_tip = Rz(θ1)·Rx(π/2) · Rz(θ2)·Tx(L1) · Rz(θ3)·Tx(L2) · Rz(θ4)·Tx(L3), θ4 = θ3 (`thumb_dip` "
        "mimics `thumb_pip`). This is standard D-H with a = (0, L1, L2, L3), α = (π/2, 0, 0, 0), d = 0 and "
        "reproduces 001's printed 0_4R and 0_4P to machine precision (tested). The joint axes are the D-H "
        "z axes: θ1 (`thumb_abd`) turns about z0, θ2 (`thumb_mcp`) about z1 = Rz(θ1)·(−y0), and θ2 > 0 "
        "moves the thumb toward +z0 — so z0 is both the abduction axis and the direction the thumb flexes "
        "toward. `thumb_base` is placed on the thenar with z0 pointing up the palm (tilted across it) and x0 "
        "pointing out of the palm: flexion curls the thumb up toward the fingers (opposition), abduction "
        "swings it from in front of the palm (θ1 = 0) toward the radial side (θ1 > 0).",
        "",
        "**001's table headings are wrong for its matrices.** The table is headed a_{i−1}, α_{i−1} (modified "
        "D-H, Craig). Read that way (T = Rx(α_{i−1})·Tx(a_{i−1})·Rz(θi) per row) the rows give a planar "
        "3-link chain whose first joint is θ1: p = Rx(π/2)·(L1 c1 + L2 c12 + L3 c123, L1 s1 + L2 s12 + "
        "L3 s123, 0) — not the printed 0_4P (which has c1, s1 factored out and L1 c2) — and the frame-4 "
        "origin would sit at joint 4, not at the fingertip. Only the standard-D-H reading "
        "(a_i, α_i per row) reproduces the printed matrices; tests/core/test_hand_files.py checks both "
        "claims numerically.",
        "",
        "**Signs of 001's STEP torques.** 001 drives the thumb with negative torques (−100 … −700 and "
        "−30 … −300 N·mm) and the fingers with positive ones: in 001's frames closing the thumb is the "
        "negative direction. Here positive flexion closes every finger including the thumb, so 001's thumb "
        "torques enter with their sign flipped; the limits are on magnitudes. 001 does not say whether "
        "τ1,1 is the abduction or the MCP-flexion joint; the thumb limits (1.0, 1.0, 0.5 N·m) allow either "
        "reading.",
        "",
        'Coupled DIP joints carry `<mimic multiplier="1" offset="0"/>` and, as URDF effort, the '
        "torque of the PIP motor that drives them through the wire; they have no motor of their own.",
        "",
        "## What 001 leaves open or gets wrong",
        "",
        "- No phalanx lengths, joint ranges, masses or motor ratings: all assumed above.",
        "- Modified-D-H table headings vs standard-D-H matrices (above).",
        "- The contact-force table gives the thumb proximal 30.0 N and medial 21.0 N (the 'Medial' row has "
        "lost its finger cell), but the FEA paragraph applies '30 N on the medial phalanx and 21 N on the "
        "proximal phalanx' — the two are swapped.",
        "- The power grasp claims a friction force > 30 N from normal forces summing to 30.0 + 21.0 + 10.0 + "
        "9.6 + 9.2 = 79.8 N without stating μ; holding 29.4 N needs μ ≥ 0.37 if all normals counted fully.",
        f"- The cylinder's size is not given; the preset uses r = 35 mm and L = m/(ρπr²) = "
        f"{cyl_m / (rho * math.pi * cyl_r**2) * 1000:.1f} mm for m = 3 kg, ρ = 2700 kg/m³.",
        "- 001 does not say which way gravity points. Its text ('the frictional forces necessary to balance the "
        "object's weight') implies the weight along the cylinder axis, tangent to every contact. Two presets "
        "hold the two load cases (tests/core/test_presets.py): `cylinder3kg`, palm up (gravity −x): feasible, the "
        "palm carries the weight; `cylinder3kg_friction`, axis vertical, thumb up (gravity −y): **infeasible** "
        "within the assumed limits at μ = 0.5 — with λ = 1.2 index_mcp needs 2.7 N·m (limit 0.3), index_pip 1.3 "
        "(0.1), thumb_mcp 3.7 (1.0); the grasp's maximum payload is 0.35 kg (0.59 kg at λ = 1). The limits "
        "cover 001's STEP torques (0.2 / 0.07 N·m on the fingers), so either 001's contacts sit much closer to "
        "the joints than in this assumed geometry (its 10 N at 0.2 N·m means a 20 mm lever) or its motors are "
        "stronger than the torques it prints.",
    ]

    # --- palm ---
    px, py, pz = palm_size
    wr, wh = wrist
    h.link(
        "base",
        [Prim("cylinder", (wr, wh), (0, 0, wh / 2), (0, 0, 0), GREY_BASE, "base")],
        bm,
        (0, 0, wh / 2),
        cyl_inertia(bm, wr, wh),
    )
    thenar = Prim("box", (0.022, 0.030, 0.040), (0.008, 0.026, wh + 0.024), (0, 0, 0), GREY_PALM, "palm")
    h.link(
        "palm",
        [Prim("box", (px, py, pz), (0, 0, wh + pz / 2), (0, 0, 0), GREY_PALM, "palm"), thenar],
        pm,
        (0, 0, wh + pz / 2),
        box_inertia(pm, palm_size),
    )
    h.fixed("palm_joint", "base", "palm", np.eye(4))

    # --- thumb: D-H ---
    R0 = frame_from_axes(th_x, th_z)
    tb = base_frame(h, "thumb", "palm", T_of(R0, th_pos))
    hue = 0.0
    segs = [
        Seg(
            "thumb_abd",
            "thumb_knuckle",
            np.eye(4),
            r_abd[0],
            r_abd[1],
            t_abd,
            vel,
            0.0,
            t_r * 1.1,
            tm[0],
            shade(hue, 0.0),
            "thumb_knuckle",
        ),
        Seg(
            "thumb_mcp",
            "thumb_proximal",
            Rx_T(math.pi / 2),
            r_flex[0],
            r_flex[1],
            t_tm,
            vel,
            tL[0],
            t_r,
            tm[1],
            shade(hue, 0.15),
            "thumb_proximal",
        ),
        Seg(
            "thumb_pip",
            "thumb_medial",
            Tx(tL[0]),
            r_pip[0],
            r_pip[1],
            t_tp,
            vel,
            tL[1],
            t_r,
            tm[2],
            shade(hue, 0.45),
            "thumb_medial",
        ),
        Seg(
            "thumb_dip",
            "thumb_distal",
            Tx(tL[1]),
            r_pip[0],
            r_pip[1],
            t_tp,
            vel,
            tL[2],
            t_r,
            tm[3],
            shade(hue, 0.75),
            "thumb_distal",
            mimic=("thumb_pip", 1.0, 0.0),
            fingertip=True,
            tip_rgba=shade(hue, 1.0),
        ),
    ]
    chain(h, tb, segs, "thumb_tip", Tx(tL[2]))
    h.fingers.append({"name": "thumb", "links": [s.link for s in segs], "tip_link": "thumb_tip"})
    rp = "assumed (001 gives no joint ranges)"
    tp = "assumed; covers 001's STEP torque (see README)"
    h.meta("thumb_abd", "motor", rp, t_abd, tp)
    h.meta("thumb_mcp", "motor", rp, t_tm, tp)
    h.meta("thumb_pip", "motor", rp, t_tp, tp)
    h.meta(
        "thumb_dip",
        "coupled",
        "= thumb_pip (001: θ4 = θ3, 1:1 wire coupling)",
        torque_provenance="no motor; URDF effort = the thumb_pip motor's limit (1:1 wire)",
    )

    # --- index, middle, ring: planar ---
    R_f = np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).astype(float)
    hues = {"index": 0.33, "middle": 0.60, "ring": 0.11}
    for (name, Ls), y, z in zip((("index", iL), ("middle", mL), ("ring", rL)), mcp_y, mcp_z, strict=True):
        b = base_frame(h, name, "palm", T_of(R_f, (0.0, y, z)))
        segs = planar_segs(
            [
                (f"{name}_mcp", f"{name}_proximal", f"{name}_proximal"),
                (f"{name}_pip", f"{name}_medial", f"{name}_medial"),
                (f"{name}_dip", f"{name}_distal", f"{name}_distal"),
            ],
            Ls,
            [f_r, f_r, f_rd],
            fm,
            [r_flex, r_pip, r_pip],
            [t_fm, t_fp, t_fp],
            vel,
            hues[name],
            mimics=[None, None, (f"{name}_pip", 1.0, 0.0)],
            start=0.1,
        )
        chain(h, b, segs, f"{name}_tip", Tx(Ls[2]))
        h.fingers.append({"name": name, "links": [s.link for s in segs], "tip_link": f"{name}_tip"})
        h.meta(f"{name}_mcp", "motor", rp, t_fm, tp)
        h.meta(f"{name}_pip", "motor", rp, t_fp, tp)
        h.meta(
            f"{name}_dip",
            "coupled",
            f"= {name}_pip (001: DIP coupled 1:1 to PIP)",
            torque_provenance=f"no motor; URDF effort = the {name}_pip motor's limit (1:1 wire)",
        )
    for i, jn in enumerate(
        [
            "thumb_abd",
            "thumb_mcp",
            "thumb_pip",
            "index_mcp",
            "index_pip",
            "middle_mcp",
            "middle_pip",
            "ring_mcp",
            "ring_pip",
        ]
    ):
        h.actuators.append({"name": f"M{i + 1}", "joints": [jn]})

    # --- preset: 3 kg aluminium cylinder, axis along y across the palm ---
    cyl_L = cyl_m / (rho * math.pi * cyl_r**2)
    x_c = px / 2 + cyl_r + cyl_gap
    cyl_q = {j: 0.0 for j in ("thumb_abd", "thumb_mcp", "thumb_pip", "index_mcp", "index_pip", "middle_mcp",
                              "middle_pip", "ring_mcp", "ring_pip")}
    cyl_place = (
        "001's 3 kg aluminium cylinder (r = 35 mm assumed, length from m = ρπr²L), axis along y across the "
        "palm, resting on it (0.5 mm) above the open thumb; the fingers wrap it from above, the thumb from "
        "below (power grasp). "
    )
    for name, load, gravity in (
        ("cylinder3kg", "Load case: palm up (gravity along −x, into the palm), so the palm carries the weight and "
         "the fingers hold the cylinder on it.", (-G, 0.0, 0.0)),
        ("cylinder3kg_friction", "Load case: 001's claim that friction balances the weight — cylinder axis "
         "vertical, thumb up (gravity along −y, tangent to every contact). Infeasible within the assumed motor "
         "limits: index_mcp and thumb_mcp saturate (see README).", (0.0, -G, 0.0)),
    ):
        preset(h, name, "cylinder", [cyl_r, cyl_L], cyl_m, (x_c, 0.0, z_c), rot_x(math.pi / 2), cyl_q,
               ["thumb", "index", "middle", "ring"], cyl_place + load, mu=cyl_mu, gravity=gravity)
    h.extra = {
        "thumb_dh_001": {
            "convention": "standard D-H (a_i, alpha_i per row); "
            "001's headings a_{i-1}, alpha_{i-1} do not give its matrices",
            "a": [0.0, tL[0], tL[1], tL[2]],
            "alpha": [math.pi / 2, 0.0, 0.0, 0.0],
            "d": [0.0, 0.0, 0.0, 0.0],
            "theta_joints": ["thumb_abd", "thumb_mcp", "thumb_pip", "thumb_dip"],
            "coupling": "theta4 = theta3",
        },
        "step_torques_001_Nm": {
            "thumb_1": [-0.1, -0.7],
            "thumb_2": [-0.03, -0.3],
            "finger_1": [0.03, 0.2],
            "finger_2": [0.02, 0.07],
            "note": "STEP(time, 0, start, t_end, end): thumb t_end 2 s and 3 s, fingers 5 s and 1 s",
        },
        "contact_forces_001_N": {
            "thumb_proximal": 30.0,
            "thumb_medial": 21.0,
            "index_proximal": 10.0,
            "middle_proximal": 9.6,
            "ring_proximal": 9.2,
        },
        "material_001": {
            "name": "LY12",
            "E": 71e9,
            "nu": 0.33,
            "yield": 260e6,
            "safety_factor": 1.5,
            "pin_stress_max": 4.86e6,
        },
    }
    return h


# ----------------------------------------------------------------------------------------------
# 3. tri9 — document 002
# ----------------------------------------------------------------------------------------------


def build_tri9() -> Hand:
    h = Hand(
        "tri9",
        "Three-fingered hand with rotatable wrist, 10 DOF",
        "002_fb4e7165a82b0a31.txt",
        "Three identical fully actuated fingers (proximal 60, middle 45, distal 35 mm, each joint 0–90°) on "
        "a rigid palm with a 360° rotatable wrist; the thumb opposes the index and middle fingers.",
    )
    D = "document 002, Table 1"
    Ls = h.p("phalanx lengths (proximal, medial, distal)", [60, 45, 35], "mm", f"{D}: 60, 45, 35 mm")
    rng = h.p("range of every finger joint", [0, 90], "deg", f"{D}: 0 – 90°")
    wr = h.p("wrist range", [-180, 180], "deg", "document 002: '360-degree rotatable wrist' → [−π, π]")
    rad = h.p("phalanx radii (proximal, medial, distal)", [10, 10, 9], "mm", "assumed")
    ms = h.p(
        "phalanx masses (proximal, medial, distal)",
        [45, 35, 25],
        "g",
        "assumed: aluminium phalanx with its own motor (002: each joint motor-driven)",
    )
    taus = h.p(
        "torque limits (proximal, medial, distal)",
        [1.5, 0.8, 0.4],
        "N·m",
        "assumed (002 gives none): each joint resists ≈10 N at the tip of the straight finger "
        "(10 N × 0.14, 0.08, 0.035 m)",
    )
    t_w = h.p("wrist torque limit", 2.0, "N·m", "assumed")
    vel = h.p("joint velocity limit", 2.0, "rad/s", "assumed")
    base = h.p("wrist housing (radius, height); hand base frame at its bottom", [35, 40], "mm", "assumed")
    palm = h.p("palm box (x, y, z)", [130, 90, 20], "mm", "assumed")
    d = h.p(
        "finger-base offset from the hand axis along x",
        50,
        "mm",
        "assumed: thumb at −x, index/middle at +x; room for the Ø70 mm cylinder between straight fingers",
    )
    s = h.p("index / middle offset along y", 25, "mm", "assumed (Ø20 phalanges, 5 mm gap)")
    pivot = h.p("flexion-axis height above the palm top", 10, "mm", "assumed")
    pm = h.p("palm mass", 400, "g", "assumed")
    bm = h.p("wrist housing mass", 300, "g", "assumed")
    cyl = h.p(
        "enveloping-grasp cylinder (radius, length)",
        [35, 120],
        "mm",
        "assumed (002 names no size): fits between the straight fingers with 5 mm clearance",
    )
    cyl_m = h.p("cylinder mass", 0.3, "kg", "assumed")
    gap = h.p("cylinder clearance above the palm in the open pose", 2, "mm", "assumed")

    h.notes += [
        "## Layout and frames",
        "",
        "Gripper-like: hand base frame at the bottom of the wrist housing, +z up; the `wrist` joint turns "
        "the palm about +z (the hand axis); the fingers stand up from the palm along +z and close toward the "
        "hand axis (objects held above the palm). The thumb sits at −x and closes toward +x; index (+y) and "
        "middle (−y) sit side by side at +x and close toward −x, opposing it.",
        "",
        "Each finger follows 002's planar model: `<f>_base` has x along the straight finger (+z), y toward "
        "the closing side, z the flexion axis, and T_base_tip = Rz(θ1)·Tx(l1)·Rz(θ2)·Tx(l2)·Rz(θ3)·Tx(l3) — "
        "the forward kinematics whose Jacobian 002 prints (tested). Joint values are 002's θ1…θ3 (0 = "
        "straight, positive closes).",
        "",
        "## What 002 leaves open or gets wrong",
        "",
        "- 002 says every joint is driven by its own motor (Table 1, 'fully actuated'), but its grasp model "
        "says 'the distal and middle joints are coupled (θ3 = θ2 for the thumb, θ6 = θ5 for the opposing "
        "fingers)'. The URDF follows the brief and Table 1: all nine finger joints independent (10 DOF with "
        "the wrist).",
        "- No torques, masses, palm size or object size: all assumed above.",
    ]
    bR, bH = base
    h.link(
        "base",
        [Prim("cylinder", (bR, bH), (0, 0, bH / 2), (0, 0, 0), GREY_BASE, "base")],
        bm,
        (0, 0, bH / 2),
        cyl_inertia(bm, bR, bH),
    )
    z_top = palm[2]  # palm frame origin at the wrist joint (top of the housing)
    mounts = [
        Prim("box", (0.024, 0.024, pivot), (sx * d, sy, z_top + pivot / 2), (0, 0, 0), GREY_MOUNT, "mount")
        for sx, sy in ((-1, 0.0), (1, s), (1, -s))
    ]
    h.link(
        "palm",
        [Prim("box", palm, (0, 0, palm[2] / 2), (0, 0, 0), GREY_PALM, "palm")] + mounts,
        pm,
        (0, 0, palm[2] / 2),
        box_inertia(pm, palm),
    )
    h.revolute("wrist", "base", "palm", T_of(None, (0, 0, bH)), wr[0], wr[1], t_w, vel)
    h.meta("wrist", "motor", "document 002: '360-degree rotatable wrist' → [−π, π]", t_w, "assumed")
    hues = {"thumb": 0.0, "index": 0.33, "middle": 0.60}
    R_th = np.column_stack([[0, 0, 1], [1, 0, 0], [0, 1, 0]]).astype(float)
    R_op = np.column_stack([[0, 0, 1], [-1, 0, 0], [0, -1, 0]]).astype(float)
    zf = z_top + pivot
    acts = ["wrist"]
    for name, pos, R in (("thumb", (-d, 0, zf), R_th), ("index", (d, s, zf), R_op), ("middle", (d, -s, zf), R_op)):
        b = base_frame(h, name, "palm", T_of(R, pos))
        segs = planar_segs(
            [
                (f"{name}_mcp", f"{name}_proximal", f"{name}_proximal"),
                (f"{name}_pip", f"{name}_medial", f"{name}_medial"),
                (f"{name}_dip", f"{name}_distal", f"{name}_distal"),
            ],
            Ls,
            rad,
            ms,
            [rng] * 3,
            taus,
            vel,
            hues[name],
            start=0.1,
        )
        chain(h, b, segs, f"{name}_tip", Tx(Ls[2]))
        h.fingers.append({"name": name, "links": [sg.link for sg in segs], "tip_link": f"{name}_tip"})
        for sg in segs:
            h.meta(sg.joint, "motor", "document 002, Table 1: 0 – 90°", sg.effort, "assumed (002 gives no torques)")
            acts.append(sg.joint)
    for i, jn in enumerate(acts):
        h.actuators.append({"name": f"M{i + 1}", "joints": [jn]})
    cr, cL = cyl
    z_c = bH + z_top + cr + gap
    preset(
        h,
        "cylinder_envelope",
        "cylinder",
        [cr, cL],
        cyl_m,
        (0.0, 0.0, z_c),
        rot_x(math.pi / 2),
        {j.name: 0.0 for j in h.movable()},
        ["thumb", "index", "middle"],
        "Enveloping grasp (002): cylinder axis along y, lying 2 mm above the palm between the straight "
        "fingers; closing proximal, then middle, then distal joints wraps thumb against index + middle, "
        "with the palm as the supporting contact (palm up: weight along −z). Size and mass assumed.",
        mu=h.p("friction coefficient, phalanges on the cylinder", 0.5, "-", "assumed (002 states no μ)"),
    )
    h.extra = {
        "planar_model": {
            "lengths": Ls,
            "range": rng,
            "jacobian": "J = [[-l1 s1 - l2 s12 - l3 s123, -l2 s12 - l3 s123, -l3 s123], "
            "[l1 c1 + l2 c12 + l3 c123, l2 c12 + l3 c123, l3 c123]]",
        },
        "layout": {"finger_offset_x": d, "finger_offset_y": s},
    }
    return h


# ----------------------------------------------------------------------------------------------
# 4. linkage3 — document 003
# ----------------------------------------------------------------------------------------------


def build_linkage3() -> Hand:
    h = Hand(
        "linkage3",
        "Underactuated linkage hand with variable palm, 10 DOF / 4 actuators",
        "003_c04659a870a4ef1f.txt",
        "Three modular linkage-driven fingers (phalanges 45 / 30 / 24 mm) on a 59 mm variable palm on which "
        "two fingers turn oppositely under one palm actuator; modelled as its open kinematic chain (θ1 "
        "motor-driven, θ2, θ3 passive spring-loaded).",
    )
    D = "document 003"
    Ls = h.p("phalanx lengths l1, l2, l3", [45, 30, 24], "mm", f"{D}: l1 = 45, l2 = 30, l3 = 24 mm")
    t1 = h.p("θ1 range (from the palm plane, 90° = perpendicular)", [70, 120], "deg", f"{D}: 70° ≤ θ1 ≤ 120°")
    t2 = h.p("θ2 range", [0, 90], "deg", f"{D}: 0° ≤ θ2 ≤ 90°")
    t3 = h.p("θ3 range", [0, 90], "deg", f"{D}: 0° ≤ θ3 ≤ 90°")
    T = h.p("finger driving torque T_o1p1", 1000, "N·mm", f"{D}: T_o1p1 = 1000 N·mm")
    palm_len = h.p("palm length", 59, "mm", f"{D}: 'we set the palm length to 59 mm' (0.4–0.6 × 99 mm finger)")
    pr = h.p(
        "palm-rotation range of the two turning fingers",
        [0, 90],
        "deg",
        "assumed (003 gives none): 0 = three-finger parallel, 60° = three-finger opposing (120°), "
        "90° = two-finger opposing",
    )
    t_palm = h.p("palm actuator torque limit", 0.5, "N·m", "assumed (003 gives none)")
    vel = h.p("joint velocity limit", 2.0, "rad/s", "assumed (003: step(time, 0, 0.5, 1000) — full torque in 0.5 s)")
    rad = h.p("phalanx radii", [8, 8, 7], "mm", "assumed")
    ms = h.p("phalanx masses", [20, 14, 10], "g", "assumed: aluminium links")
    mm_ = h.p("turning finger mount mass (with finger motor)", 40, "g", "assumed")
    base = h.p("base (radius, height); hand base frame at its bottom", [40, 15], "mm", "assumed")
    palm_box = h.p("palm box (x, y, z)", [96, 100, 15], "mm", "assumed")
    pivot = h.p("θ1 pivot height above the palm top", 10, "mm", "assumed")
    pm = h.p("palm mass", 200, "g", "assumed")
    bm = h.p("base mass", 150, "g", "assumed")
    sph = h.p("medium sphere radius", 35, "mm", f"{D}: 'enveloping a sphere of radius 35 mm'")
    sph_m = h.p("sphere mass", 0.2, "kg", "assumed (003 gives none)")
    gap = h.p("sphere clearance above the palm in the open pose", 3, "mm", "assumed")
    springs = h.p("spring stiffnesses 1, 2, 3", [1, 0.7, 1.2], "N/mm", f"{D}: 1, 0.7, 1.2 N/mm")
    fb = h.p(
        "averaged four-bar variables a1, b1, c1, a2, b2, c2",
        [32.92, 40.57, 17.82, 30.14, 36.81, 13.14],
        "mm",
        f"{D}, Table 2, 'Average' row",
    )

    # the two turning fingers sit at (+palm_len/2, ±s); s is chosen so that at 60° palm rotation the three
    # fingers close toward one point (the 120° 'three-finger opposing' layout)
    xo = palm_len / 2
    c = xo / 3.0  # centre of the 120° layout on the x axis: (xo + c) = 2 (xo - c)  ->  c = xo / 3
    s = (xo - c) * math.tan(60 * DEG)
    R_b = xo + c
    h.notes += [
        "## Layout and frames",
        "",
        "Gripper-like: hand base frame at the bottom of the base, +z up; the fingers stand up from the palm "
        "and close toward the hand axis over the palm. The non-turning finger (`thumb`) has its θ1 pivot at "
        f"x = −{xo * 1000:.1f} mm; the two turning fingers (`left` at +y, `right` at −y) pivot on turntables at "
        f"x = +{xo * 1000:.1f} mm, y = ±{s * 1000:.2f} mm, so the palm length (pivot to pivot along x) is 003's "
        "59 mm. The turntables rotate about the palm normal: `palm_left` is driven by the palm actuator and "
        '`palm_right` is its `<mimic multiplier="-1">`, so the two turn oppositely. At 0 all three flexion '
        "planes are parallel (three-finger parallel grasp), at +60° the three fingers close toward "
        f"x = {c * 1000:.2f} mm in a 120° layout (three-finger opposing; y offset chosen for this), at +90° the "
        "turning fingers face each other (two-finger opposing).",
        "",
        "**θ1 is 003's angle from the palm plane.** `<f>_base` has x along the palm plane pointing away from "
        "the hand axis (the finger's outward direction), y along the palm normal (+z), z = x × y the flexion "
        "axis. The joint value of `<f>_theta1` equals 003's θ1: 90° = perpendicular to the palm, 70° leans "
        "20° outward, 120° leans 30° over the palm. θ2, θ3 are relative (003's v2, v3 use cos θ2, cos θ3 "
        "between neighbouring phalanges), so T_base_tip = Rz(θ1)·Tx(l1)·Rz(θ2)·Tx(l2)·Rz(θ3)·Tx(l3) (tested).",
        "",
        "**What the URDF does not model.** The two four-bar linkages (o1o2p2p1, o2o3p4p3), the springs and "
        "the finger motor's input link o1p1 are not in the URDF: θ2 and θ3 are `passive` joints "
        "(spring-loaded in 003; their transmission is a later issue). The finger motor is modelled as "
        "driving θ1 directly with 003's T_o1p1 = 1000 N·mm = 1.0 N·m. 003's design data (four-bar "
        "variables, bounds, springs, the analysis case) are in hand.toml `[extra]` for that later work. "
        "URDF effort on the passive joints = 1.0 N·m (what the finger motor can send through the linkage; "
        "not a motor rating).",
        "",
        "## What 003 leaves open or gets wrong",
        "",
        "- 003 says '10 degrees of freedom with 4 actuators' = 3 × 3 finger joints + 1 palm rotation; the "
        "URDF has 11 movable joints because the two turntables are separate joints tied by a mimic.",
        "- The transmission-angle formulas cannot be evaluated at 003's own optimum: with l1 = 45 and the "
        "averaged a1, b1, c1, cos γ1min = (l1² + c1² − (b1 − a1)²)/(2 l1 c1) = "
        f"{(45**2 + 17.82**2 - (40.57 - 32.92) ** 2) / (2 * 45 * 17.82):.3f} and cos γ1max = "
        f"{(45**2 + 17.82**2 - (40.57 + 32.92) ** 2) / (2 * 45 * 17.82):.3f}; with l2 = 30 and a2, b2, c2, "
        f"cos γ2min = {(30**2 + 13.14**2 - (36.81 - 30.14) ** 2) / (2 * 30 * 13.14):.3f} — all outside "
        "[−1, 1], so the printed constraints (40° < γ < 130°) are not those of this linkage.",
        "- d2 uses ψ2 and β1 'defined by geometric parameters' that 003 never defines, so its printed "
        "contact forces (f1 = 11.75, f2 = 12.10, f3 = 12.08 N) cannot be recomputed from the text alone "
        "(recorded in [extra] for the statics code).",
        "- No turning range for the variable palm, no palm motor rating, no masses: assumed above.",
    ]
    bR, bH = base
    h.link(
        "base",
        [Prim("cylinder", (bR, bH), (0, 0, bH / 2), (0, 0, 0), GREY_BASE, "base")],
        bm,
        (0, 0, bH / 2),
        cyl_inertia(bm, bR, bH),
    )
    z_pt = bH + palm_box[2]
    zf = z_pt + pivot
    palm_cx = 0.0
    thumb_mount = Prim("box", (0.02, 0.024, pivot), (-xo, 0, z_pt + pivot / 2), (0, 0, 0), GREY_MOUNT, "mount")
    h.link(
        "palm",
        [Prim("box", palm_box, (palm_cx, 0, bH + palm_box[2] / 2), (0, 0, 0), GREY_PALM, "palm"), thumb_mount],
        pm,
        (palm_cx, 0, bH + palm_box[2] / 2),
        box_inertia(pm, palm_box),
    )
    h.fixed("palm_joint", "base", "palm", np.eye(4))
    hues = {"thumb": 0.0, "left": 0.33, "right": 0.60}
    # base frames: x = outward in the palm plane, y = +z (palm normal), z = x × y (flexion axis)
    R_thumb = np.column_stack([[-1, 0, 0], [0, 0, 1], [0, 1, 0]]).astype(float)
    R_turn = np.column_stack([[1, 0, 0], [0, 0, 1], [0, -1, 0]]).astype(float)
    fr = "document 003: 70° ≤ θ1 ≤ 120°"
    motors = []

    def finger(name, parent, T_base, extra_links):
        b = base_frame(h, name, parent, T_base)
        segs = planar_segs(
            [
                (f"{name}_theta1", f"{name}_proximal", f"{name}_proximal"),
                (f"{name}_theta2", f"{name}_medial", f"{name}_medial"),
                (f"{name}_theta3", f"{name}_distal", f"{name}_distal"),
            ],
            Ls,
            rad,
            ms,
            [t1, t2, t3],
            [T, T, T],
            vel,
            hues[name],
            start=0.1,
        )
        chain(h, b, segs, f"{name}_tip", Tx(Ls[2]))
        h.fingers.append({"name": name, "links": extra_links + [sg.link for sg in segs], "tip_link": f"{name}_tip"})
        h.meta(
            f"{name}_theta1",
            "motor",
            fr,
            T,
            "document 003: T_o1p1 = 1000 N·mm (through the linkage; modelled as acting on θ1)",
        )
        h.meta(
            f"{name}_theta2",
            "passive",
            "document 003: 0° ≤ θ2 ≤ 90°",
            torque_provenance="passive, spring-loaded (003: spring 2 = 0.7 N/mm); URDF effort = T_o1p1 bound",
        )
        h.meta(
            f"{name}_theta3",
            "passive",
            "document 003: 0° ≤ θ3 ≤ 90°",
            torque_provenance="passive, spring-loaded (003: spring 3 = 1.2 N/mm); URDF effort = T_o1p1 bound",
        )
        motors.append(f"{name}_theta1")

    finger("thumb", "palm", T_of(R_thumb, (-xo, 0, zf)), [])
    tt_h = pivot
    for name, sy, mim in (("left", 1.0, None), ("right", -1.0, ("palm_left", -1.0, 0.0))):
        mt = f"{name}_mount"
        cyl_z_link(h, mt, 0.013, 0.0, tt_h, mm_, shade(hues[name], KNUCKLE_SHADE), mt)
        lim = pr if mim is None else (-pr[1], -pr[0])  # the mimic's range is the image of palm_left's
        h.revolute(f"palm_{name}", "palm", mt, T_of(None, (xo, sy * s, z_pt)), lim[0], lim[1], t_palm, vel, mimic=mim)
        finger(name, mt, T_of(R_turn, (0, 0, tt_h)), [mt])
    h.meta("palm_left", "motor", "assumed (003 gives no palm turning range)", t_palm, "assumed")
    h.meta(
        "palm_right",
        "coupled",
        "= −palm_left (one palm actuator turns both fingers oppositely)",
        torque_provenance="no motor of its own; URDF effort = the palm actuator's limit",
    )
    for i, jn in enumerate(motors):
        h.actuators.append({"name": f"M{i + 1}", "joints": [jn]})
    h.actuators.append({"name": "M_palm", "joints": ["palm_left", "palm_right"]})
    # the joints in TOML follow the URDF order; reorder the meta dict accordingly
    z_c = z_pt + sph + gap
    open_q = {}
    for j in h.movable():
        if j.mimic:
            continue
        open_q[j.name] = 60 * DEG if j.name == "palm_left" else (t1[0] if j.name.endswith("theta1") else 0.0)
    preset(
        h,
        "sphere35",
        "sphere",
        [sph],
        sph_m,
        (c, 0.0, z_c),
        np.eye(3),
        open_q,
        ["thumb", "left", "right"],
        "003's medium sphere (R = 35 mm) for an enveloping grasp: palm at 60° (three-finger opposing), "
        "θ1 = 70° (fingers leaning out), sphere 3 mm above the palm at the 120° layout's centre; closing "
        "θ1 brings the proximal phalanges onto it first, then θ2, θ3 wrap. Palm up: weight along −z.",
        mu=h.p("friction coefficient, phalanges on the sphere", 0.5, "-", "assumed (003 states no μ)"),
    )
    h.extra = {
        "four_bar_003": {
            "a1": fb[0],
            "b1": fb[1],
            "c1": fb[2],
            "a2": fb[3],
            "b2": fb[4],
            "c2": fb[5],
            "linkages": "o1o2p2p1 (a1, b1, c1) and o2o3p4p3 (a2, b2, c2)",
            "transmission_angle_bounds": [40 * DEG, 130 * DEG],
        },
        "four_bar_bounds_003": {
            "a1": [0.030, 0.035],
            "b1": [0.037, 0.043],
            "c1": [0.015, 0.020],
            "a2": [0.027, 0.033],
            "b2": [0.035, 0.040],
            "c2": [0.010, 0.015],
        },
        "four_bar_runs_003": {
            "a1": [0.03291, 0.03315, 0.0324, 0.03256, 0.03288, 0.03246, 0.03287, 0.03384, 0.03322, 0.03287],
            "b1": [0.04174, 0.04166, 0.03994, 0.04119, 0.03949, 0.04063, 0.04068, 0.03908, 0.04103, 0.04024],
            "c1": [0.0189, 0.01587, 0.01846, 0.01897, 0.01766, 0.01789, 0.01786, 0.01774, 0.01751, 0.01735],
            "a2": [0.02853, 0.03057, 0.03029, 0.0289, 0.02859, 0.0289, 0.03027, 0.03063, 0.03198, 0.03273],
            "b2": [0.03734, 0.03532, 0.03663, 0.03868, 0.03717, 0.03526, 0.03671, 0.0362, 0.03732, 0.03748],
            "c2": [0.01168, 0.01469, 0.01427, 0.01238, 0.01434, 0.01281, 0.01283, 0.01402, 0.01397, 0.01037],
        },
        "springs_003": {"spring1": springs[0], "spring2": springs[1], "spring3": springs[2], "unit": "N/m"},
        "drive_003": {"T_o1p1": T, "step": "step(time, 0, 0.5, 1000) N·mm"},
        "analysis_case_003": {
            "k1": 0.0225,
            "k2": 0.015,
            "k3": 0.012,
            "theta2": 45 * DEG,
            "theta3": 40 * DEG,
            "T_o1p1": T,
            "printed_forces_N": [11.75, 12.10, 12.08],
            "printed_total_N": 35.93,
        },
        "fingertip_case_003": {"object": "cuboid 50 x 30 x 15 mm", "printed_f3_N": 12.31},
        "simulated_003": {
            "sphere_R35_forces_N": [11.5, 11.8, 11.9],
            "cylinder_R40_L120_forces_N": [4.8, 7.0, 10.8],
        },
        "palm_003": {
            "palm_length": palm_len,
            "finger_length": sum(Ls),
            "ratio_range": [0.4, 0.6],
            "turning_finger_offset_y": s,
            "layout_centre_x": c,
            "layout_radius": R_b,
        },
    }
    return h


# ----------------------------------------------------------------------------------------------
# 5. dhmn5 — document 004
# ----------------------------------------------------------------------------------------------


def build_dhmn5() -> Hand:
    h = Hand(
        "dhmn5",
        "DH-MN-I five-fingered hand, 20 DOF",
        "004_e576ee4f8283b00f.txt",
        "Fully servo-driven five-fingered hand: every finger (thumb … little) has CMC abduction and MP, PIP, "
        "DIP flexion (4 × 5 = 20 DOF), with a pressure sensor on each phalanx and metacarpal.",
    )
    D = "document 004"
    a = h.p(
        "D-H link lengths a1 (metacarpal), a2, a3, a4 — every finger",
        [58, 58, 58, 42],
        "mm",
        f"{D}: a1 = 58 mm (metacarpal), a2 = 58, a3 = 58, a4 = 42 mm",
    )
    cmc = h.p("CMC abduction range", [-20, 20], "deg", f"{D}: CMC −20° to 20°")
    flex = h.p("MP, PIP, DIP flexion range", [0, 90], "deg", f"{D}: DIP, PIP, MP 0° to 90°")
    tau = h.p(
        "servo torque limit (all 20 joints)",
        0.2,
        "N·m",
        "assumed: MG90S-class metal-gear micro servo, ≈1.8–2.2 kg·cm stall (4.8–6 V) ≈ 0.18–0.22 N·m; "
        "004 only says 'servo motors'",
    )
    vel = h.p("servo velocity limit", 10.0, "rad/s", "assumed: MG90S-class, ≈0.1 s / 60°")
    r_mc = h.p("metacarpal radius", 8.5, "mm", "assumed")
    r_ph = h.p("proximal / medial phalanx radius", 9, "mm", "assumed")
    r_d = h.p("distal phalanx / fingertip radius", 8.5, "mm", "assumed")
    ms = h.p(
        "segment masses (metacarpal, proximal, medial, distal)",
        [30, 28, 25, 18],
        "g",
        "assumed: aluminium frame + one micro servo (≈13 g) each",
    )
    pm = h.p("palm (carpal block + dorsal plate) mass", 150, "g", "assumed")
    bm = h.p("wrist flange mass", 100, "g", "assumed")
    wrist = h.p("wrist flange (radius, height); hand base frame at its bottom", [28, 15], "mm", "assumed")
    carpal = h.p("carpal block (x, y, z) on top of the flange", [24, 84, 14], "mm", "assumed")
    cmc_y = h.p(
        "CMC positions y (index, middle, ring, little)",
        [28.5, 9.5, -9.5, -28.5],
        "mm",
        "assumed: 19 mm pitch (Ø17 metacarpals, 2 mm gaps); thumb side is +y (a right hand)",
    )
    cmc_z = h.p(
        "CMC heights z (index, middle, ring, little)",
        [31, 33, 31, 24],
        "mm",
        "assumed: human-like stagger (little finger set back)",
    )
    fan = h.p(
        "finger fan angles about the palm normal (index, middle, ring, little)",
        [5, 1.5, -1.5, -5],
        "deg",
        "assumed: fingers splay slightly, like a relaxed hand (positive = toward the thumb)",
    )
    th_pos = h.p(
        "thumb D-H base origin (x, y, z)",
        [14, 36, 20],
        "mm",
        "assumed: lower radial corner of the palm, in front of the wrist (the CMC of a thumb)",
    )
    th_x = h.p(
        "thumb D-H base x0 (metacarpal direction at θ1 = 0), unnormalised",
        [0.8, 0.3, 0.5],
        "-",
        "assumed: out of the palm (+x), radial and up — an opposed thumb that passes below an object "
        "held across the palm",
    )
    th_z = h.p(
        "thumb D-H base z0 hint (abduction axis = flexion direction), unnormalised",
        [-0.3, -0.5, 1.0],
        "-",
        "assumed: up the palm and across it (−y), so flexion curls the thumb up toward the index and middle fingertips",
    )
    bottle = h.p("bottle (diameter, height)", [64, 196], "mm", f"{D}: 'diameter 64 mm, height 196 mm'")
    bottle_m = h.p("bottle mass", 33.4, "g", f"{D}: 'mass 33.4 g'")
    pencil = h.p("pencil (diameter, length)", [6.5, 177], "mm", f"{D}: 'diameter 6.5 mm, length 177 mm'")
    pencil_m = h.p("pencil mass", 4.33, "g", f"{D}: 'mass 4.33 g'")
    fric = h.p("friction coefficient used by 004", 0.2, "-", f"{D}: f = 0.2")

    names = ["thumb", "index", "middle", "ring", "little"]
    hues = {"thumb": 0.0, "index": 0.33, "middle": 0.60, "ring": 0.11, "little": 0.80}
    h.notes += [
        "## Layout and frames",
        "",
        "Anthropomorphic right hand: hand base frame at the wrist, fingers along +z, palm facing +x "
        "(objects held in front of the palm, x > 0), thumb on the +y side. Fingers are numbered as in 004: "
        "1 thumb, 2 index, 3 middle, 4 ring, 5 little.",
        "",
        "**004's D-H, exactly, for every finger.** `<f>_base` is 004's base frame at the CMC joint and "
        "`<f>_tip` its frame 4: T_base_tip = Rz(θ1)·Tx(a1)·Rx(π/2) · Rz(θ2)·Tx(a2) · Rz(θ3)·Tx(a3) · "
        "Rz(θ4)·Tx(a4) (standard D-H, a = (58, 58, 58, 42) mm, α = (90°, 0, 0, 0), d = 0), which reproduces "
        "004's printed x = (a4 C234 + a3 C23 + a2 C2 + a1) C1, y = (…) S1, z = a4 S234 + a3 S23 + a2 S2 "
        "(tested). θ1 = `<f>_cmc` turns the whole finger, metacarpal included, about z0; θ2…θ4 = `<f>_mp`, "
        "`<f>_pip`, `<f>_dip` flex it toward +z0. So z0 is the palm normal on the grasping side: for fingers "
        "2–5, x0 ≈ +z (up the palm, fanned a few degrees), z0 = +x, and positive CMC abduction moves the "
        "finger toward −y (ulnar). The thumb's base is on the lower radial corner with x0 pointing out of "
        "the palm, radially and up, and z0 tilted across the palm, so flexion curls it toward the fingers "
        "(opposition).",
        "",
        "The metacarpals are moving links (they abduct at the CMC); the palm link is the carpal block plus a "
        "dorsal plate behind the metacarpals (clear of them at every CMC angle).",
        "",
        "**Pressure sensors.** 004 puts a pressure sensor on each phalanx and on the metacarpal (F_ij, "
        "j = 1 distal, 2 middle, 3 proximal, 4 metacarpal). Each is a fixed `<f>_<segment>_sensor` link on "
        "the grasping face at mid-length (distal: at 60 % of its length, on the pad), its z axis the outward "
        "surface normal, x along the segment; hand.toml `[[sensors]]` lists the same frames (name = the "
        "sensor link, link = the segment, xyz/rpy = its pose in the segment frame) and `[extra.sensor_index]` "
        "maps 004's F_ij onto them.",
        "",
        "## What 004 leaves open or gets wrong",
        "",
        "- One set of D-H lengths for all five fingers, thumb included: the thumb is as long as the fingers "
        "(216 mm from CMC to tip). Kept as written; the thumb's base is set low and angled so the hand still "
        "reads as a hand.",
        "- The D-H table lists α = 90° only for joint 1 and leaves α blank for joints 2–4 (taken as 0, the "
        "only reading consistent with the printed position formula).",
        "- The inverse kinematics assumes θ4 = (2/3)θ3, a coupling the hardware does not have (every joint "
        "has its own servo); the URDF keeps θ4 independent. Its θ3 equation r = a3 a4 cos(2θ3/3) + "
        "a2 a4 cos(5θ3/3) + a2 a3 cos θ3 is consistent with the forward kinematics under that coupling.",
        "- The θ2 formula θ2 = ±arctan(E/√(C²+D²−E²)) − arctan(D/E) is wrong: with C = a2 + a3 C3 + a4 C34, "
        "D = a3 S3 + a4 S34, E = z the planar equations are A = C cos θ2 − D sin θ2, z = C sin θ2 + D cos θ2, "
        "so the last term must be arctan(D/C). Checked numerically: θ2 = 1.0407 rad comes back as 1.0687 "
        "with D/E and exactly with D/C. Not used here (the workbench has its own IK).",
        "- The CFFCA rules overlap (ΔF ≤ 0.5 F_q includes ΔF < 0); not a hand-file matter.",
        f"- F_q = G/f: 0.0334 kg × 9.81 / 0.2 = {0.0334 * 9.81 / 0.2:.4f} N (004: 1.6366 N, i.e. g = 9.8); pencil "
        f"{0.00433 * 9.81 / 0.2:.5f} N (004: 0.21217 N).",
        "- No servo model, masses, palm size or finger placement: all assumed above.",
    ]
    wr, wh = wrist
    h.link(
        "base",
        [Prim("cylinder", (wr, wh), (0, 0, wh / 2), (0, 0, 0), GREY_BASE, "base")],
        bm,
        (0, 0, wh / 2),
        cyl_inertia(bm, wr, wh),
    )
    cx, cy, cz = carpal
    dorsal_x = -(r_mc + 0.001 + 0.003)
    dorsal = Prim("box", (0.006, 0.080, 0.060), (dorsal_x, 0.0, wh + cz + 0.024), (0, 0, 0), GREY_PALM, "palm")
    h.link(
        "palm",
        [Prim("box", carpal, (0, 0.004, wh + cz / 2), (0, 0, 0), GREY_PALM, "palm"), dorsal],
        pm,
        (0, 0, wh + cz / 2),
        box_inertia(pm, carpal),
    )
    h.fixed("palm_joint", "base", "palm", np.eye(4))

    R_fing = np.column_stack([[0, 0, 1], [0, -1, 0], [1, 0, 0]]).astype(float)  # x0 = +z, y0 = -y, z0 = +x
    bases = {"thumb": T_of(frame_from_axes(th_x, th_z), th_pos)}
    for name, y, z, phi in zip(names[1:], cmc_y, cmc_z, fan, strict=True):
        # positive fan = toward +y (thumb side) = rotation about -x
        bases[name] = T_of(rot_x(-phi) @ R_fing, (0.0, y, z))
    seg_names = ["metacarpal", "proximal", "medial", "distal"]
    jnames = ["cmc", "mp", "pip", "dip"]
    radii = [r_mc, r_ph, r_ph, r_d]
    sensor_index = {}
    for fi, name in enumerate(names):
        b = base_frame(h, name, "palm", bases[name])
        hue = hues[name]
        origins = [np.eye(4), Tx(a[0]) @ Rx_T(math.pi / 2), Tx(a[1]), Tx(a[2])]
        segs = []
        for k in range(4):
            segs.append(
                Seg(
                    f"{name}_{jnames[k]}",
                    f"{name}_{seg_names[k]}",
                    origins[k],
                    cmc[0] if k == 0 else flex[0],
                    cmc[1] if k == 0 else flex[1],
                    tau,
                    vel,
                    a[k],
                    radii[k],
                    ms[k],
                    shade(hue, 0.1 + 0.25 * k),
                    f"{name}_{seg_names[k]}",
                    fingertip=k == 3,
                    tip_rgba=shade(hue, 1.0),
                    face="+z" if k == 0 else "+y",
                )
            )
        chain(h, b, segs, f"{name}_tip", Tx(a[3]))
        h.fingers.append({"name": name, "links": [sg.link for sg in segs], "tip_link": f"{name}_tip"})
        for k, sg in enumerate(segs):
            rngp = f"{D}: CMC −20° to 20°" if k == 0 else f"{D}: {jnames[k].upper()} 0° to 90°"
            h.meta(sg.joint, "motor", rngp, tau, "assumed MG90S-class micro servo (see README)")
            # sensor on the grasping face: metacarpal +z (palm normal), phalanges +y (flexion side)
            frac = 0.6 if k == 3 else 0.5
            if sg.face == "+z":
                xyz, rpy = (frac * sg.length, 0.0, sg.radius), (0.0, 0.0, 0.0)
            else:
                xyz, rpy = (frac * sg.length, sg.radius, 0.0), (-math.pi / 2, 0.0, 0.0)
            sn = f"{sg.link}_sensor"
            h.link(sn)
            h.fixed(sn + "_joint", sg.link, sn, T_of(rot_x(rpy[0]), xyz))
            h.sensors.append({"name": sn, "link": sg.link, "xyz": list(xyz), "rpy": list(rpy)})
            sensor_index[f"F{fi + 1}{4 - k}"] = sn
        for sg in segs:
            h.actuators.append({"name": f"S{len(h.actuators) + 1}", "joints": [sg.joint]})

    # --- presets ---
    bd, bh = bottle
    b_gap = h.p(
        "bottle clearance in front of the metacarpals (open pose)",
        0.8,
        "mm",
        "assumed: the bottle rests on the metacarpals, inside the 1 mm contact band (a power grasp loads the palm)",
    )
    z_b = h.p(
        "bottle axis height", 120, "mm", "assumed: in front of the MP joints / proximal phalanges, above the open thumb"
    )
    x_b = r_mc + bd / 2 + b_gap
    q_open_b = {j.name: 0.0 for j in h.movable()}
    preset(
        h,
        "bottle",
        "cylinder",
        [bd / 2, bh],
        bottle_m,
        (x_b, 0.0, z_b),
        rot_x(math.pi / 2),
        q_open_b,
        names,
        "004's empty plastic bottle, power grasp: axis along y across the palm, touching the metacarpals "
        "at the MP level, above the open thumb; fingers 2–5 wrap it from above (MP, then PIP, then DIP), the "
        "thumb from below and in front. Load case: 004's lifting condition Σ f·F_ij = G — the bottle "
        "stands upright, thumb up (gravity along −y, tangent to every contact), f = 0.2.",
        mu=fric,
        gravity=(0.0, -G, 0.0),
    )
    pd, pl = pencil
    srch = (
        "found once by a numerical search over the thumb and index joints (fingertip-sphere centres "
        "2·8.5 + 6.5 mm apart, pads facing the pencil within 37°, posture close to a relaxed pinch), rounded"
    )
    pen_c = h.p("pencil centre at the thumb–index pinch", [112.5, 38.6, 187.5], "mm", srch)
    pinch = h.p(
        "pinch pose: thumb CMC, MP, PIP, DIP; index CMC, MP, PIP, DIP",
        [-2.3, 30.4, 11.7, 11.2, 1.3, 29.2, 20.0, 13.5],
        "deg",
        srch + "; the test checks the contact",
    )
    back = h.p("pencil pre-grasp: MP opened from the pinch pose by", 12, "deg", "assumed")
    pen_q = dict(q_open_b)
    for fn, vals in (("thumb", pinch[:4]), ("index", pinch[4:])):
        for jn, v in zip(jnames, vals, strict=True):
            pen_q[f"{fn}_{jn}"] = v - (back if jn == "mp" else 0.0)
    preset(
        h,
        "pencil",
        "cylinder",
        [pd / 2, pl],
        pencil_m,
        pen_c,
        rot_x(math.pi / 2),
        pen_q,
        ["thumb", "index"],
        "004's pencil, thumb–index precision grasp: pencil axis along y where the thumb and index "
        "fingertips meet in a relaxed pinch (thumb MP ≈30°, index MP ≈29°); the open pose backs both MP "
        "joints off by 12°, the other fingers stay straight; closing MP brings both fingertip pads onto it. "
        "Load case: 004's Σ f·F = G with f = 0.2 — pencil upright, weight along −y, held by friction.",
        mu=fric,
        gravity=(0.0, -G, 0.0),
    )
    h.extra = {
        "dh_004": {
            "a": a,
            "alpha": [math.pi / 2, 0.0, 0.0, 0.0],
            "d": [0.0, 0.0, 0.0, 0.0],
            "joints": ["cmc", "mp", "pip", "dip"],
            "ik_coupling_note": "004's IK assumes theta4 = 2/3 theta3; the hardware (and URDF) keep it free",
        },
        "sensor_index": sensor_index,
        "cffca_004": {"friction": fric, "Fq_bottle_N": 1.6366, "Fq_pencil_N": 0.21217},
    }
    return h


BUILDERS = [build_tri8, build_quad4, build_tri9, build_linkage3, build_dhmn5]


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parent
    for build in BUILDERS:
        h = build()
        d = out / h.id
        d.mkdir(parents=True, exist_ok=True)
        (d / f"{h.id}.urdf").write_text(h.urdf(), encoding="utf-8")
        (d / "hand.toml").write_text(h.toml(), encoding="utf-8")
        (d / "README.md").write_text(h.readme(), encoding="utf-8")
        print(f"wrote {d}/ ({len(h.movable())} joints)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
