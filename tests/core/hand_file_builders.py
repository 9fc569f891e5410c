"""URDF texts of hands with particular files: Shadow-style names, a one-motor parallel gripper, odd names,
placeholder limits and inertias, inconsistent mimic ranges (for the plausibility and finger tests)."""

from __future__ import annotations

BOX = '<collision><origin xyz="0 0 {h}"/><geometry><box size="0.016 0.016 {l}"/></geometry></collision>'


def _link(name: str, length: float = 0.0, *, mass: float | None = 0.02, inertia: float | None = None) -> str:
    geometry = BOX.format(h=length / 2, l=length) if length > 0 else ""
    inertial = ""
    if mass is not None:
        # a solid box 16 x 16 x length mm about its centre, unless `inertia` overrides every moment
        ixx = mass * (0.016**2 + length**2) / 12 if inertia is None else inertia
        izz = mass * (2 * 0.016**2) / 12 if inertia is None else inertia
        inertial = (
            f'<inertial><origin xyz="0 0 {length / 2}"/><mass value="{mass}"/>'
            f'<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{ixx}" iyz="0" izz="{izz}"/></inertial>'
        )
    return f'<link name="{name}">{inertial}{geometry}</link>'


def _joint(
    name: str,
    parent: str,
    child: str,
    xyz,
    *,
    jtype: str = "revolute",
    axis: str = "1 0 0",
    lower: float = 0.0,
    upper: float = 1.5,
    effort: float = 1.0,
    mimic: str = "",
    rpy: str = "0 0 0",
) -> str:
    x, y, z = xyz
    limit = (
        ""
        if jtype == "fixed"
        else (f'<axis xyz="{axis}"/><limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="1"/>')
    )
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{x} {y} {z}" rpy="{rpy}"/>{limit}{mimic}</joint>'
    )


def serial_finger(
    prefix: str, parts, base_xyz, *, parent: str = "palm", joint_names=None, effort: float = 1.0, lengths=None
) -> list[str]:
    """A finger of revolute joints about x along +z from `base_xyz`: links prefix+part, a fixed tip link."""
    lengths = lengths or [0.04] * len(parts)
    body, xyz = [], base_xyz
    names = joint_names or [f"{prefix}j{k}" for k in range(len(parts))]
    for part, length, jname in zip(parts, lengths, names, strict=True):
        link = f"{prefix}{part}"
        body += [_link(link, length), _joint(jname, parent, link, xyz, effort=effort)]
        parent, xyz = link, (0, 0, length)
    body += [_link(f"{prefix}tip", mass=None), _joint(f"{prefix}tip_fixed", parent, f"{prefix}tip", xyz, jtype="fixed")]
    return body


def robot(name: str, body: list[str]) -> str:
    return f'<robot name="{name}">' + _link("palm", 0.01, mass=0.2) + "".join(body) + "</robot>"


SHADOW_BASES = {
    "ff": (0.033, 0, 0.095),
    "mf": (0.011, 0, 0.099),
    "rf": (-0.011, 0, 0.095),
    "lf": (-0.033, 0, 0.086),
    "th": (0.034, -0.0085, 0.029),
}


def shadow_hand() -> str:
    """Shadow-hand names: ffknuckle ffproximal ffmiddle ffdistal fftip (mf, rf, lf alike), thbase .. thtip."""
    body = []
    for prefix, base in SHADOW_BASES.items():
        parts = (
            ("base", "proximal", "hub", "middle", "distal")
            if prefix == "th"
            else ("knuckle", "proximal", "middle", "distal")
        )
        body += serial_finger(prefix, parts, base, joint_names=[f"{prefix.upper()}J{k}" for k in range(len(parts))])
    return robot("shadowlike", body)


