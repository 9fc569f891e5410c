"""A linkage hand rebuilt with another four-bar design (document 003's dimensional synthesis, issue 16).

A design is 003's six lengths a1, b1, c1, a2, b2, c2 (m; `app.core.linkage.document003.VARIABLES`, the names
`app.design` gives every Pareto point), optionally with the two angles 003 leaves undefined, δ (`delta`) and ψ3
(`psi3`), rad. `redesigned` writes them into every `[[linkages]]` entry of the hand's hand.toml table (crank,
coupler, rocker of linkage1 and linkage2, as `hands/linkage3/build.py` writes them; ternary and distal_offset)
and into its `[extra.four_bar_003]`, and builds the transmission again from that table with the code that
reads it on load (`linkages.linkage_drives`, its checks included).

The URDF stays as it is: 003's design varies the four-bars only, whose links are not URDF links (hand.toml
carries them), and the phalanges l1, l2, l3 (the URDF's links) are fixed by 003 at 45 / 30 / 24 mm. So the
rebuilt hand shares its Pinocchio model, collisions and drawing with the hand it comes from; it has its own
id, transmission and metadata, and every consumer (closing, grasp forces, contacts, drawing) takes it like any
other HandModel.

A design whose loops cannot close somewhere on the finger's θ2 × θ3 range raises UnassemblableError naming the
linkage, the finger and the configuration; one at a dead point there SingularConfigurationError.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from app.core.errors import InvalidInputError, SingularConfigurationError, UnassemblableError
from app.core.hand.linkages import linkage_drives
from app.core.hand.model import HandModel
from app.core.hand.transmission import Transmission
from app.core.linkage.document003 import ANGLES, VARIABLES
from app.core.linkage.finger import SINGULAR_RATIO, LinkageFinger, closure
from app.core.linkage.fourbar import FourBar
from app.core.linkage.statics import range_grid

# design variable -> (key of the [[linkages]] entry, key inside it, or None for a top-level number)
PLACES: dict[str, tuple[str, str | None]] = {
    "a1": ("linkage1", "crank"),
    "b1": ("linkage1", "coupler"),
    "c1": ("linkage1", "rocker"),
    "a2": ("linkage2", "crank"),
    "b2": ("linkage2", "coupler"),
    "c2": ("linkage2", "rocker"),
    "delta": ("ternary", None),
    "psi3": ("distal_offset", None),
}
RANGE_SAMPLES = 19  # per joint over θ2 × θ3: where a design's loops must close (the design's grid is 10)


def design_of(hand: HandModel) -> dict[str, float]:
    """The design of a linkage hand's first `[[linkages]]` entry: a1 … c2 (m), delta, psi3 (rad)."""
    table = _linkage_tables(hand)[0]
    return {name: float(table[k] if sub is None else table[k][sub]) for name, (k, sub) in PLACES.items()}


def redesigned(hand: HandModel, design: Mapping[str, float], hand_id: str | None = None) -> HandModel:
    """`hand` with every linkage finger built to `design` ({a1 … c2: m, optionally delta, psi3: rad}); its id
    `hand_id` (default `<id>-design`). InvalidInputError for a hand without linkages or a bad design,
    UnassemblableError / SingularConfigurationError where the design cannot drive the finger over its range."""
    values = _checked(design)
    tables = _linkage_tables(hand)
    meta = copy.deepcopy(hand.metadata)
    for table in meta["linkages"]:
        for name, value in values.items():
            key, sub = PLACES[name]
            if sub is None:
                table[key] = value
            else:
                table[key] = {**table[key], sub: value}
    four_bar = meta.get("extra", {}).get("four_bar_003")
    if isinstance(four_bar, dict):
        four_bar.update({k: v for k, v in values.items() if k in VARIABLES})
    for drive, table in zip(hand.transmission.linkages, meta["linkages"], strict=True):
        _check_range(_finger(drive.finger, table), drive.motor)
    assert hand.doc is not None and len(tables) == len(hand.transmission.linkages)
    drives = linkage_drives(hand.doc, meta, hand.actuated_names)
    lengths = ", ".join(f"{values[k] * 1e3:.2f}" for k in VARIABLES)
    new_id = hand_id or f"{hand.id}-design"
    meta["id"], meta["design_of"] = new_id, meta.get("design_of", hand.id)
    return dataclasses.replace(
        hand,
        id=new_id,
        title=f"{meta['design_of']} rebuilt with a1…c2 = {lengths} mm",
        metadata=meta,
        transmission=Transmission(hand.actuated_names, hand.S, hand.offset, drives),
    )


