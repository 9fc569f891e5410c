"""One job run where it runs (a pool process, a Ray actor): the search, its rows and its done-log record.

`JobRunner` is what each engine keeps per worker: a `Loader` (hands and objects built once) and `run(job)`.
Both engines call it, so the local pool and Ray write the same grasps for the same seeds. Each job starts with an
empty clarabel solver cache (`app.core.gfo.socp`: a cached solver is updated in place between solves, and its
answers then differ in the last digits with the jobs a worker happened to run before) and no cached contact
scene (`app.core.contact.forget_scenes`: a scene's queries are warm-started from its earlier ones), so that a
job's grasps depend on its hand, object and seed, not on the worker that runs it or what it ran before.
With the spec's `physics_check`, the job's best grasps are then each held in MuJoCo (`app.sim.hold_test`, the
grasp search's physics check: servos preloaded with the plan's torques × `GRIP`), their verdicts in the rows.
"""

from __future__ import annotations

import dataclasses
import os
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from app.batch.rows import result_rows
from app.batch.sources import Loader
from app.batch.spec import BatchSpec, Job
from app.core import defaults
from app.core.budget import Budget
from app.core.contact import forget_scenes
from app.core.errors import HandbenchError
from app.core.gfo.socp import clear_cache
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.plan import plan_grasp
from app.sim.hold import GRIP, HoldResult, hold_test
from app.synthesis import Conditions, FoundGrasp, search_grasps
from app.synthesis.checks import request as grasp_request


@dataclass(frozen=True)
class JobResult:
    """A finished (or cancelled) job."""

    job: Job
    rows: list[dict[str, Any]]  # rows.grasp_row dicts, best first
    record: dict[str, Any] = field(default_factory=dict)  # its done-log line: candidates, stages, stopped, elapsed
    # (stopped: candidates | time | cancelled, or failed with the error's message)

    @property
    def cancelled(self) -> bool:
        """Stopped by the batch's stop (Ctrl-C): neither written nor recorded, so a resume runs it again."""
        return self.record.get("stopped") == "cancelled"


class JobRunner:
    """Runs jobs of one spec in this process; `cancel()` (from another thread) stops the running one."""

    def __init__(self, spec: BatchSpec):
        self.spec = spec
        self.loader = Loader(spec.hands, spec.objects)
        self._lock = threading.Lock()
        self._budget: Budget | None = None
        self._cancelled = False

    def run(self, job: Job) -> JobResult:
        hand, obj = self.loader.hand(job.hand), self.loader.object(job.object)
        settings = dataclasses.replace(self.spec.search, seed=job.seed)
        budget = Budget(settings.time_limit, what=f"batch job {job.key}")
        clear_cache()
        forget_scenes()
        with self._lock:
            self._budget = budget
            if self._cancelled:
                budget.cancel()
        cpu = time.process_time()
        try:
            result = search_grasps(hand, obj, settings, budget=budget)
            held = (
                []
                if result.stopped == "cancelled"
                else physics_check(hand, obj, result.grasps, settings.conditions, self.spec.physics_check)
            )
        except HandbenchError as exc:  # a problem of this job's input: recorded, the batch goes on
            return JobResult(job, [], {"job": job.key, "grasps": 0, "stopped": "failed", "error": exc.message})
        finally:
            with self._lock:
                self._budget = None
        mu = defaults.mu_for(settings.conditions.mu, obj.mu)
        record = {
            "job": job.key,
            "grasps": len(result.grasps),
            "candidates_checked": result.candidates_checked,
            "stopped": result.stopped,
            "stages": result.stages,
            "elapsed": round(result.elapsed, 4),  # s, wall time of the search
            "cpu": round(time.process_time() - cpu, 4),  # s, CPU time of the worker process meanwhile
            "worker": os.getpid(),  # the process that ran it (CPU accounting per worker)
        }
        if held:
            record["held"] = sum(h.verdict == "held" for h in held)
        rows = [] if result.stopped == "cancelled" else result_rows(job, result, hand, mu, held)
        return JobResult(job, rows, record)

    def cancel(self) -> None:
        """Stop the running job at its next checkpoint, and every later one at once."""
        with self._lock:
            self._cancelled = True
            if self._budget is not None:
                self._budget.cancel()


def physics_check(
    hand: HandModel, obj: GraspObject, grasps: Sequence[FoundGrasp], conditions: Conditions, n: int
) -> list[HoldResult]:
    """The best `n` grasps each held in MuJoCo as the grasp search's physics check holds them (servo, `GRIP`).

    Each is planned again from a cold solver cache first, so that its verdict and slip can be reproduced from
    the row alone: the search's own plan carries the last digits of every solve before it (a warm clarabel
    solver's), and 1 s of contact dynamics turns a 1e-15 difference in the preload into ~1e-5 of the slip."""
    out = []
    for g in grasps[:n]:
        request = grasp_request(hand, obj, g.T_world_hand, g.q, conditions)
        clear_cache()
        forget_scenes()
        out.append(hold_test(request, plan_grasp(request), mode="servo", grip=GRIP))
    return out
