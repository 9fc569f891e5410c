"""A finished run as the REST answer's `result` (JSON-ready dict) and as CSV of the sampled series.

One way to write a run: `GET /api/v1/simulations/{id}` and `…/series.csv` (app.api.simulations) and the
workbench's Simulate tab downloads (app.workbench) both call these.
"""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np

from app.core.hand import HandModel
from app.core.plan_json import num, rows
from app.sim.result import SimResult
from app.sim.settings import SimSettings


def result_json(hand: HandModel, r: SimResult) -> dict[str, Any]:
    assert r.series is not None and r.events is not None and r.summary is not None
    s, e, m = r.series, r.events, r.summary
    finger_of = dict(zip(s.links, s.fingers, strict=True))
    c = s.contacts
    last = c.sample == (len(s.t) - 1)
    static = None
    if r.static_plan is not None:
        sp = r.static_plan
        static = {
            "status": sp.status,
            "reason": sp.reason,
            "forces_per_link": sp.forces_per_link,
            "simulated_per_link": sp.simulated_per_link,
            "max_payload": num(sp.max_payload) if sp.max_payload is not None else None,
            "caveat": sp.caveat,
        }
    limits = hand.torque_limits
    return {
        "drive": r.drive,
        "controller": r.controller,
        "target_force": r.target_force,
        "warnings": list(r.warnings),
        "duration": r.duration,
        "steps": r.steps,
        "wall_time": r.wall_time,
        "events": {
            "first_touch": [{"link": f.link, "finger": f.finger, "t": f.t} for f in e.first_touch],
            "slip_t": e.slip_t,
            "drop_t": e.drop_t,
            "phases": [{"phase": p.phase, "t": p.t} for p in e.phases],
        },
        "summary": {
            "held": m.held,
            "object_displacement": m.object_displacement,
            "slip": m.slip,
            "slip_from": m.slip_from,
            "max_penetration": m.max_penetration,
            "peak_penetration": m.peak_penetration,
            "forces_per_link": m.forces_per_link,
            "coupling_residual": m.coupling_residual,
        },
        "static_plan": static,
        "contacts": [
            {
                "link": s.links[k],
                "finger": finger_of[s.links[k]],
                "position": c.position[i].tolist(),
                "normal": c.normal[i].tolist(),
                "normal_force": float(c.normal_force[i]),
                "tangential_force": float(c.tangential_force[i]),
                "penetration": float(c.penetration[i]),
            }
            for i, k in zip(np.nonzero(last)[0], c.link[last], strict=True)
        ],
        "series": {
            "t": s.t.tolist(),
            "joint_names": list(hand.actuated_names),
            "q": rows(s.q),
            "tau": rows(s.tau),
            "torque_limits": [x if np.isfinite(x) else SimSettings().default_torque_limit for x in limits.tolist()],
            "object_position": rows(s.object_position),
            "object_quaternion": rows(s.object_wxyz),
            "links": list(s.links),
            "link_normal_force": rows(s.link_normal_force),
            "sensor_sites": list(s.sensor_sites),
            "sensors": rows(s.sensors),
            "sensor_force": rows(s.sensor_force),
        },
    }


def series_csv(hand: HandModel, r: SimResult) -> str:
    """One row per sample: t (s), q:<joint> (rad), tau:<joint> (N·m), object position (m) and quaternion (w, x, y, z),
    fn:<link> (N), pad:<site> (N, readings)."""
    assert r.series is not None
    s = r.series
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    names = hand.actuated_names
    writer.writerow(
        ["t"]
        + [f"q:{n}" for n in names]
        + [f"tau:{n}" for n in names]
        + ["object_x", "object_y", "object_z", "object_qw", "object_qx", "object_qy", "object_qz"]
        + [f"fn:{link}" for link in s.links]
        + [f"pad:{site}" for site in s.sensor_sites]
    )
    table = np.column_stack([s.t, s.q, s.tau, s.object_position, s.object_wxyz, s.link_normal_force, s.sensors])
    writer.writerows([f"{x:.9g}" for x in row] for row in table)
    return out.getvalue()
