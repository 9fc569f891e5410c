"""The Forces tab's pin check (issue 16 part 4): `plan_joint_loads` + its bars' HTML for each library hand's first
document preset, closed, beside the plan it checks (`plan_grasp`, quality off: the live pass's solve). Why the
check runs on the worker once the updates pause (`app.workbench.actions.grasp.check_pins`), not in the pass.

Run: python -m tests.benchmarks.bench_pins
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from app.core import library
from app.core.joint_loads import Pin, plan_joint_loads
from app.core.plan import GraspRequest, plan_grasp
from app.core.presets import grasp_presets
from app.workbench.pin_bars import pin_bars_html
from tests.benchmarks.common import ms, print_table, ratio, time_call

HANDS = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")
PIN = Pin(3e-3, 8e-3)  # the tab's default pin


def closed(hand, p):  # type: ignore[no-untyped-def]
    request = GraspRequest(
        hand=hand,
        q=p.q_open(hand),
        close=True,
        obj=p.grasp_object(),
        mass=p.mass,
        mu=p.mu,
        margin=p.margin,
        gravity=np.asarray(p.gravity, dtype=float),
        quality=False,
        diagnose=False,
    )
    plan = plan_grasp(request)
    return plan, replace(request, q=plan.q, close=False)


def row(hand_id: str) -> list[object]:
    """The hand's first preset whose closed plan is feasible (its forces load the joints), else its first."""
    hand = library.get_hand(hand_id)
    presets = grasp_presets(hand)
    cases = ((p, *closed(hand, p)) for p in presets)
    p, plan, request = next((c for c in cases if c[1].status == "feasible"), (presets[0], *closed(hand, presets[0])))
    loads = time_call(lambda: plan_joint_loads(plan, request, PIN), repeats=300)
    bars = time_call(lambda: pin_bars_html(plan_joint_loads(plan, request, PIN)), repeats=300)
    solve = time_call(lambda: plan_grasp(request), repeats=100)
    n = len(plan_joint_loads(plan, request, PIN).loads)
    return [
        f"{hand_id} / {p.name}",
        plan.status,
        n,
        ms(loads.median),
        ms(bars.median),
        ms(solve.median),
        ratio(bars.median, solve.median),
    ]


def main() -> None:
    rows = [row(h) for h in HANDS]
    print_table(
        ["hand / preset", "plan", "joints", "joint loads ms", "+ bars ms", "plan_grasp ms", "check / plan"],
        rows,
        title="pin check (median of 300) beside the plan it checks (median of 100)",
    )


if __name__ == "__main__":
    main()
