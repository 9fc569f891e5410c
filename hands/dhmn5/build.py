"""dhmn5 — document 004's DH-MN-I five-fingered hand: 4 servo joints a finger and a pressure sensor a segment."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from hands._build import (
    GREY_PALM,
    G,
    Hand,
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
    rot_x,
    shade,
)

D = "document 004"
NAMES = ["thumb", "index", "middle", "ring", "little"]
HUES = {"thumb": 0.0, "index": 0.33, "middle": 0.60, "ring": 0.11, "little": 0.80}
SEGMENTS = ["metacarpal", "proximal", "medial", "distal"]
JOINTS = ["cmc", "mp", "pip", "dip"]


def build() -> Hand:
    """The dhmn5 hand."""
    h = Hand(
        "dhmn5",
        "DH-MN-I five-fingered hand, 20 DOF",
        "004_e576ee4f8283b00f.txt",
        "Fully servo-driven five-fingered hand: every finger (thumb … little) has CMC abduction and MP, PIP, "
        "DIP flexion (4 × 5 = 20 DOF), with a pressure sensor on each phalanx and metacarpal.",
    )
    d = _dimensions(h)
    h.notes += _notes(d)
    _palm(h, d)
    sensor_index = {}
    for fi, (name, T_base) in enumerate(_finger_bases(d).items()):
        for k, sg in enumerate(_finger(h, d, name, T_base)):
            sensor_index[f"F{fi + 1}{4 - k}"] = _sensor(h, sg, k)
    h.add_motors([j.name for j in h.movable()], prefix="S")
    q_open = {j.name: 0.0 for j in h.movable()}
    _bottle(h, d, q_open)
    _pencil(h, d, q_open)
    a, fric = d.a, d.fric
    h.extra = {
        "dh_004": {
            "a": a,
            "alpha": [math.pi / 2, 0.0, 0.0, 0.0],
            "d": [0.0, 0.0, 0.0, 0.0],
            "joints": ["cmc", "mp", "pip", "dip"],
            "ik_coupling_note": "004's IK assumes theta4 = 2/3 theta3; the hardware (and URDF) keep it free",
        },
        "sensor_index": sensor_index,
        "cffca_004": {
            "friction": fric,
            "Fq_bottle_N": 1.6366,
            "Fq_pencil_N": 0.21217,
            "band_bottle_N": 0.2,
            "band_pencil_N": 0.03,
        },
    }
    return h


def _dimensions(h: Hand) -> SimpleNamespace:
    """Every number of the hand (SI), recorded with its provenance."""
    d = SimpleNamespace()
    d.a = h.p(
        "D-H link lengths a1 (metacarpal), a2, a3, a4 — every finger",
        [58, 58, 58, 42],
        "mm",
        f"{D}: a1 = 58 mm (metacarpal), a2 = 58, a3 = 58, a4 = 42 mm",
    )
    d.cmc = h.p("CMC abduction range", [-20, 20], "deg", f"{D}: CMC −20° to 20°")
    d.flex = h.p("MP, PIP, DIP flexion range", [0, 90], "deg", f"{D}: DIP, PIP, MP 0° to 90°")
    d.tau = h.p(
        "servo torque limit (all 20 joints)",
        0.2,
        "N·m",
        "assumed: MG90S-class metal-gear micro servo, ≈1.8–2.2 kg·cm stall (4.8–6 V) ≈ 0.18–0.22 N·m; "
        "004 only says 'servo motors'",
    )
    d.vel = h.p("servo velocity limit", 10.0, "rad/s", "assumed: MG90S-class, ≈0.1 s / 60°")
    d.r_mc = h.p("metacarpal radius", 8.5, "mm", "assumed")
    d.r_ph = h.p("proximal / medial phalanx radius", 9, "mm", "assumed")
    d.r_d = h.p("distal phalanx / fingertip radius", 8.5, "mm", "assumed")
    d.ms = h.p(
        "segment masses (metacarpal, proximal, medial, distal)",
        [30, 28, 25, 18],
        "g",
        "assumed: aluminium frame + one micro servo (≈13 g) each",
    )
    d.pm = h.p("palm (carpal block + dorsal plate) mass", 150, "g", "assumed")
    d.bm = h.p("wrist flange mass", 100, "g", "assumed")
    d.wrist = h.p("wrist flange (radius, height); hand base frame at its bottom", [28, 15], "mm", "assumed")
    d.carpal = h.p("carpal block (x, y, z) on top of the flange", [24, 84, 14], "mm", "assumed")
    d.cmc_y = h.p(
        "CMC positions y (index, middle, ring, little)",
        [28.5, 9.5, -9.5, -28.5],
        "mm",
        "assumed: 19 mm pitch (Ø17 metacarpals, 2 mm gaps); thumb side is +y (a right hand)",
    )
    d.cmc_z = h.p(
        "CMC heights z (index, middle, ring, little)",
        [31, 33, 31, 24],
        "mm",
        "assumed: human-like stagger (little finger set back)",
    )
    d.fan = h.p(
        "finger fan angles about the palm normal (index, middle, ring, little)",
        [5, 1.5, -1.5, -5],
        "deg",
        "assumed: fingers splay slightly, like a relaxed hand (positive = toward the thumb)",
    )
    d.th_pos = h.p(
        "thumb D-H base origin (x, y, z)",
        [14, 36, 20],
        "mm",
        "assumed: lower radial corner of the palm, in front of the wrist (the CMC of a thumb)",
    )
    d.th_x = h.p(
        "thumb D-H base x0 (metacarpal direction at θ1 = 0), unnormalised",
        [0.8, 0.3, 0.5],
        "-",
        "assumed: out of the palm (+x), radial and up — an opposed thumb that passes below an object "
        "held across the palm",
    )
    d.th_z = h.p(
        "thumb D-H base z0 hint (abduction axis = flexion direction), unnormalised",
        [-0.3, -0.5, 1.0],
        "-",
        "assumed: up the palm and across it (−y), so flexion curls the thumb up toward the index and middle fingertips",
    )
    d.bottle = h.p("bottle (diameter, height)", [64, 196], "mm", f"{D}: 'diameter 64 mm, height 196 mm'")
    d.bottle_m = h.p("bottle mass", 33.4, "g", f"{D}: 'mass 33.4 g'")
    d.pencil = h.p("pencil (diameter, length)", [6.5, 177], "mm", f"{D}: 'diameter 6.5 mm, length 177 mm'")
    d.pencil_m = h.p("pencil mass", 4.33, "g", f"{D}: 'mass 4.33 g'")
    d.fric = h.p("friction coefficient used by 004", 0.2, "-", f"{D}: f = 0.2")
    return d


def _notes(d: SimpleNamespace) -> list[str]:
    """README prose: layout and frames, and what the document leaves open or gets wrong."""
    return [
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


def _palm(h: Hand, d: SimpleNamespace) -> None:
    """Wrist flange, carpal block and the dorsal plate behind the metacarpals."""
    wr, wh = d.wrist
    base_link(h, wr, wh, d.bm)
    cz = d.carpal[2]
    dorsal_x = -(d.r_mc + 0.001 + 0.003)
    dorsal = Prim("box", (0.006, 0.080, 0.060), (dorsal_x, 0.0, wh + cz + 0.024), (0, 0, 0), GREY_PALM, "palm")
    box_palm(h, d.carpal, (0, 0.004, wh + cz / 2), d.pm, [dorsal], com=(0, 0, wh + cz / 2))
    h.fixed("palm_joint", "base", "palm", np.eye(4))


def _finger_bases(d: SimpleNamespace) -> dict[str, np.ndarray]:
    """Each finger's 004 D-H base frame in the palm, thumb first."""
    R_fing = axes([0, 0, 1], [0, -1, 0], [1, 0, 0])  # x0 = +z, y0 = -y, z0 = +x
    bases = {"thumb": T_of(frame_from_axes(d.th_x, d.th_z), d.th_pos)}
    for name, y, z, phi in zip(NAMES[1:], d.cmc_y, d.cmc_z, d.fan, strict=True):
        # positive fan = toward +y (thumb side) = rotation about -x
        bases[name] = T_of(rot_x(-phi) @ R_fing, (0.0, y, z))
    return bases


