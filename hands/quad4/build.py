"""quad4 — document 001's anthropomorphic four-fingered hand: a D-H thumb and three planar fingers, DIP = PIP."""

from __future__ import annotations

import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from hands._build import (
    GREY_PALM,
    G,
    Hand,
    PlanarFinger,
    Prim,
    Rx_T,
    Seg,
    T_of,
    Tx,
    axes,
    base_link,
    box_palm,
    finger,
    frame_from_axes,
    planar_finger,
    rot_x,
    shade,
)

D = "document 001"
RANGE_PROV = "assumed (001 gives no joint ranges)"
TORQUE_PROV = "assumed; covers 001's STEP torque (see README)"


def build() -> Hand:
    """The quad4 hand."""
    h = Hand(
        "quad4",
        "Anthropomorphic four-fingered hand (thumb, index, middle, ring), 9 actuated / 13 joints",
        "001_a67787d8d38f55fc.txt",
        "Four fingers of three phalanges each; thumb with a two-DOF MCP (abduction + flexion) and a PIP, the "
        "other fingers MCP + PIP flexion; every DIP follows its PIP 1:1 through the '∞-shaped' steel-wire "
        "coupling. Designed to hold a 3 kg aluminium cylinder in a power grasp.",
    )
    d = _dimensions(h)
    h.notes += _notes(d)
    _palm(h, d)
    _thumb(h, d)
    _fingers(h, d)
    h.add_motors([j.name for j in h.movable() if j.mimic is None])
    _presets(h, d)
    h.extra = _extra(d)
    return h


def _dimensions(h: Hand) -> SimpleNamespace:
    """Every number of the hand (SI), recorded with its provenance."""
    d = SimpleNamespace()
    # --- dimensions (001 prints no numbers: human proportions assumed) ---
    hum = "assumed: human-like proportions (001 only says the hand mirrors human proportions)"
    d.tL = h.p("thumb phalanx lengths L1, L2, L3 (proximal, medial, distal)", [45, 35, 28], "mm", hum)
    d.iL = h.p("index phalanx lengths (proximal, medial, distal)", [46, 27, 22], "mm", hum)
    d.mL = h.p("middle phalanx lengths (proximal, medial, distal)", [50, 31, 23], "mm", hum)
    d.rL = h.p("ring phalanx lengths (proximal, medial, distal)", [47, 30, 22], "mm", hum)
    d.t_r = h.p("thumb phalanx radius", 10, "mm", "assumed")
    d.f_r = h.p("finger phalanx radius (distal: 8 mm)", 9, "mm", "assumed: human finger ≈ Ø18 mm")
    d.f_rd = h.p("finger distal / fingertip radius", 8, "mm", "assumed")
    d.palm_size = h.p("palm box (thickness x, width y, length z)", [24, 76, 95], "mm", "assumed, human-like")
    d.wrist = h.p("wrist flange (radius, height); hand base frame at its bottom", [26, 20], "mm", "assumed")
    d.mcp_z = h.p(
        "finger MCP heights above the wrist (index, middle, ring)",
        [113, 115, 111],
        "mm",
        "assumed: palm length + a human-like stagger",
    )
    d.mcp_y = h.p(
        "finger MCP lateral positions y (index, middle, ring)",
        [23, 0, -23],
        "mm",
        "assumed: 23 mm pitch (Ø18 phalanges, 5 mm gaps); thumb side is +y (a right hand)",
    )
    d.th_pos = h.p(
        "thumb D-H base origin (x, y, z)",
        [24, 30, 42],
        "mm",
        "assumed: on the thenar block, in front of the palm at its lower radial corner",
    )
    d.th_x = h.p(
        "thumb D-H base x0 (thumb direction at θ1 = θ2 = 0), unnormalised",
        [1.0, 0.35, 0.25],
        "-",
        "assumed: pointing out of the palm (+x), a little radial and up",
    )
    d.th_z = h.p(
        "thumb D-H base z0 hint (abduction axis = flexion direction), unnormalised",
        [0.0, -0.35, 1.0],
        "-",
        "assumed: up the palm and a little across it, so flexion curls the thumb up toward the fingers",
    )
    # --- ranges: 001 prints none ---
    d.r_abd = h.p(
        "thumb θ1 (MCP abduction) range",
        [-20, 60],
        "deg",
        "assumed (001 gives no ranges): 0 = thumb out of the palm, + = toward the radial side",
    )
    d.r_flex = h.p("MCP flexion range (thumb θ2 and fingers)", [0, 90], "deg", "assumed (001 gives no ranges)")
    d.r_pip = h.p(
        "PIP flexion range (thumb θ3 and fingers); DIP = PIP",
        [0, 90],
        "deg",
        "assumed (001 gives no ranges); DIP range = PIP range through the 1:1 coupling (001)",
    )
    # --- torques: must allow 001's STEP torques ---
    d.t_abd = h.p(
        "torque limit, thumb abduction",
        1.0,
        "N·m",
        "assumed: ≥ 001's largest thumb STEP torque 700 N·mm, in case τ1,1 is the abduction joint",
    )
    d.t_tm = h.p(
        "torque limit, thumb MCP flexion",
        1.0,
        "N·m",
        "001: thumb STEP torque τ1,1 reaches −700 N·mm (sign: 001's frame); 1.0 N·m ≥ 0.7 N·m",
    )
    d.t_tp = h.p(
        "torque limit, thumb PIP (drives the DIP through the wire)",
        0.5,
        "N·m",
        "001: thumb STEP torque τ1,2 reaches −300 N·mm; 0.5 N·m ≥ 0.3 N·m",
    )
    d.t_fm = h.p("torque limit, finger MCP flexion", 0.3, "N·m", "001: τi,1 = STEP(.., 30, 5, 200) N·mm; 0.3 ≥ 0.2 N·m")
    d.t_fp = h.p(
        "torque limit, finger PIP (drives the DIP)", 0.1, "N·m", "001: τi,2 = STEP(.., 20, 1, 70) N·mm; 0.1 ≥ 0.07 N·m"
    )
    d.vel = h.p("joint velocity limit", 3.0, "rad/s", "assumed")
    d.tm = h.p(
        "thumb masses (knuckle, proximal, medial, distal)",
        [10, 40, 28, 16],
        "g",
        "assumed: LY12 aluminium phalange plates (001) with joint hardware",
    )
    d.fm = h.p("finger masses (proximal, medial, distal)", [30, 20, 12], "g", "assumed: LY12 aluminium plates")
    d.pm = h.p("palm mass (houses the motors)", 350, "g", "assumed")
    d.bm = h.p("wrist flange mass", 150, "g", "assumed")
    d.cyl_r = h.p("power-grasp cylinder radius", 35, "mm", "assumed (001 gives the mass only)")
    d.cyl_m = h.p("power-grasp cylinder mass", 3, "kg", f"{D}: 'a 3 kg aluminum cylinder'")
    d.rho = h.p("aluminium density", 2700, "kg/m^3", "assumed (001: 'aluminum cylinder'; LY12 ≈ 2780)")
    d.cyl_gap = h.p(
        "cylinder clearance to the palm front in the open pose",
        0.5,
        "mm",
        "assumed: resting on the palm, inside the 1 mm contact band (a power grasp loads the palm)",
    )
    d.cyl_mu = h.p("friction coefficient, phalanx pads on aluminium", 0.5, "-", "assumed (001 states no μ)")
    d.z_c = h.p(
        "cylinder centre height",
        100,
        "mm",
        "assumed: above the open thumb, in front of the palm's upper half (test: no overlap when open)",
    )
    return d


