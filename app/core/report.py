"""A plain-text summary of a HandModel: what `handbench check` prints."""

from __future__ import annotations

import math

import numpy as np

from app.core.hand import HandModel


def _limit(value: float | None) -> str:
    return "unknown" if value is None else f"{value:.4g} N·m"


def closing_lines(hand: HandModel) -> list[str]:
    """The closing direction of each actuated joint and the evidence that decided it (app.core.closing)."""
    from app.core.closing import closing_directions

    lines = ["", "closing directions (+1: toward the upper limit, -1: toward the lower, 0: held while closing):"]
    for d in closing_directions(hand):
        clues = []
        if d.geometry is not None:
            clues.append(f"tip toward grasp centre {d.geometry:+.2f}")
        if d.range_asymmetry is not None and d.direction:
            clues.append(f"range asymmetry {d.range_asymmetry:+.2f}")
        detail = f"  ({'; '.join(clues)})" if clues and d.direction else ""
        sign = {1: "+1", -1: "-1"}.get(d.direction, "0")
        lines.append(f"  {d.joint:24s} {sign:>2s}  {d.evidence}{detail}")
    return lines


def _mm(value: object) -> float:
    """m -> mm of a one-design length (a hand's four-bar lengths are floats)."""
    return 1e3 * float(np.asarray(value, dtype=float))


def transmission_lines(hand: HandModel) -> list[str]:
    """The transmission (app.core.hand.transmission): its motors, what each drives, the passive joints' springs
    and stops, and each linkage finger's four-bars."""
    t = hand.transmission
    if t.kind == "linear":
        words = "θ = q: each coordinate its own motor; couplings as listed above"
        return ["", f"transmission: linear ({t.n_motors} motors, {words})"]
    lines = [
        "",
        f"transmission: {t.kind} ({t.n_motors} motors, {len(t.passive)} passive joints)",
        f"  {'motor':22s} {'torque limit':>14s}  drives",
    ]
    for name, limit, driver in zip(t.motors, hand.motor_limits, t.drivers, strict=True):
        drive = next((d for d in t.linkages if d.motor == name), None)
        what = t.coordinates[driver] if drive is None else f"{', '.join(drive.joints)} ({drive.mode} mode)"
        lines.append(f"  {name:22s} {_limit(None if math.isnan(limit) else float(limit)):>14s}  {what}")
    for d in t.linkages:
        f = d.finger
        bars = ", ".join(
            f"{label} crank/coupler/rocker {_mm(b.crank):.2f}/{_mm(b.coupler):.2f}/{_mm(b.rocker):.2f} mm on "
            f"{_mm(b.ground):.1f} mm (branch {b.branch:+d})"
            for label, b in (("linkage1", f.linkage1), ("linkage2", f.linkage2))
        )
        delta, psi3 = (math.degrees(_mm(x) * 1e-3) for x in (f.ternary, f.distal_offset))
        lines.append(f"  {d.motor}: {bars}; δ = {delta:.3f}°, ψ3 = {psi3:.3f}°")
        for k, joint in enumerate(d.joints):
            s = f.springs[k]
            kind = "passive" if k else "driven"
            lines.append(
                f"    {joint:22s} {kind:8s} spring {s.stiffness:.4g} N·m/rad, preload {s.preload:.4g} N·m; "
                f"stops [{math.degrees(f.lower[k]):.1f}, {math.degrees(f.upper[k]):.1f}]°"
            )
    return lines


def describe(hand: HandModel) -> str:
    """The whole check report: its header lines, then `check_lines`."""
    return "\n".join([*header_lines(hand.id, hand.title, hand.source), *check_lines(hand)])


def header_lines(hand_id: str, title: str, source: str) -> list[str]:
    """The report's first lines (an upload's id and source are the store's: it writes them)."""
    return [f"hand: {hand_id} — {title}", f"source: {source}"]


def toml_line(path: str | None, *, where: str = "beside the URDF") -> str:
    """Which hand.toml described the hand, if any (without one the fingers and limits are inferred)."""
    return f"hand.toml: {path if path else f'none {where} (fingers and limits inferred)'}"


def check_lines(hand: HandModel) -> list[str]:
    """Joints (kind, range, torque limit, coupling), fingers, thumb, collision shapes, sensor sites, closing
    directions, problems and implausible values: what `handbench check` prints after its header."""
    lines = [
        f"joints: {hand.n_joints} movable, {hand.n_act} actuated, {sum(not j.actuated for j in hand.joints)} coupled",
        "",
        f"{'joint':24s} {'kind':10s} {'range (deg)':>20s}  {'torque limit':>14s}  coupling",
    ]
    for j in hand.joints:
        rng = f"[{math.degrees(j.lower):7.1f}, {math.degrees(j.upper):7.1f}]"
        kind = "coupled" if not j.actuated else ("passive" if j.drive == "passive" else "actuated")
        coupling = "" if j.actuated else f"= {j.multiplier:g} * {j.source} + {j.offset:g}"
        lines.append(f"{j.name:24s} {kind:10s} {rng:>20s}  {_limit(j.effort_limit):>14s}  {coupling}")
    lines += ["", f"fingers: {len(hand.fingers)}"]
    for f in hand.fingers:
        shapes = sum(c.finger == f.name for c in hand.collisions)
        lines.append(f"  {f.name}: joints {', '.join(f.joints)}; tip '{f.tip_link}'; {shapes} collision shape(s)")
    lines.append(_thumb_line(hand))
    lines.append(f"collision shapes: {len(hand.collisions)} ({', '.join(sorted({c.kind for c in hand.collisions}))})")
    if hand.sensors:
        lines.append(f"sensor sites: {len(hand.sensors)}")
    lines += transmission_lines(hand)
    lines += closing_lines(hand)
    lines += ["", f"problems found: {len(hand.problems)}"]
    lines += [f"  - {p}" for p in hand.problems]
    lines += _flag_lines(hand)
    return lines


def _thumb_line(hand: HandModel) -> str:
    return f"thumb: {hand.thumb}" if hand.thumb else "thumb: none found"


def _flag_lines(hand: HandModel) -> list[str]:
    """The implausible values of the file (app.core.plausibility), one line each: kind, then the message."""
    lines = ["", f"implausible values flagged: {len(hand.flags)}"]
    return lines + [f"  - [{f.kind}] {f.message}" for f in hand.flags]