def _finger(h: Hand, d: SimpleNamespace, name: str, T_base: np.ndarray) -> list[Seg]:
    """One finger on 004's D-H: CMC abduction, then MP, PIP, DIP flexion; returns its segments."""
    a, hue = d.a, HUES[name]
    origins = [np.eye(4), Tx(a[0]) @ Rx_T(math.pi / 2), Tx(a[1]), Tx(a[2])]
    radii = [d.r_mc, d.r_ph, d.r_ph, d.r_d]
    segs = []
    for k in range(4):
        lo, hi = d.cmc if k == 0 else d.flex
        segs.append(
            Seg(
                f"{name}_{JOINTS[k]}",
                f"{name}_{SEGMENTS[k]}",
                origins[k],
                lo,
                hi,
                d.tau,
                d.vel,
                a[k],
                radii[k],
                d.ms[k],
                shade(hue, 0.1 + 0.25 * k),
                fingertip=k == 3,
                tip_rgba=shade(hue, 1.0),
            )
        )
    finger(h, name, "palm", T_base, segs, Tx(a[3]))
    for k, sg in enumerate(segs):
        rngp = f"{D}: CMC −20° to 20°" if k == 0 else f"{D}: {JOINTS[k].upper()} 0° to 90°"
        h.meta(sg.joint, "motor", rngp, d.tau, "assumed MG90S-class micro servo (see README)")
    return segs


