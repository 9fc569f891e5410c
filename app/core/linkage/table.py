"""A linkage finger from a TOML-style table (what a `hand.toml` will carry), checked with clear errors.

    phalanges = [0.045, 0.030, 0.024]          # l1, l2, l3, m
    ternary = 1.18983326                       # δ, rad
    distal_offset = 5.32713721                 # ψ3, rad
    lower = [1.2217, 0.0, 0.0]                 # joint stops, rad (optional; default 70°, 0, 0)
    upper = [2.0944, 1.5708, 1.5708]           # rad (optional; default 120°, 90°, 90°)
    springs = [{stiffness = 0.025}, {stiffness = 0.0175, preload = 0.0}, {stiffness = 0.03}]  # N·m/rad, N·m
    [linkage1]                                 # o1o2p2p1; its ground is l1
    crank = 0.03292                            # a1, m
    coupler = 0.04057                          # b1, m
    rocker = 0.01782                           # c1, m
    branch = 1                                 # optional, +1 or -1
    [linkage2]                                 # o2o3p4p3; its ground is l2 (a2, b2, c2)

Every problem is an InvalidInputError naming the key (`field`) and the valid choices; the finger must close
its loops at its lower stops (else UnassemblableError).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from app.core.errors import InvalidInputError
from app.core.linkage.finger import JointSpring, LinkageFinger, checked
from app.core.linkage.fourbar import FourBar

KEYS = ("phalanges", "ternary", "distal_offset", "lower", "upper", "springs", "linkage1", "linkage2")
BAR_KEYS = ("crank", "coupler", "rocker", "branch")
SPRING_KEYS = ("stiffness", "preload")


def _unknown(table: Mapping[str, Any], valid: tuple[str, ...], where: str) -> None:
    extra = sorted(set(table) - set(valid))
    if extra:
        raise InvalidInputError(
            f"{where}: unknown key(s) {', '.join(extra)}; valid: {', '.join(valid)}", field=f"{where}.{extra[0]}"
        )


def _number(value: Any, field: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InvalidInputError(f"{field} must be a finite number, got {value!r}", field=field)
    if positive and value <= 0:
        raise InvalidInputError(f"{field} must be > 0, got {value!r}", field=field)
    return float(value)


def _triple(value: Any, field: str, *, positive: bool = False) -> tuple[float, float, float]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise InvalidInputError(f"{field} must be a list of 3 numbers, got {value!r}", field=field)
    a, b, c = (_number(v, f"{field}[{i}]", positive=positive) for i, v in enumerate(value))
    return a, b, c


def _bar(table: Any, ground: float, where: str) -> FourBar:
    if not isinstance(table, Mapping):
        raise InvalidInputError(f"{where} must be a table with {', '.join(BAR_KEYS[:3])}", field=where)
    _unknown(table, BAR_KEYS, where)
    missing = [k for k in BAR_KEYS[:3] if k not in table]
    if missing:
        raise InvalidInputError(f"{where}: missing {', '.join(missing)} (m)", field=f"{where}.{missing[0]}")
    branch = table.get("branch", 1)
    if branch not in (1, -1) or isinstance(branch, bool):
        raise InvalidInputError(f"{where}.branch {branch!r} unknown; valid: 1, -1", field=f"{where}.branch")
    crank, coupler, rocker = (_number(table[k], f"{where}.{k}", positive=True) for k in BAR_KEYS[:3])
    return FourBar(ground, crank, coupler, rocker, branch=int(branch))


def finger_from_table(table: Mapping[str, Any], where: str = "linkage") -> LinkageFinger:
    """The LinkageFinger a table describes (SI units, angles in rad), checked; see the module docstring."""
    _unknown(table, KEYS, where)
    for key in ("phalanges", "ternary", "distal_offset", "linkage1", "linkage2"):
        if key not in table:
            raise InvalidInputError(f"{where}: missing {key}", field=f"{where}.{key}")
    phalanges = _triple(table["phalanges"], f"{where}.phalanges", positive=True)
    defaults = LinkageFinger(phalanges, FourBar(1, 1, 1, 1), FourBar(1, 1, 1, 1), 0.0, 0.0)
    lower = _triple(table["lower"], f"{where}.lower") if "lower" in table else defaults.lower
    upper = _triple(table["upper"], f"{where}.upper") if "upper" in table else defaults.upper
    if any(lo >= hi for lo, hi in zip(lower, upper, strict=True)):
        raise InvalidInputError(
            f"{where}: every lower stop must be below its upper stop, got {lower} / {upper}", field=f"{where}.lower"
        )
    springs = defaults.springs
    if "springs" in table:
        raw = table["springs"]
        if not isinstance(raw, list | tuple) or len(raw) != 3 or not all(isinstance(s, Mapping) for s in raw):
            raise InvalidInputError(
                f"{where}.springs must be 3 tables (θ1, θ2, θ3) of {', '.join(SPRING_KEYS)}", field=f"{where}.springs"
            )
        for i, s in enumerate(raw):
            _unknown(s, SPRING_KEYS, f"{where}.springs[{i}]")
        springs = tuple(  # type: ignore[assignment]
            JointSpring(
                _number(s.get("stiffness", 0.0), f"{where}.springs[{i}].stiffness"),
                _number(s.get("preload", 0.0), f"{where}.springs[{i}].preload"),
            )
            for i, s in enumerate(raw)
        )
    finger = LinkageFinger(
        phalanges=phalanges,
        linkage1=_bar(table["linkage1"], phalanges[0], f"{where}.linkage1"),
        linkage2=_bar(table["linkage2"], phalanges[1], f"{where}.linkage2"),
        ternary=_number(table["ternary"], f"{where}.ternary"),
        distal_offset=_number(table["distal_offset"], f"{where}.distal_offset"),
        lower=lower,
        upper=upper,
        springs=springs,
    )
    checked(finger, lower)  # the loops must close at the open finger
    return finger
