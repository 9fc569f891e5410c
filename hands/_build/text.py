"""Deterministic number and TOML formatting shared by the URDF, hand.toml and README writers."""

from __future__ import annotations

import json
import math
import re

import numpy as np

from .maths import DEG

HALF_DEG = DEG / 2  # rad
_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def fmt(v: float) -> str:
    """Fixed float formatting for the files.

    Angles that are whole multiples of half a degree (joint limits, the D-H twists, axis-aligned
    frames) are written exactly (shortest round-trip repr), so a limit of 90° is π/2 to the last bit;
    every other number gets 12 significant digits, which keeps the files identical across platforms
    whose libm differ in the last bit. No negative zero.
    """
    v = float(v)
    if abs(v) < 5e-13:
        return "0"
    k = round(v / HALF_DEG)
    if k != 0 and abs(v - k * HALF_DEG) < 1e-9 and abs(v) <= 2 * math.pi + 1e-9:
        return repr(k * HALF_DEG)
    return f"{v:.12g}"


def fmt_all(vals) -> str:
    """Space-separated `fmt` of several numbers (a URDF vector attribute)."""
    return " ".join(fmt(v) for v in vals)


def toml_key(k: str) -> str:
    """A TOML key: bare when it can be, else quoted."""
    return k if _BARE.match(k) else json.dumps(k, ensure_ascii=False)


def toml_value(v) -> str:
    """A value as TOML (bool, int, float, str, list / tuple, or an inline table from a dict)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        s = fmt(v)
        return s if any(c in s for c in ".en") else s + ".0"
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def toml_pairs(items) -> list[str]:
    """`key = value` lines of (key, value) pairs."""
    return [f"{toml_key(k)} = {toml_value(v)}" for k, v in items]


def toml_table(name: str, d: dict) -> list[str]:
    """A `[name]` table (preceded by a blank line) with its plain keys, then its sub-tables, recursively."""
    plain = {k: v for k, v in d.items() if not isinstance(v, dict)}
    subs = {k: v for k, v in d.items() if isinstance(v, dict)}
    lines = ["", f"[{name}]"] + toml_pairs(plain.items())
    for k, v in subs.items():
        lines += toml_table(f"{name}.{toml_key(k)}", v)
    return lines
