"""tri8 — document 000's compact three-fingered hand: a fixed middle finger and two spreading outer fingers."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from hands._build import (
    DEG,
    GREY_MOUNT,
    GREY_PALM,
    G,
    Hand,
    PlanarFinger,
    Prim,
    T_of,
    axes,
    base_link,
    cylinder_link,
    knuckle_link,
    planar_finger,
)

D = "document 000"
HUES = {"middle": 0.60, "left": 0.33, "right": 0.02}


def build() -> Hand:
    """The tri8 hand."""
    h = Hand(
        "tri8",
        "Compact three-fingered hand, 8 DOF",
        "000_680ecb70eb6877ec.txt",
        "Fully actuated three-fingered hand (Maxon DC motors): a middle finger fixed to the palm with two "
        "flexion joints, and two outer fingers that each add a base side-sway (spread) joint about their "
        "long axis, Barrett-like (2 + 3 + 3 = 8 DOF).",
    )
    d = _dimensions(h)
    h.notes += _notes(d)
    _palm(h, d)
    _fingers(h, d)
    _preset(h, d)
    h.extra = _extra(d)
    return h


def _dimensions(h: Hand) -> SimpleNamespace:
    """Every number of the hand (SI), recorded with its provenance; then the derived layout."""
    d = SimpleNamespace()
    d.l1 = h.p(
        "proximal phalanx length l1 (all fingers)",
        55,
        "mm",
        f"{D}: 'proximal joint length is 55mm'; 'the flexion joints of the three fingers are identical'",
    )
    d.l2 = h.p("distal phalanx length l2 (all fingers)", 35, "mm", f"{D}: 'distal joint length is 35mm'")
    d.a_op = h.p("operational range of A (proximal flexion)", [-30, 0], "deg", f"{D}: 'A ∈ [−30°, 0]'")
    d.b_op = h.p("operational range of B (distal flexion)", [30, 60], "deg", f"{D}: 'B ∈ [30°, 60°]'")
    d.a_lim = h.p(
        "mechanical range of the proximal flexion joint (= A)",
        [-45, 90],
        "deg",
        "assumed: wider than the operational A range on both sides so the hand can also wrap (power / "
        "enveloping grasps, which 000 claims)",
    )
    d.b_lim = h.p(
        "mechanical range of the distal flexion joint (= B)",
        [0, 90],
        "deg",
        "assumed: contains the operational B range; straight to a right angle",
    )
    d.sp_lim = h.p(
        "spread range of the outer fingers",
        [-90, 90],
        "deg",
        "assumed: 000 gives no number; ±90° lets the outer fingers face each other (two-finger pinch) "
        "or the middle finger (parallel) or the 120° layout (at +60°)",
    )
    d.r1 = h.p(
        "proximal phalanx radius (collision cylinder)",
        9,
        "mm",
        "assumed: a joint housing around a Ø10 mm Maxon motor + gearhead, '4mm clearance' (000)",
    )
    d.r2 = h.p("distal phalanx / fingertip radius", 8, "mm", "assumed")
    d.m1 = h.p(
        "proximal phalanx mass m1",
        15,
        "g",
        "assumed: aluminium housing + motor; chosen so 000's Lagrange gravity torque at a horizontal finger, "
        "(m1/2 + m2) g l1 + m2 g l2 / 2 = 11.2 mN·m, matches 000's peak torque 11.23 mN·m",
    )
    d.m2 = h.p("distal phalanx mass m2", 10, "g", "assumed (see m1)")
    d.mk = h.p("outer-finger knuckle (spread housing) mass", 20, "g", "assumed: worm-gear housing")
    d.mp = h.p("palm mass", 120, "g", "assumed")
    d.mb = h.p("base mass (houses the two spread motors)", 250, "g", "assumed")
    d.tau1 = h.p(
        "torque limit, proximal flexion motors",
        0.10,
        "N·m",
        "assumed: 000's grasp forces are ≈0.6 N at ≤0.09 m from the proximal axis (0.054 N·m) and its "
        "dynamic torques peak at 11.23 mN·m; 0.10 N·m leaves ≈1.8× margin on the static case",
    )
    d.tau2 = h.p(
        "torque limit, distal flexion motors",
        0.05,
        "N·m",
        "assumed: 0.6 N at ≤0.035 m from the distal axis is 0.021 N·m; 0.05 N·m ≈2.4× margin",
    )
    d.tau_s = h.p(
        "torque limit, spread motors (worm gear)",
        0.10,
        "N·m",
        "assumed: a 0.6 N tangential tip force at ≤0.09 m from the spread axis is 0.054 N·m",
    )
    d.vel = h.p("joint velocity limit", 3.0, "rad/s", "assumed (000's drives move through their range in ~3 s)")
    d.base_r = h.p("base radius", 45, "mm", "assumed")
    d.base_h = h.p("base height (hand base frame at its bottom face)", 35, "mm", "assumed")
    d.palm_h = h.p("palm plate thickness", 10, "mm", "assumed")
    d.palm_margin = h.p("palm plate overhang beyond the finger-base circle", 14, "mm", "assumed")
    d.kn_h = h.p("knuckle height: palm top to the proximal flexion axis", 13, "mm", "assumed")
    d.kn_r = h.p("knuckle (spread housing) radius", 11, "mm", "assumed")
    d.a_mid = h.p("design posture A for the finger-base circle", -15, "deg", "mid of 000's operational A range")
    d.b_mid = h.p("design posture B for the finger-base circle", 45, "deg", "mid of 000's operational B range")
    d.sphere_d = h.p("grasped sphere diameter", 60, "mm", f"{D}: 'grasping a sphere of diameter 60mm'")
    d.f0 = h.p("external wrench F0 (force part)", [0.15, 0.173, 0.3], "N", f"{D}: F0 = [0.15, 0.173, 0.3, 0, 0, 0]^T")
    d.mu = h.p("friction coefficient", 0.3, "-", f"{D}: μ = 0.3")
    # the finger-base circle: at A_mid, B_mid the fingertip sphere touches the Ø60 sphere on its
    # horizontal great circle (000: 'contact points ... placed uniformly on a great circle').
    d.R_obj = d.sphere_d / 2
    inward = d.l1 * math.sin(d.a_mid) + (d.l2 - d.r2) * math.sin(d.a_mid + d.b_mid)
    d.along = d.l1 * math.cos(d.a_mid) + (d.l2 - d.r2) * math.cos(d.a_mid + d.b_mid)
    d.R_b = d.R_obj + d.r2 + inward
    d.z_palm = d.base_h + d.palm_h
    d.z_flex = d.z_palm + d.kn_h
    return d


def _notes(d: SimpleNamespace) -> list[str]:
    """README prose: layout and frames, and what the document leaves open or gets wrong."""
    R_b, a_mid, b_mid = d.R_b, d.a_mid, d.b_mid
    return [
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


def _palm(h: Hand, d: SimpleNamespace) -> None:
    """Base, palm plate and the middle finger's mount."""
    base_link(h, d.base_r, d.base_h, d.mb)
    mid_block = Prim(
        "box",
        (2 * d.kn_r, 2 * d.kn_r, d.kn_h),
        (-d.R_b, 0, d.z_palm + d.kn_h / 2),
        (0, 0, 0),
        GREY_MOUNT,
        "middle_mount",
    )
    palm_r = d.R_b + d.palm_margin
    cylinder_link(h, "palm", palm_r, d.palm_h, (0, 0, d.base_h + d.palm_h / 2), d.mp, GREY_PALM, "palm", [mid_block])
    h.fixed("palm_joint", "base", "palm", np.eye(4))


