"""linkage3 — document 003's underactuated linkage hand with a variable palm: its open chain in the URDF, the
four-bar transmission of each finger in hand.toml's `[[linkages]]`."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from hands._build import (
    DEG,
    GREY_MOUNT,
    Hand,
    PlanarFinger,
    Prim,
    T_of,
    axes,
    base_link,
    box_palm,
    knuckle_link,
    planar_finger,
)

D = "document 003"
HUES = {"thumb": 0.0, "left": 0.33, "right": 0.60}


def build() -> Hand:
    """The linkage3 hand."""
    h = Hand(
        "linkage3",
        "Underactuated linkage hand with variable palm, 10 DOF / 4 actuators",
        "003_c04659a870a4ef1f.txt",
        "Three modular linkage-driven fingers (phalanges 45 / 30 / 24 mm) on a 59 mm variable palm on which "
        "two fingers turn oppositely under one palm actuator; each finger's motor drives θ1, θ2, θ3 through "
        "003's two four-bars (hand.toml [[linkages]]), θ2, θ3 passive and spring-loaded.",
    )
    d = _dimensions(h)
    h.notes += _notes(d)
    _palm(h, d)
    _fingers(h, d)
    h.add_motors([f"{name}_theta1" for name in ("thumb", "left", "right")])
    h.add_actuator("M_palm", ["palm_left", "palm_right"])
    _preset(h, d)
    h.extra = _extra(d)
    h.linkages = [_linkage(name, d) for name in ("thumb", "left", "right")]
    return h


# what document 003 leaves undefined (app/core/linkage/document003.py says how they were chosen)
TERNARY = 1.18983326  # δ, rad: from o2p2 to o2p3 on the ternary link
DISTAL_OFFSET = 5.32713721  # ψ3, rad: o3p4 from the distal phalanx's axis
SPRING_LEVER = 5.0  # mm, assumed: 003's extension springs (N/mm) on a 5 mm lever -> k r² N·m/rad
SPRING_PRETENSION = 2.0  # mm, assumed: each spring stretched 2 mm at its lower stop -> preload k x r N·m


def _linkage(name: str, d: SimpleNamespace) -> dict:
    """A `[[linkages]]` entry: 003's averaged four-bars driving θ1, θ2, θ3 with the springs as torsion."""
    fb, springs = d.fb, d.springs
    torsion = [round(k * (SPRING_LEVER * 1e-3) ** 2, 12) for k in springs]  # N/m · m² = N·m/rad
    preload = [round(k * SPRING_PRETENSION * SPRING_LEVER * 1e-6, 12) for k in springs]  # N/m · m · m = N·m
    return {
        "finger": name,
        "motor": f"{name}_motor",
        "joints": [f"{name}_theta{k}" for k in (1, 2, 3)],
        "mode": "enveloping",
        "phalanges": list(d.Ls),
        "ternary": TERNARY,
        "distal_offset": DISTAL_OFFSET,
        "springs": [{"stiffness": t, "preload": p} for t, p in zip(torsion, preload, strict=True)],
        "linkage1": {"crank": fb[0], "coupler": fb[1], "rocker": fb[2], "branch": 1},
        "linkage2": {"crank": fb[3], "coupler": fb[4], "rocker": fb[5], "branch": 1},
    }


