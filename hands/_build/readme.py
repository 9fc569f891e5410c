"""The README.md of a hand: summary, notes, fingers, joints, actuators, every parameter's provenance,
and the grasp presets — all from the builder's records, so the prose cannot drift from the files."""

from __future__ import annotations

from typing import TYPE_CHECKING

from .maths import DEG

if TYPE_CHECKING:
    from .hand import Hand


def _header(h: Hand) -> list[str]:
    return [
        f"# `{h.id}` — {h.title}",
        "",
        h.summary,
        "",
        f"Source document: `{h.source}` (in /work/shared/seeds/). Files: `{h.id}.urdf`, "
        "`hand.toml`, this README — all three written by `hands/generate.py`; edit the generator, "
        "not these files, and re-run `python hands/generate.py`.",
        "",
    ]


def _fingers(h: Hand) -> list[str]:
    md = [
        "",
        "## Fingers",
        "",
        "| finger | joints (base → tip) | moving links (base → tip) | base frame | tip frame |",
        "|---|---|---|---|---|",
    ]
    for f in h.fingers:
        md.append(f"| {f.name} | {', '.join(f.joints)} | {', '.join(f.links)} | `{f.name}_base` | `{f.tip_link}` |")
    return md


def _joints(h: Hand) -> list[str]:
    md = [
        "",
        "## Joints",
        "",
        "Order = the URDF order (the hand's actuated-joint order skips the mimic joints).",
        "",
        "| joint | drive | range (deg) | range (rad) | torque limit (N·m) | coupling |",
        "|---|---|---|---|---|---|",
    ]
    mov = h.movable()
    for j in mov:
        m = h.joint_specs[j.name]
        tl = f"{m.torque_limit:g}" if m.torque_limit is not None else f"— (URDF effort {j.effort:g})"
        cp = f"= {j.mimic[1]:g}·{j.mimic[0]} + {j.mimic[2]:g}" if j.mimic else ""
        md.append(
            f"| `{j.name}` | {m.drive} | {j.lower / DEG:.4g} … {j.upper / DEG:.4g} | "
            f"{j.lower:.4f} … {j.upper:.4f} | {tl} | {cp} |"
        )
    md += ["", "Range and torque provenance per joint:", ""]
    for j in mov:
        m = h.joint_specs[j.name]
        tp = m.torque_provenance or ""
        md.append(f"- `{j.name}`: range — {m.range_provenance}" + (f"; torque — {tp}" if tp else ""))
    md += ["", "## Actuators", ""]
    md += [f"- `{a.name}` drives {', '.join('`' + x + '`' for x in a.joints)}" for a in h.actuators]
    return md


def _params(h: Hand) -> list[str]:
    md = [
        "",
        "## Parameters and their provenance",
        "",
        "Every number the generator uses, as the document (or the assumption) writes it, and in SI.",
        "",
        "| parameter | as written | SI | provenance |",
        "|---|---|---|---|",
    ]
    for pa in h.params:
        if isinstance(pa.value, list):
            si = "[" + ", ".join(f"{v:.6g}" for v in pa.value) + f"] {pa.si_unit}"
        else:
            si = f"{pa.value:.6g} {pa.si_unit}"
        md.append(f"| {pa.name} | {pa.as_written} | {si} | {pa.provenance} |")
    return md


def _presets(h: Hand) -> list[str]:
    if not h.presets:
        return []
    md = ["", "## Grasp presets", ""]
    for pr in h.presets:
        md.append(
            f"- `{pr.name}`: {pr.object} size {list(pr.size)} m, mass {pr.mass:.4g} kg, centre "
            f"{[round(v, 4) for v in pr.xyz]} m, fingers that close onto it: {', '.join(pr.fingers)}. "
            f"{pr.note}"
        )
    return md


def readme_text(h: Hand) -> str:
    """The README.md file's text."""
    md = _header(h) + h.notes + _fingers(h) + _joints(h) + _params(h) + _presets(h)
    return "\n".join(md) + "\n"