def _fingers(h: Hand, d: SimpleNamespace) -> None:
    """The middle finger fixed to the palm, the outer fingers on spread knuckles; one motor per joint."""
    design = PlanarFinger(
        ("mcp", "ip"),
        ("proximal", "distal"),
        (d.l1, d.l2),
        (d.r1, d.r2),
        (d.m1, d.m2),
        (d.a_lim, d.b_lim),
        (d.tau1, d.tau2),
        d.vel,
    )
    flex_prov_a = f"{D}: operational A ∈ [−30°, 0] (here the joint value is A); mechanical limits assumed wider"
    flex_prov_b = f"{D}: operational B ∈ [30°, 60°] (here the joint value is B); mechanical limits assumed wider"
    t1p = "assumed Maxon motor + gearhead rating (000: grasp ≈0.6 N at ≈0.09 m, torque peak 11.23 mN·m)"

    def flexion(name, parent, T_base, knuckles):
        planar_finger(h, name, parent, T_base, design, HUES[name], knuckles)
        h.meta(f"{name}_mcp", "motor", flex_prov_a, d.tau1, t1p)
        h.meta(f"{name}_ip", "motor", flex_prov_b, d.tau2, t1p)

    # middle finger: fixed to the palm; base frame x = +z (finger), y = +x (closing), z = +y (axis)
    flexion("middle", "palm", T_of(axes([0, 0, 1], [1, 0, 0], [0, 1, 0]), (-d.R_b, 0, d.z_flex)), [])
    # outer fingers: spread joint at the palm top, knuckle, then the planar finger (closing toward -x at 0)
    R_out = axes([0, 0, 1], [-1, 0, 0], [0, -1, 0])
    for name, sy, axis in (("left", 1.0, (0, 0, 1)), ("right", -1.0, (0, 0, -1))):
        kn = f"{name}_knuckle"
        knuckle_link(h, kn, d.kn_r, d.kn_h, d.mk, HUES[name])
        pos = (d.R_b * math.cos(60 * DEG), sy * d.R_b * math.sin(60 * DEG), d.z_palm)
        h.revolute(f"{name}_spread", "palm", kn, T_of(None, pos), d.sp_lim[0], d.sp_lim[1], d.tau_s, d.vel, axis=axis)
        flexion(name, kn, T_of(R_out, (0, 0, d.kn_h)), [kn])
    for name in ("left", "right"):
        spread_prov = "assumed worm-gear drive (0.6 N at ≤0.09 m)"
        h.meta(f"{name}_spread", "motor", "assumed (000 gives no spread range)", d.tau_s, spread_prov)
    h.add_motors([j.name for j in h.movable()])