def _dimensions(h: Hand) -> SimpleNamespace:
    """Every number of the hand (SI), recorded with its provenance; then the derived layout."""
    d = SimpleNamespace()
    d.Ls = h.p("phalanx lengths l1, l2, l3", [45, 30, 24], "mm", f"{D}: l1 = 45, l2 = 30, l3 = 24 mm")
    d.t1 = h.p("θ1 range (from the palm plane, 90° = perpendicular)", [70, 120], "deg", f"{D}: 70° ≤ θ1 ≤ 120°")
    d.t2 = h.p("θ2 range", [0, 90], "deg", f"{D}: 0° ≤ θ2 ≤ 90°")
    d.t3 = h.p("θ3 range", [0, 90], "deg", f"{D}: 0° ≤ θ3 ≤ 90°")
    d.T = h.p("finger driving torque T_o1p1", 1000, "N·mm", f"{D}: T_o1p1 = 1000 N·mm")
    d.palm_len = h.p("palm length", 59, "mm", f"{D}: 'we set the palm length to 59 mm' (0.4–0.6 × 99 mm finger)")
    d.pr = h.p(
        "palm-rotation range of the two turning fingers",
        [0, 90],
        "deg",
        "assumed (003 gives none): 0 = three-finger parallel, 60° = three-finger opposing (120°), "
        "90° = two-finger opposing",
    )
    d.t_palm = h.p("palm actuator torque limit", 0.5, "N·m", "assumed (003 gives none)")
    d.vel = h.p("joint velocity limit", 2.0, "rad/s", "assumed (003: step(time, 0, 0.5, 1000) — full torque in 0.5 s)")
    d.rad = h.p("phalanx radii", [8, 8, 7], "mm", "assumed")
    d.ms = h.p("phalanx masses", [20, 14, 10], "g", "assumed: aluminium links")
    d.mm_ = h.p("turning finger mount mass (with finger motor)", 40, "g", "assumed")
    d.base = h.p("base (radius, height); hand base frame at its bottom", [40, 15], "mm", "assumed")
    d.palm_box = h.p("palm box (x, y, z)", [96, 100, 15], "mm", "assumed")
    d.pivot = h.p("θ1 pivot height above the palm top", 10, "mm", "assumed")
    d.pm = h.p("palm mass", 200, "g", "assumed")
    d.bm = h.p("base mass", 150, "g", "assumed")
    d.sph = h.p("medium sphere radius", 35, "mm", f"{D}: 'enveloping a sphere of radius 35 mm'")
    d.sph_m = h.p("sphere mass", 0.2, "kg", "assumed (003 gives none)")
    d.gap = h.p("sphere clearance above the palm in the open pose", 3, "mm", "assumed")
    d.springs = h.p("spring stiffnesses 1, 2, 3", [1, 0.7, 1.2], "N/mm", f"{D}: 1, 0.7, 1.2 N/mm")
    d.fb = h.p(
        "averaged four-bar variables a1, b1, c1, a2, b2, c2",
        [32.92, 40.57, 17.82, 30.14, 36.81, 13.14],
        "mm",
        f"{D}, Table 2, 'Average' row",
    )

    # the two turning fingers sit at (+palm_len/2, ±s); s is chosen so that at 60° palm rotation the three
    # fingers close toward one point (the 120° 'three-finger opposing' layout)
    d.xo = d.palm_len / 2
    d.c = d.xo / 3.0  # centre of the 120° layout on the x axis: (xo + c) = 2 (xo - c)  ->  c = xo / 3
    d.s = (d.xo - d.c) * math.tan(60 * DEG)
    d.R_b = d.xo + d.c
    d.z_pt = d.base[1] + d.palm_box[2]  # palm top
    return d


