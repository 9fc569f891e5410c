"""One row per found grasp, as plain data (the same dict for Parquet and JSON Lines), and the Parquet schema.

Columns (SI units, world frame: the object at the origin):
- `job` (`hand/object/seed`), `hand`, `object`, `seed`, `rank` (1 = best under the metric);
- `metric`: the grasp's value under the batch's metric (`search.metric` in the settings);
- `T_world_hand`: the hand base pose, 16 floats, row-major 4 × 4;
- `q`: the closed configuration by actuated joint name (rad, m for prismatic joints);
- `fingers`, `preshape`, `candidate` (its index in the sampler's order), `refined` (refinement steps kept);
- `contacts`, `force_closure`, `epsilon` (Ferrari-Canny ε), `payload` (N, the largest weight along the stated
  gravity within friction and torque limits; inf: unlimited), `torque_margin` (1 − the largest |τ| / τ_max),
  `total_normal_force` (N);
- `plan`: the grasp's plan as JSON text, the body `POST /api/v1/grasp-plans` answers (`app.core.plan_json`)
  without its timings (so that the same seed writes the same bytes);
- `physics`: the grasp's verdict in MuJoCo when the spec's `physics_check` reaches its rank (`app.sim.hold_test`,
  servos preloaded with the plan's torques × the grip factor, 1 s after the holder lets go): held | slipped |
  dropped | failed, else null; `physics_slip`: m, the object's largest motion relative to the palm (null).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

import pyarrow as pa

from app.batch.spec import Job
from app.core.hand import HandModel
from app.core.plan_json import plan_answer
from app.sim.hold import HoldResult
from app.synthesis import FoundGrasp, SearchResult, metric_value

SCHEMA = pa.schema(
    [
        ("job", pa.string()),
        ("hand", pa.string()),
        ("object", pa.string()),
        ("seed", pa.int64()),
        ("rank", pa.int32()),
        ("metric", pa.float64()),
        ("T_world_hand", pa.list_(pa.float64(), 16)),
        ("q", pa.map_(pa.string(), pa.float64())),
        ("fingers", pa.list_(pa.string())),
        ("preshape", pa.string()),
        ("candidate", pa.int32()),
        ("refined", pa.int32()),
        ("contacts", pa.int32()),
        ("force_closure", pa.bool_()),
        ("epsilon", pa.float64()),
        ("payload", pa.float64()),
        ("torque_margin", pa.float64()),
        ("total_normal_force", pa.float64()),
        ("plan", pa.string()),
        ("physics", pa.string()),
        ("physics_slip", pa.float64()),
    ]
)
COLUMNS = tuple(SCHEMA.names)


def grasp_row(
    job: Job, rank: int, g: FoundGrasp, hand: HandModel, mu: float, held: HoldResult | None = None
) -> dict[str, Any]:
    """The row of the `rank`-th grasp of `job` (`mu`: the friction coefficient its plan was made with; `held`: its
    hold test, if one ran)."""
    plan = plan_answer(g.plan, hand, mu)
    plan.pop("timings")
    forces = g.plan.forces
    return {
        "job": job.key,
        "hand": job.hand,
        "object": job.object,
        "seed": job.seed,
        "rank": rank,
        "metric": float(g.metric),
        "T_world_hand": [float(x) for x in g.T_world_hand.reshape(-1)],
        "q": dict(zip(hand.actuated_names, (float(x) for x in g.q), strict=True)),
        "fingers": list(g.fingers),
        "preshape": g.preshape,
        "candidate": g.candidate,
        "refined": g.refined,
        "contacts": len(g.plan.contacts),
        "force_closure": g.force_closure,
        "epsilon": None if g.plan.epsilon is None else float(g.plan.epsilon.value),
        "payload": _nullable(metric_value(g.plan, "payload")),
        "torque_margin": _nullable(metric_value(g.plan, "torque_margin")),
        "total_normal_force": None if forces is None else float(forces.total_normal_force),
        "plan": json.dumps(plan, separators=(",", ":"), sort_keys=True),
        "physics": None if held is None else held.verdict,
        "physics_slip": None if held is None or not math.isfinite(held.slip) else float(held.slip),
    }


def result_rows(
    job: Job, result: SearchResult, hand: HandModel, mu: float, held: Sequence[HoldResult] = ()
) -> list[dict[str, Any]]:
    """Every grasp of a job's search, best first; `held[i]` is the hold test of the i-th (the first few)."""
    return [grasp_row(job, i + 1, g, hand, mu, held[i] if i < len(held) else None) for i, g in enumerate(result.grasps)]


def _nullable(x: float) -> float | None:
    """A metric's −inf ("the plan lacks it") as None; +inf (unlimited payload) is kept."""
    return None if x == -math.inf or math.isnan(x) else float(x)


def table(rows: list[dict[str, Any]], metadata: dict[bytes, bytes]) -> pa.Table:
    """Rows as a pyarrow table of SCHEMA, with the run's settings as schema metadata."""
    data = [{**r, "q": list(r["q"].items())} for r in rows]
    return pa.Table.from_pylist(data, schema=SCHEMA.with_metadata(metadata))


def from_arrow(record: dict[str, Any]) -> dict[str, Any]:
    """A row read back from Parquet (`to_pylist`) in the shape `grasp_row` writes (q as a dict)."""
    return {**record, "q": dict(record["q"])}