def _linkage_tables(hand: HandModel) -> list[dict[str, Any]]:
    tables = hand.metadata.get("linkages") or []
    if not hand.transmission.linkages or not tables:
        raise InvalidInputError(
            f"hand '{hand.id}' has no [[linkages]] in its hand.toml: only a linkage hand can take a four-bar design",
            field="hand_id",
        )
    return list(tables)


def _checked(design: Mapping[str, float]) -> dict[str, float]:
    valid = VARIABLES + ANGLES
    unknown = [k for k in design if k not in valid]
    if unknown:
        raise InvalidInputError(
            f"design variable(s) {', '.join(map(repr, unknown))} unknown; valid: {', '.join(valid)}",
            field=f"design.{unknown[0]}",
        )
    missing = [k for k in VARIABLES if k not in design]
    if missing:
        raise InvalidInputError(
            f"a design needs all of {', '.join(VARIABLES)} (m); missing: {', '.join(missing)}",
            field=f"design.{missing[0]}",
        )
    out: dict[str, float] = {}
    for name, value in design.items():
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise InvalidInputError(f"design.{name} must be a finite number, got {value!r}", field=f"design.{name}")
        if name in VARIABLES and not value > 0:
            raise InvalidInputError(f"design.{name} must be a length > 0 m, got {value!r}", field=f"design.{name}")
        out[name] = float(value)
    return out


def _finger(finger: LinkageFinger, table: Mapping[str, Any]) -> LinkageFinger:
    """`finger` with the four-bars, δ and ψ3 of a (rewritten) `[[linkages]]` table."""
    l1, l2 = finger.phalanges[:2]
    bars = [
        FourBar(ground, t["crank"], t["coupler"], t["rocker"], int(t.get("branch", 1)))
        for ground, t in ((l1, table["linkage1"]), (l2, table["linkage2"]))
    ]
    return dataclasses.replace(
        finger,
        linkage1=bars[0],
        linkage2=bars[1],
        ternary=float(table["ternary"]),
        distal_offset=float(table["distal_offset"]),
    )


def _check_range(finger: LinkageFinger, motor: str) -> None:
    """UnassemblableError where a loop does not close on the θ2 × θ3 range; SingularConfigurationError at a
    dead point there."""
    grid = range_grid(finger, RANGE_SAMPLES).reshape(-1, 3)
    state = closure(finger, grid)
    bad = ~np.all(state.margins <= 0.0, axis=-1)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        which = "linkage 1 (o1o2p2p1)" if not state.margins[i, 0] <= 0 else "linkage 2 (o2o3p4p3)"
        th = np.degrees(grid[i, 1:])
        raise UnassemblableError(
            f"this design cannot be assembled: {which} of the finger driven by {motor} does not close at "
            f"θ2 = {th[0]:.1f}°, θ3 = {th[1]:.1f}° ({int(bad.sum())} of {len(grid)} configurations of its range "
            "fail): a link is too short or too long",
            field="design",
        )
    ratios = np.abs(state.ratios)
    if np.any(~np.isfinite(ratios)) or np.any(ratios > SINGULAR_RATIO):
        i = int(np.flatnonzero(np.any(~(ratios <= SINGULAR_RATIO), axis=-1))[0])
        th = np.degrees(grid[i, 1:])
        raise SingularConfigurationError(
            f"this design has a dead point: the finger driven by {motor} cannot be driven at θ2 = {th[0]:.1f}°, "
            f"θ3 = {th[1]:.1f}°",
            field="design",
        )