def _notes(d: SimpleNamespace) -> list[str]:
    """README prose: layout and frames, and what the document leaves open or gets wrong."""
    cyl_m, rho, cyl_r = d.cyl_m, d.rho, d.cyl_r
    return [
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


def _palm(h: Hand, d: SimpleNamespace) -> None:
    """Wrist flange, palm box and thenar block."""
    px, py, pz = d.palm_size
    wr, wh = d.wrist
    base_link(h, wr, wh, d.bm)
    thenar = Prim("box", (0.022, 0.030, 0.040), (0.008, 0.026, wh + 0.024), (0, 0, 0), GREY_PALM, "palm")
    box_palm(h, (px, py, pz), (0, 0, wh + pz / 2), d.pm, [thenar])
    h.fixed("palm_joint", "base", "palm", np.eye(4))


def _thumb(h: Hand, d: SimpleNamespace) -> None:
    """001's D-H thumb: abduction knuckle, then MCP, PIP and the coupled DIP."""
    rows = (  # joint / link suffix, origin, limits, effort, length, radius, mass, shade
        ("abd", "knuckle", np.eye(4), d.r_abd, d.t_abd, 0.0, d.t_r * 1.1, d.tm[0], 0.0),
        ("mcp", "proximal", Rx_T(math.pi / 2), d.r_flex, d.t_tm, d.tL[0], d.t_r, d.tm[1], 0.15),
        ("pip", "medial", Tx(d.tL[0]), d.r_pip, d.t_tp, d.tL[1], d.t_r, d.tm[2], 0.45),
        ("dip", "distal", Tx(d.tL[1]), d.r_pip, d.t_tp, d.tL[2], d.t_r, d.tm[3], 0.75),
    )
    hue = 0.0
    segs = [
        Seg(f"thumb_{j}", f"thumb_{lk}", T, lim[0], lim[1], eff, d.vel, L, r, m, shade(hue, k))
        for j, lk, T, lim, eff, L, r, m, k in rows
    ]
    segs[-1] = replace(segs[-1], mimic=("thumb_pip", 1.0, 0.0), fingertip=True, tip_rgba=shade(hue, 1.0))
    finger(h, "thumb", "palm", T_of(frame_from_axes(d.th_x, d.th_z), d.th_pos), segs, Tx(d.tL[2]))
    h.meta("thumb_abd", "motor", RANGE_PROV, d.t_abd, TORQUE_PROV)
    h.meta("thumb_mcp", "motor", RANGE_PROV, d.t_tm, TORQUE_PROV)
    h.meta("thumb_pip", "motor", RANGE_PROV, d.t_tp, TORQUE_PROV)
    h.meta(
        "thumb_dip",
        "coupled",
        "= thumb_pip (001: θ4 = θ3, 1:1 wire coupling)",
        torque_provenance="no motor; URDF effort = the thumb_pip motor's limit (1:1 wire)",
    )


def _fingers(h: Hand, d: SimpleNamespace) -> None:
    """Index, middle and ring: planar MCP, PIP and a DIP coupled 1:1 to the PIP."""
    design = PlanarFinger(
        ("mcp", "pip", "dip"),
        ("proximal", "medial", "distal"),
        (),
        (d.f_r, d.f_r, d.f_rd),
        tuple(d.fm),
        (d.r_flex, d.r_pip, d.r_pip),
        (d.t_fm, d.t_fp, d.t_fp),
        d.vel,
        couple_last=True,
        start=0.1,
    )
    R_f = axes([0, 0, 1], [1, 0, 0], [0, 1, 0])
    hues = {"index": 0.33, "middle": 0.60, "ring": 0.11}
    for (name, Ls), y, z in zip((("index", d.iL), ("middle", d.mL), ("ring", d.rL)), d.mcp_y, d.mcp_z, strict=True):
        planar_finger(h, name, "palm", T_of(R_f, (0.0, y, z)), replace(design, lengths=tuple(Ls)), hues[name])
        h.meta(f"{name}_mcp", "motor", RANGE_PROV, d.t_fm, TORQUE_PROV)
        h.meta(f"{name}_pip", "motor", RANGE_PROV, d.t_fp, TORQUE_PROV)
        h.meta(
            f"{name}_dip",
            "coupled",
            f"= {name}_pip (001: DIP coupled 1:1 to PIP)",
            torque_provenance=f"no motor; URDF effort = the {name}_pip motor's limit (1:1 wire)",
        )


def _presets(h: Hand, d: SimpleNamespace) -> None:
    """The 3 kg aluminium cylinder, axis along y across the palm, under 001's two load cases."""
    cyl_L = d.cyl_m / (d.rho * math.pi * d.cyl_r**2)
    x_c = d.palm_size[0] / 2 + d.cyl_r + d.cyl_gap
    cyl_q = {j.name: 0.0 for j in h.movable() if j.mimic is None}
    cyl_place = (
        "001's 3 kg aluminium cylinder (r = 35 mm assumed, length from m = ρπr²L), axis along y across the "
        "palm, resting on it (0.5 mm) above the open thumb; the fingers wrap it from above, the thumb from "
        "below (power grasp). "
    )
    for name, case, load, gravity in (
        (
            "cylinder3kg",
            "palm up (the palm carries it)",
            "Load case: palm up (gravity along −x, into the palm), so the palm carries the weight and "
            "the fingers hold the cylinder on it.",
            (-G, 0.0, 0.0),
        ),
        (
            "cylinder3kg_friction",
            "axis vertical (friction holds it)",
            "Load case: 001's claim that friction balances the weight — cylinder axis "
            "vertical, thumb up (gravity along −y, tangent to every contact). Infeasible within the assumed motor "
            "limits: index_mcp and thumb_mcp saturate (see README).",
            (0.0, -G, 0.0),
        ),
    ):
        h.add_preset(
            name,
            "cylinder",
            [d.cyl_r, cyl_L],
            d.cyl_m,
            (x_c, 0.0, d.z_c),
            rot_x(math.pi / 2),
            cyl_q,
            ["thumb", "index", "middle", "ring"],
            cyl_place + load,
            mu=d.cyl_mu,
            gravity=gravity,
            load_case=case,
        )


def _extra(d: SimpleNamespace) -> dict:
    """hand.toml `[extra]`: 001's thumb D-H, STEP torques, contact forces and material."""
    return {
        "thumb_dh_001": {
            "convention": "standard D-H (a_i, alpha_i per row); "
            "001's headings a_{i-1}, alpha_{i-1} do not give its matrices",
            "a": [0.0, d.tL[0], d.tL[1], d.tL[2]],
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
