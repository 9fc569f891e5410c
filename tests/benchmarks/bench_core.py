"""Rigid-body core speed on the 20-DOF hand: our wrappers next to the bare Pinocchio calls they make.

Run: python -m tests.benchmarks.bench_core [hand_id]   (default dhmn5)
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin

from app.core.dynamics import inverse_dynamics
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.statics import joint_torques, tip_force
from tests.benchmarks.common import print_table, ratio, time_call


def main(hand_id: str = "dhmn5") -> None:
    hand = get_hand(hand_id)
    rng = np.random.default_rng(0)
    q = rng.uniform(hand.lower, hand.upper)
    qj = hand.q_joints(q)
    model, data = hand.model, hand.create_data()
    tips = [f"{f.name}/tip" for f in hand.fingers]
    tip_ids = [model.getFrameId(t) for t in tips]
    forces = rng.normal(size=(len(tips), 3))
    zeros = np.zeros(hand.n_act)

    def ours_fk():
        kinematics(hand, q, data, jacobians=False)

    def raw_fk():
        pin.framesForwardKinematics(model, data, qj)

    def ours_jac():
        kin = kinematics(hand, q, data)
        return [kin.point_jacobian(t) for t in tips]

    def raw_jac():
        pin.computeJointJacobians(model, data, qj)
        pin.updateFramePlacements(model, data)
        return [pin.getFrameJacobian(model, data, f, pin.LOCAL_WORLD_ALIGNED)[:3] for f in tip_ids]

    Js = ours_jac()

    def ours_statics():
        return [tip_force(J, joint_torques(J, F)) for J, F in zip(Js, forces, strict=True)]

    def raw_statics():
        return [np.linalg.pinv(J.T) @ (J.T @ F) for J, F in zip(Js, forces, strict=True)]

    def ours_rnea():
        return inverse_dynamics(hand, [q], [zeros], [zeros])

    def raw_rnea():
        return pin.rnea(model, data, qj, np.zeros(model.nv), np.zeros(model.nv))

    rows = []
    for name, ours, raw in [
        ("forward kinematics (all frames)", ours_fk, raw_fk),
        (f"fingertip Jacobians ({len(tips)} tips)", ours_jac, raw_jac),
        (f"statics tau=J^T F and F=(J^T)^+ tau ({len(tips)} tips)", ours_statics, raw_statics),
        ("inverse dynamics (RNEA, 1 sample)", ours_rnea, raw_rnea),
    ]:
        a, b = time_call(ours, repeats=3000, warmup=100), time_call(raw, repeats=3000, warmup=100)
        us = [f"{t * 1e6:.1f}" for t in (a.median, a.p99, b.median)]
        rows.append([name, *us, ratio(a.median, b.median)])
    print_table(
        ["operation", "handbench median us", "p99 us", "bare pinocchio/numpy median us", "ratio"],
        rows,
        title=f"rigid-body core, hand {hand.id} ({hand.n_act} actuated joints), median of 3000 calls",
    )


if __name__ == "__main__":
    main(*sys.argv[1:])
