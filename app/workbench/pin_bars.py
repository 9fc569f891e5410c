"""The Forces tab's pin check: per revolute joint, its pin's utilisation max(√3 τ, σ_b) / [σ] as a bar.

The numbers are `app.core.joint_loads.plan_joint_loads` for the plan the scene shows (the REST `joint_loads`
block is the same function): document 001's strength check with a pin formula, not its FEA. Each row carries
its exact values as attributes (`data-hb-utilisation`, `data-hb-shear`, `data-hb-bearing`, Pa) and a tooltip in
MPa; a click highlights the joint like the torque bars' rows (`data-hb-joint`).
"""

from __future__ import annotations

import html
import math

from app.core.joint_loads import PlanJointLoads
from app.workbench.panel_forces import bar_color

_HEAD = (
    '<div class="hb-pins" style="font-size:0.8em">'
    '<div style="opacity:0.7">{}</div>'
    '<div style="max-height:160px;overflow-y:auto;padding-right:4px">'
)
_ROW = (
    '<div data-hb-joint="{name}" data-hb-utilisation="{u!r}" data-hb-shear="{shear!r}" data-hb-bearing="{bearing!r}"'
    ' title="{tip}" style="display:flex;align-items:center;gap:4px;margin:1px 0;cursor:pointer">'
    '<span style="width:38%;overflow:hidden;text-overflow:ellipsis;white-space:nowrap">{name}</span>'
    '<span style="flex:1;height:9px;background:#e8eaed;position:relative;border-radius:2px">'
    '<span style="position:absolute;left:0;top:0;bottom:0;width:{width:.1f}%;background:{color};border-radius:2px">'
    "</span>"
    '<span style="position:absolute;left:66.7%;top:-2px;bottom:-2px;border-left:1px dashed #e02d2d"></span></span>'
    '<span style="width:22%;text-align:right;font-variant-numeric:tabular-nums">{text}</span></div>'
)


def pin_bars_html(loads: PlanJointLoads | None, message: str = "") -> str:
    """The pin rows of `loads` (revolute joints with a pin), or `message` alone (no plan, a bad pin size)."""
    if loads is None or loads.pin is None:
        return f'<div class="hb-pins" style="font-size:0.8em">{html.escape(message)}</div>' if message else ""
    pin = loads.pin
    head = (
        f"pins: max(√3 τ, σ_b) / [σ], [σ] = {pin.material.allowable / 1e6:.1f} MPa ({pin.material.name}), "
        f"d {pin.diameter * 1e3:g} mm, L {pin.length * 1e3:g} mm, "
        f"{'double' if pin.shear_planes == 2 else 'single'} shear (dashed: 100 %)"
    )
    rows = [_HEAD.format(html.escape(head))]
    for note in loads.warnings:
        rows.append(f'<div style="color:#b06000">{html.escape(note)}</div>')
    for x in loads.loads:
        if x.pin is None:
            continue
        u = float(x.pin.utilisation)
        percent = u * 100.0
        text = f"{percent:.3g} %" if percent < 100 else f"{round(percent)} %"
        tip = (
            f"{x.joint}: shear τ {x.pin.shear / 1e6:.3g} MPa (√3 τ {x.pin.shear_equivalent / 1e6:.3g}), bearing "
            f"σ_b {x.pin.bearing / 1e6:.3g} MPa, radial {x.radial_force:.3g} N, bending {x.bending_moment * 1e3:.3g} "
            "N·mm"
        )
        rows.append(
            _ROW.format(
                name=html.escape(x.joint, quote=True),
                u=u,
                shear=float(x.pin.shear),
                bearing=float(x.pin.bearing),
                tip=html.escape(tip, quote=True),
                width=min(percent, 150.0) / 1.5 if math.isfinite(percent) else 0.0,
                color=bar_color(u),
                text=text,
            )
        )
    rows.append("</div></div>")
    return "".join(rows)
