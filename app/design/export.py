"""A design run as JSON (nested, SI, with names) and CSV (one row per design: front, nearest, document)."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from app.core.linkage.document003 import ANGLES, VARIABLES
from app.design.evaluation import CONSTRAINTS, OBJECTIVES
from app.design.nsga import DesignPoint, DesignResult


def point_json(p: DesignPoint) -> dict[str, Any]:
    """One design: variables (m; δ, ψ3 in rad), objectives, constraints (g ≤ 0 satisfied), forces (N), μ (rad)."""
    return {
        "variables": dict(zip(VARIABLES + ANGLES, map(float, p.variables), strict=False)),
        "objectives": dict(zip(OBJECTIVES, map(float, p.objectives), strict=True)),
        "constraints": dict(zip(CONSTRAINTS, map(float, p.constraints), strict=True)),
        "feasible": p.feasible,
        "violation": p.violation,
        "forces_N": [float(f) for f in p.forces],
        "transmission_rad": {
            "mu1": [float(v) for v in p.transmission[0]],
            "mu2": [float(v) for v in p.transmission[1]],
        },
    }


def result_json(r: DesignResult) -> dict[str, Any]:
    """The whole run: settings, whether any design was feasible, the front, the nearest designs, 003's design."""
    s = r.settings
    return {
        "settings": {
            "population": s.population,
            "generations": s.generations,
            "crossover": s.crossover,
            "mutation": s.mutation,
            "seed": s.seed,
        },
        "objectives_minimised": list(r.case.objectives),
        "transmission_bounds_rad": [float(v) for v in r.case.transmission],
        "bounds": {name: [float(lo), float(hi)] for name, lo, hi in zip(r.case.names(), *r.case.bounds(), strict=True)},
        "evaluations": r.evaluations,
        "feasible": r.feasible,
        "pareto": [point_json(p) for p in r.pareto],
        "nearest": [point_json(p) for p in r.nearest],
        "document": point_json(r.document),
    }


def result_csv(r: DesignResult) -> str:
    """CSV: set (pareto / nearest / document), the six variables (m), objectives, constraints, forces (N)."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(["set", *r.case.names(), *OBJECTIVES, *CONSTRAINTS, "violation", "f1_N", "f2_N", "f3_N"])
    rows = [("pareto", p) for p in r.pareto] + [("nearest", p) for p in r.nearest] + [("document", r.document)]
    for name, p in rows:
        values = np.concatenate([p.variables, p.objectives, p.constraints, [p.violation], p.forces])
        w.writerow([name, *(repr(float(v)) for v in values)])
    return out.getvalue()