def _preset(h: Hand, d: SimpleNamespace) -> None:
    """The Ø60 sphere, three fingertips on its horizontal great circle, 120° layout."""
    a0, b0 = d.a_op[0], d.b_op[0]
    open_q = {"middle_mcp": a0, "middle_ip": b0}
    for name in ("left", "right"):
        open_q |= {f"{name}_spread": 60 * DEG, f"{name}_mcp": a0, f"{name}_ip": b0}
    h.add_preset(
        "sphere60",
        "sphere",
        [d.R_obj],
        float(np.linalg.norm(d.f0)) / G,
        (0.0, 0.0, d.z_flex + d.along),
        np.eye(3),
        open_q,
        ["middle", "left", "right"],
        "000's sphere, centred on the hand axis at the height where the fingertips touch its "
        "horizontal great circle at A = −15°, B = 45°; spreads at 60° (120° layout), open pose A = −30°, "
        "B = 30° (both ends of 000's operational ranges); closing A first touches the sphere within the "
        "operational range. Mass = |F0|/g (assumed), weight along −z (the hand points up).",
        mu=d.mu,
    )


def _extra(d: SimpleNamespace) -> dict:
    """hand.toml `[extra]`: 000's planar model, grasp data, torque table and the derived layout."""
    return {
        "planar_model": {
            "l1": d.l1,
            "l2": d.l2,
            "A_operational": d.a_op,
            "B_operational": d.b_op,
            "A_joint": "mcp",
            "B_joint": "ip",
        },
        "grasp_000": {
            "sphere_diameter": d.sphere_d,
            "mu": d.mu,
            "F0": list(d.f0) + [0.0, 0.0, 0.0],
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
        "layout": {"finger_base_circle_radius": d.R_b, "flexion_axis_height": d.z_flex},
    }