def parallel_gripper() -> str:
    """A Robotiq-2F-style gripper: one motor ('finger_joint' = left outer knuckle) and five mimic joints over
    four branches from the base: left/right outer knuckle -> outer finger (fixed) -> inner finger -> pad (fixed);
    left/right inner knuckle."""
    body = []
    for side, s in (("left", 1), ("right", -1)):
        motor = side == "left"
        body += [
            _link(f"{side}_outer_knuckle", 0.03),
            _joint(
                "finger_joint" if motor else f"{side}_outer_knuckle_joint",
                "palm",
                f"{side}_outer_knuckle",
                (s * 0.03, 0, 0.055),
                axis=f"0 {s} 0",
                upper=0.8,
                mimic="" if motor else '<mimic joint="finger_joint" multiplier="1" offset="0"/>',
            ),
            _link(f"{side}_outer_finger", 0.03),
            _joint(
                f"{side}_outer_finger_joint",
                f"{side}_outer_knuckle",
                f"{side}_outer_finger",
                (0, 0, 0.03),
                jtype="fixed",
            ),
            _link(f"{side}_inner_finger", 0.04),
            _joint(
                f"{side}_inner_finger_joint",
                f"{side}_outer_finger",
                f"{side}_inner_finger",
                (0, 0, 0.03),
                axis=f"0 {s} 0",
                lower=-0.8,
                upper=0.0,
                mimic='<mimic joint="finger_joint" multiplier="-1" offset="0"/>',
            ),
            _link(f"{side}_inner_finger_pad", 0.01),
            _joint(
                f"{side}_pad_joint", f"{side}_inner_finger", f"{side}_inner_finger_pad", (0, 0, 0.04), jtype="fixed"
            ),
            _link(f"{side}_inner_knuckle", 0.05),
            _joint(
                f"{side}_inner_knuckle_joint",
                "palm",
                f"{side}_inner_knuckle",
                (s * 0.013, 0, 0.061),
                axis=f"0 {s} 0",
                upper=0.8,
                mimic='<mimic joint="finger_joint" multiplier="1" offset="0"/>',
            ),
        ]
    return robot("gripper2f", body)


def odd_names_hand() -> str:
    """LEAP-like: joints "0".."15", links l<k>; three fingers in a row at z = 0.1 and a thumb low and in front."""
    body = []
    bases = [(0, 0.04, 0.1), (0, 0.0, 0.1), (0, -0.04, 0.1), (0.03, 0.02, 0.03)]
    for f, base in enumerate(bases):
        links = [f"l{4 * f + k}" for k in range(4)]
        parent, xyz = "palm", base
        for k, link in enumerate(links):
            body += [_link(link, 0.03), _joint(str(4 * f + k), parent, link, xyz)]
            parent, xyz = link, (0, 0, 0.03)
        body += [_link(f"t{f}", mass=None), _joint(f"f{f}", parent, f"t{f}", xyz, jtype="fixed")]
    return robot("oddnames", body)


def deep_chain(n: int) -> str:
    """A mount n fixed links deep (an adapter stack, sensor frames) carrying one revolute joint and a tip."""
    body, parent = [], "palm"
    for k in range(n):
        body += [_link(f"c{k}", 0.001), _joint(f"q{k}", parent, f"c{k}", (0, 0, 0.001), jtype="fixed")]
        parent = f"c{k}"
    body += [
        _link("moving", 0.02),
        _joint("hinge", parent, "moving", (0, 0, 0.001)),
        _link("tip", mass=None),
        _joint("tip_fixed", "moving", "tip", (0, 0, 0.02), jtype="fixed"),
    ]
    return robot("deep", body)


def placeholder_hand(*, effort: float, inertia: float | None = None, mass: float = 0.02) -> str:
    """Two 40 mm phalanges (links a, b) of `effort` N·m; link b's moments all `inertia` kg·m² when given."""
    body = [
        _link("a", 0.04),
        _joint("ja", "palm", "a", (0, 0, 0.01), effort=effort),
        _link("b", 0.04, mass=mass, inertia=inertia),
        _joint("jb", "a", "b", (0, 0, 0.04), effort=effort),
    ]
    return robot("placeholder", body)


def mimic_hand(multiplier: float, offset: float = 0.0, *, lower: float = 0.0, upper: float = 1.0) -> str:
    """ja on [0, 1] rad drives jb = multiplier * ja + offset; jb's limits [lower, upper]."""
    mimic = f'<mimic joint="ja" multiplier="{multiplier}" offset="{offset}"/>'
    body = [
        _link("a", 0.04),
        _joint("ja", "palm", "a", (0, 0, 0.01), upper=1.0),
        _link("b", 0.04),
        _joint("jb", "a", "b", (0, 0, 0.04), lower=lower, upper=upper, mimic=mimic),
    ]
    return robot("mimic", body)