def _sensor(h: Hand, sg: Seg, k: int) -> str:
    """The pressure-sensor frame of segment `k` (0 = metacarpal): on the grasping face — the metacarpal's
    +z (palm normal), a phalanx's +y (flexion side) — at mid-length (distal: 60 %); returns its name."""
    frac = 0.6 if k == 3 else 0.5
    if k == 0:
        xyz, rpy = (frac * sg.length, 0.0, sg.radius), (0.0, 0.0, 0.0)
    else:
        xyz, rpy = (frac * sg.length, sg.radius, 0.0), (-math.pi / 2, 0.0, 0.0)
    sn = f"{sg.link}_sensor"
    h.link(sn)
    h.fixed(sn + "_joint", sg.link, sn, T_of(rot_x(rpy[0]), xyz))
    h.add_sensor(sn, sg.link, xyz, rpy)
    return sn


def _bottle(h: Hand, d: SimpleNamespace, q_open: dict) -> None:
    """004's bottle across the palm in front of the fingers: a power grasp, weight tangent to the contacts."""
    r_mc, fric = d.r_mc, d.fric
    bd, bh = d.bottle
    b_gap = h.p(
        "bottle clearance in front of the metacarpals (open pose)",
        2.5,
        "mm",
        "chosen (issue 17) by a closed-loop sweep (README 'Closed-loop control'): the CFFCA's thumb meets the bottle "
        "on its medial pad and the fingers wrap it with medial and proximal phalanges; at 0.8 mm (before) the "
        "thumb's contact lay beside its pad; nearer, the bottle penetrates the fingers at the open pose",
    )
    z_b = h.p(
        "bottle axis height",
        130,
        "mm",
        "chosen with the clearance (was 120 mm, at the MP level): the proximal–medial level, above the open thumb",
    )
    x_b = r_mc + bd / 2 + b_gap
    h.add_preset(
        "bottle",
        "cylinder",
        [bd / 2, bh],
        d.bottle_m,
        (x_b, 0.0, z_b),
        rot_x(math.pi / 2),
        q_open,
        NAMES,
        "004's empty plastic bottle, power grasp: axis along y across the palm, 2.5 mm in front of the "
        "metacarpals at the proximal–medial level, above the open thumb; fingers 2–5 wrap it from above (MP, then "
        "PIP, then DIP), the thumb from below and in front, meeting it on its medial pad. Load case: 004's "
        "lifting condition Σ f·F_ij = G — the bottle stands upright, thumb up (gravity along −y, tangent to every "
        "contact), f = 0.2.",
        mu=fric,
        gravity=(0.0, -G, 0.0),
    )


def _pencil(h: Hand, d: SimpleNamespace, q_open: dict) -> None:
    """004's pencil in a thumb–index pinch, found once by a numerical search and rounded."""
    fric = d.fric
    pd, pl = d.pencil
    srch = (
        "found once by a numerical search over the thumb and index joints (fingertip-sphere centres "
        "2·8.5 + 6.5 mm apart, pads facing the pencil within 37°, posture close to a relaxed pinch), rounded"
    )
    pen_c = h.p(
        "pencil centre at the thumb–index pinch",
        [110.78, 38.6, 184.83],
        "mm",
        "computed (issue 17, `python -m tests.sim.pencil_pose`): where closing every thumb and index flexion joint "
        "at one rate (the closed loop's precision strategy) brings both distal phalanges 2r apart across the axis, "
        "so their contact normals are opposed (was [112.5, 38.6, 187.5] mm: 44° from opposed in the closed loop)",
    )
    pinch = h.p(
        "pinch pose: thumb CMC, MP, PIP, DIP; index CMC, MP, PIP, DIP",
        [-2.3, 30.4, 11.7, 11.2, 1.3, 29.2, 20.0, 13.5],
        "deg",
        srch + "; the test checks the contact",
    )
    back = h.p("pencil pre-grasp: MP opened from the pinch pose by", 12, "deg", "assumed")
    ahead = h.p(
        "pencil open pose: that pre-grasp closed along every flexion joint by",
        4.4233,
        "deg",
        "chosen (issue 17): the closed loop's pinch (above) lies 0.04 rad ahead, so the static closing meets the "
        "pencil within 5° of opposed too",
    )
    pen_q = dict(q_open)
    for fn, vals in (("thumb", pinch[:4]), ("index", pinch[4:])):
        for jn, v in zip(JOINTS, vals, strict=True):
            pen_q[f"{fn}_{jn}"] = v - (back if jn == "mp" else 0.0) + (ahead if jn != "cmc" else 0.0)
    h.add_preset(
        "pencil",
        "cylinder",
        [pd / 2, pl],
        d.pencil_m,
        pen_c,
        rot_x(math.pi / 2),
        pen_q,
        ["thumb", "index"],
        "004's pencil, thumb–index precision grasp: pencil axis along y where closing every thumb and index "
        "flexion joint at one rate brings both distal pads onto it with opposed normals "
        "(tests/sim/pencil_pose.py); the open pose is 0.04 rad short of that pinch, the other fingers stay straight. "
        "Load case: 004's Σ f·F = G with f = 0.2 — pencil upright, weight along −y, held by friction.",
        mu=fric,
        gravity=(0.0, -G, 0.0),
    )