def _notes(d: SimpleNamespace) -> list[str]:
    """README prose: layout and frames, and what the document leaves open or gets wrong."""
    xo, s, c = d.xo, d.s, d.c
    return [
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
        "**The transmission is in hand.toml, not in the URDF.** The two four-bar linkages (o1o2p2p1, "
        "o2o3p4p3), the springs and the finger motor's input link o1p1 are not URDF joints: each finger's "
        "`[[linkages]]` entry gives 003's averaged a1, b1, c1, a2, b2, c2, the ternary angle δ and distal "
        "offset ψ3 that 003 leaves undefined (chosen in app/core/linkage/document003.py), and the springs "
        f"(003's 1, 0.7, 1.2 N/mm on an assumed {SPRING_LEVER:g} mm lever, pretensioned by an assumed "
        f"{SPRING_PRETENSION:g} mm so that the free finger swings as one body). The motor `<f>_motor` "
        "turns o1p1 with 003's T_o1p1 = 1000 N·mm = 1.0 N·m (θ1's torque limit); θ2 and θ3 are `passive`: "
        "their torques are fixed by the springs and the linkage, never free motors. URDF effort on the passive "
        "joints = 1.0 N·m is not used by the grasp-force solver.",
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


def _palm(h: Hand, d: SimpleNamespace) -> None:
    """Base, palm box and the thumb's mount."""
    bR, bH = d.base
    base_link(h, bR, bH, d.bm)
    thumb_mount = Prim("box", (0.02, 0.024, d.pivot), (-d.xo, 0, d.z_pt + d.pivot / 2), (0, 0, 0), GREY_MOUNT, "mount")
    box_palm(h, d.palm_box, (0.0, 0, bH + d.palm_box[2] / 2), d.pm, [thumb_mount])
    h.fixed("palm_joint", "base", "palm", np.eye(4))


def _fingers(h: Hand, d: SimpleNamespace) -> None:
    """The fixed thumb and the two fingers on oppositely turning palm turntables (`palm_right` mimics)."""
    design = PlanarFinger(
        ("theta1", "theta2", "theta3"),
        ("proximal", "medial", "distal"),
        tuple(d.Ls),
        tuple(d.rad),
        tuple(d.ms),
        (d.t1, d.t2, d.t3),
        (d.T, d.T, d.T),
        d.vel,
        start=0.1,
    )
    # base frames: x = outward in the palm plane, y = +z (palm normal), z = x × y (flexion axis)
    T_thumb = T_of(axes([-1, 0, 0], [0, 0, 1], [0, 1, 0]), (-d.xo, 0, d.z_pt + d.pivot))
    planar_finger(h, "thumb", "palm", T_thumb, design, HUES["thumb"])
    _finger_meta(h, "thumb", d.T)
    R_turn = axes([1, 0, 0], [0, 0, 1], [0, -1, 0])
    pr = d.pr
    for name, sy, mim in (("left", 1.0, None), ("right", -1.0, ("palm_left", -1.0, 0.0))):
        mt = f"{name}_mount"
        knuckle_link(h, mt, 0.013, d.pivot, d.mm_, HUES[name])
        lim = pr if mim is None else (-pr[1], -pr[0])  # the mimic's range is the image of palm_left's
        T_turn = T_of(None, (d.xo, sy * d.s, d.z_pt))
        h.revolute(f"palm_{name}", "palm", mt, T_turn, lim[0], lim[1], d.t_palm, d.vel, mimic=mim)
        planar_finger(h, name, mt, T_of(R_turn, (0, 0, d.pivot)), design, HUES[name], [mt])
        _finger_meta(h, name, d.T)
    h.meta("palm_left", "motor", "assumed (003 gives no palm turning range)", d.t_palm, "assumed")
    h.meta(
        "palm_right",
        "coupled",
        "= −palm_left (one palm actuator turns both fingers oppositely)",
        torque_provenance="no motor of its own; URDF effort = the palm actuator's limit",
    )


def _finger_meta(h: Hand, name: str, T: float) -> None:
    """θ1 motor-driven (003's T_o1p1 = `T` N·m), θ2 and θ3 passive and spring-loaded."""
    h.meta(
        f"{name}_theta1",
        "motor",
        "document 003: 70° ≤ θ1 ≤ 120°",
        T,
        "document 003: T_o1p1 = 1000 N·mm (through the linkage; modelled as acting on θ1)",
    )
    for k, spring in ((2, "0.7"), (3, "1.2")):
        h.meta(
            f"{name}_theta{k}",
            "passive",
            f"document 003: 0° ≤ θ{k} ≤ 90°",
            torque_provenance=f"passive, spring-loaded (003: spring {k} = {spring} N/mm); URDF effort = T_o1p1 bound",
        )


def _preset(h: Hand, d: SimpleNamespace) -> None:
    """003's medium sphere at the centre of the 120° layout, fingers leaning out: resting on the palm (first:
    the one the workbench opens with) and 3 mm above it."""
    open_q = {}
    for j in h.movable():
        if j.mimic:
            continue
        open_q[j.name] = 60 * DEG if j.name == "palm_left" else (d.t1[0] if j.name.endswith("theta1") else 0.0)
    mu = h.p("friction coefficient, phalanges on the sphere", 0.5, "-", "assumed (003 states no μ)")
    rest = h.p("sphere clearance above the palm, resting case", 0.5, "mm", "assumed (within the 1 mm contact band)")
    h.add_preset(
        "sphere35_on_palm",
        "sphere",
        [d.sph],
        d.sph_m,
        (d.c, 0.0, d.z_pt + d.sph + rest),
        np.eye(3),
        open_q,
        ["thumb", "left", "right"],
        "sphere35 resting on the palm (0.5 mm, within the contact band): the enveloping fingers press it onto "
        "the palm, which carries what their squeeze pushes down. Without the palm (sphere35) the passive "
        "joints' springs and linkages fix the phalanx forces and the motors would need far more than 1 N·m.",
        mu=mu,
    )

    h.add_preset(
        "sphere35",
        "sphere",
        [d.sph],
        d.sph_m,
        (d.c, 0.0, d.z_pt + d.sph + d.gap),
        np.eye(3),
        open_q,
        ["thumb", "left", "right"],
        "003's medium sphere (R = 35 mm) for an enveloping grasp: palm at 60° (three-finger opposing), "
        "θ1 = 70° (fingers leaning out), sphere 3 mm above the palm at the 120° layout's centre; closing "
        "θ1 brings the proximal phalanges onto it first, then θ2, θ3 wrap. Palm up: weight along −z.",
        mu=mu,
    )


def _extra(d: SimpleNamespace) -> dict:
    """hand.toml `[extra]`: 003's four-bar design data, springs, drive and printed results."""
    fb, springs, T, palm_len, Ls, s, c, R_b = d.fb, d.springs, d.T, d.palm_len, d.Ls, d.s, d.c, d.R_b
    return {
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
