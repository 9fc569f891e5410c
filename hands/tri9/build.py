"""tri9 — document 002's three identical fully actuated fingers on a rigid palm with a rotatable wrist."""

from __future__ import annotations

import math
from types import SimpleNamespace

from hands._build import (
    GREY_MOUNT,
    Hand,
    PlanarFinger,
    Prim,
    T_of,
    axes,
    base_link,
    box_palm,
    planar_finger,
    rot_x,
)

D = "document 002, Table 1"
HUES = {"thumb": 0.0, "index": 0.33, "middle": 0.60}


def build() -> Hand:
    """The tri9 hand."""
    h = Hand(
        "tri9",
        "Three-fingered hand with rotatable wrist, 10 DOF",
        "002_fb4e7165a82b0a31.txt",
        "Three identical fully actuated fingers (proximal 60, middle 45, distal 35 mm, each joint 0–90°) on "
        "a rigid palm with a 360° rotatable wrist; the thumb opposes the index and middle fingers.",
    )
    d = _dimensions(h)
    h.notes += _notes(d)
    _palm_and_wrist(h, d)
    _fingers(h, d)
    h.add_motors([j.name for j in h.movable()])
    _preset(h, d)
    h.extra = {
        "planar_model": {
            "lengths": d.Ls,
            "range": d.rng,
            "jacobian": "J = [[-l1 s1 - l2 s12 - l3 s123, -l2 s12 - l3 s123, -l3 s123], "
            "[l1 c1 + l2 c12 + l3 c123, l2 c12 + l3 c123, l3 c123]]",
        },
        "layout": {"finger_offset_x": d.offset_x, "finger_offset_y": d.offset_y},
    }
    return h


def _dimensions(h: Hand) -> SimpleNamespace:
    """Every number of the hand (SI), recorded with its provenance."""
    d = SimpleNamespace()
    d.Ls = h.p("phalanx lengths (proximal, medial, distal)", [60, 45, 35], "mm", f"{D}: 60, 45, 35 mm")
    d.rng = h.p("range of every finger joint", [0, 90], "deg", f"{D}: 0 – 90°")
    d.wr = h.p("wrist range", [-180, 180], "deg", "document 002: '360-degree rotatable wrist' → [−π, π]")
    d.rad = h.p("phalanx radii (proximal, medial, distal)", [10, 10, 9], "mm", "assumed")
    d.ms = h.p(
        "phalanx masses (proximal, medial, distal)",
        [45, 35, 25],
        "g",
        "assumed: aluminium phalanx with its own motor (002: each joint motor-driven)",
    )
    d.taus = h.p(
        "torque limits (proximal, medial, distal)",
        [1.5, 0.8, 0.4],
        "N·m",
        "assumed (002 gives none): each joint resists ≈10 N at the tip of the straight finger "
        "(10 N × 0.14, 0.08, 0.035 m)",
    )
    d.t_w = h.p("wrist torque limit", 2.0, "N·m", "assumed")
    d.vel = h.p("joint velocity limit", 2.0, "rad/s", "assumed")
    d.base = h.p("wrist housing (radius, height); hand base frame at its bottom", [35, 40], "mm", "assumed")
    d.palm = h.p("palm box (x, y, z)", [130, 90, 20], "mm", "assumed")
    d.offset_x = h.p(
        "finger-base offset from the hand axis along x",
        50,
        "mm",
        "assumed: thumb at −x, index/middle at +x; room for the Ø70 mm cylinder between straight fingers",
    )
    d.offset_y = h.p("index / middle offset along y", 25, "mm", "assumed (Ø20 phalanges, 5 mm gap)")
    d.pivot = h.p("flexion-axis height above the palm top", 10, "mm", "assumed")
    d.pm = h.p("palm mass", 400, "g", "assumed")
    d.bm = h.p("wrist housing mass", 300, "g", "assumed")
    d.cyl = h.p(
        "enveloping-grasp cylinder (radius, length)",
        [35, 120],
        "mm",
        "assumed (002 names no size): fits between the straight fingers with 5 mm clearance",
    )
    d.cyl_m = h.p("cylinder mass", 0.3, "kg", "assumed")
    d.gap = h.p("cylinder clearance above the palm in the open pose", 2, "mm", "assumed")
    d.z_top = d.palm[2]  # palm frame origin at the wrist joint (top of the housing)
    return d


def _notes(d: SimpleNamespace) -> list[str]:
    """README prose: layout and frames, and what the document leaves open or gets wrong."""
    return [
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


def _palm_and_wrist(h: Hand, d: SimpleNamespace) -> None:
    """Wrist housing, the palm with three finger mounts, and the wrist joint between them."""
    bR, bH = d.base
    base_link(h, bR, bH, d.bm)
    mounts = [
        Prim(
            "box", (0.024, 0.024, d.pivot), (sx * d.offset_x, sy, d.z_top + d.pivot / 2), (0, 0, 0), GREY_MOUNT, "mount"
        )
        for sx, sy in ((-1, 0.0), (1, d.offset_y), (1, -d.offset_y))
    ]
    box_palm(h, d.palm, (0, 0, d.palm[2] / 2), d.pm, mounts)
    h.revolute("wrist", "base", "palm", T_of(None, (0, 0, bH)), d.wr[0], d.wr[1], d.t_w, d.vel)
    h.meta("wrist", "motor", "document 002: '360-degree rotatable wrist' → [−π, π]", d.t_w, "assumed")


def _fingers(h: Hand, d: SimpleNamespace) -> None:
    """The thumb at −x closing toward +x, index and middle at +x closing toward −x."""
    design = PlanarFinger(
        ("mcp", "pip", "dip"),
        ("proximal", "medial", "distal"),
        tuple(d.Ls),
        tuple(d.rad),
        tuple(d.ms),
        (d.rng,) * 3,
        tuple(d.taus),
        d.vel,
        start=0.1,
    )
    R_th = axes([0, 0, 1], [1, 0, 0], [0, 1, 0])
    R_op = axes([0, 0, 1], [-1, 0, 0], [0, -1, 0])
    x, y, zf = d.offset_x, d.offset_y, d.z_top + d.pivot
    for name, pos, R in (("thumb", (-x, 0, zf), R_th), ("index", (x, y, zf), R_op), ("middle", (x, -y, zf), R_op)):
        for sg in planar_finger(h, name, "palm", T_of(R, pos), design, HUES[name]):
            h.meta(sg.joint, "motor", "document 002, Table 1: 0 – 90°", sg.effort, "assumed (002 gives no torques)")


def _preset(h: Hand, d: SimpleNamespace) -> None:
    """The enveloping-grasp cylinder lying on the palm between the straight fingers."""
    cr, cL = d.cyl
    z_c = d.base[1] + d.z_top + cr + d.gap
    h.add_preset(
        "cylinder_envelope",
        "cylinder",
        [cr, cL],
        d.cyl_m,
        (0.0, 0.0, z_c),
        rot_x(math.pi / 2),
        {j.name: 0.0 for j in h.movable()},
        ["thumb", "index", "middle"],
        "Enveloping grasp (002): cylinder axis along y, lying 2 mm above the palm between the straight "
        "fingers; closing proximal, then middle, then distal joints wraps thumb against index + middle, "
        "with the palm as the supporting contact (palm up: weight along −z). Size and mass assumed.",
        mu=h.p("friction coefficient, phalanges on the cylinder", 0.5, "-", "assumed (002 states no μ)"),
    )
