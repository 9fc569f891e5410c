"""Why a plan is infeasible: re-solve the clarabel program with constraint families relaxed."""

from __future__ import annotations

import numpy as np

from app.core.gfo import socp
from app.core.gfo.problem import ForceProblem
from app.core.gfo.socp import FAMILIES, SocpRun
from app.core.gfo.solution import torque_words


def diagnose(p: ForceProblem, full: SocpRun | None = None) -> tuple[tuple[str, ...], tuple[str, ...], str, np.ndarray]:
    """Find the constraint family at fault by re-solving with families relaxed.

    Friction comes first: if the cones alone (no hand limits) cannot hold the load, the cause is
    'friction' ('geometry' if even free tangential forces cannot). Otherwise the hand's limits are
    at fault: each of 'torque' / 'force_cap' whose relaxation alone restores feasibility (both if
    only relaxing both does). An underactuated hand's passive joints are physics, not limits: they are the
    cause ('transmission') only when relaxing the hand's limits fails and relaxing them too succeeds.
    """
    hand = [fam for fam, on in (("torque", p.torque_mask.any()), ("force_cap", p.cap_mask.any())) if on]
    full = full if full is not None else socp.run_socp(p, "min_normal")  # the failed main solve, when it was this one
    if full.ok:  # only max_margin's normal budget can be at fault
        total = float(full.f.reshape(p.n_contacts, p.k)[:, 2].sum())
        if p.normal_budget is None:  # max_margin failed inside the solver although forces exist
            reason = (
                f"solver: the max-margin program did not converge, although forces within every limit exist "
                f"(min-normal solution shown, total normal force {total:.4g} N)"
            )
            return ("solver",), (), reason, full.f
        reason = f"force_cap: normal_budget {p.normal_budget:.4g} N is below the least total normal force {total:.4g} N"
        return ("force_cap",), (), reason, full.f
    if not (socp.run_socp(p, "min_normal", frozenset(hand)) if hand else full).ok:
        if p.n_passive and (moved := socp.run_socp(p, "min_normal", frozenset([*hand, "transmission"]))).ok:
            reason = (
                "transmission: the passive joints' springs and linkages cannot balance these contacts within the "
                f"friction cones ({', '.join(p.passive_names)}): the fingers would keep moving"
            )
            return ("transmission",), (), reason, moved.f
        free = socp.run_socp(p, "min_normal", frozenset(FAMILIES))
        if not free.ok:
            reason = "geometry: the contacts cannot balance the external wrench even with free tangential forces"
            return ("geometry",), (), reason, np.full(p.G.shape[1], np.nan)
        reason = f"friction: the tightened cones (μ / λ >= {np.min(p.mu) / p.margin:.3g}) cannot hold the load"
        return ("friction",), (), reason, free.f
    if len(hand) == 1:  # relaxing the one hand family is what just succeeded
        return _explain(p, tuple(hand))
    causes = tuple(fam for fam in hand if socp.run_socp(p, "min_normal", frozenset({fam})).ok) or tuple(hand)
    return _explain(p, causes)


def _explain(p: ForceProblem, causes: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...], str, np.ndarray]:
    joints: tuple[str, ...] = ()
    words: list[str] = []
    others = frozenset(causes) - {"torque"}
    if "torque" in causes and (elastic := socp.run_socp(p, "min_torque_excess", others)).ok:
        f = elastic.f
        # 'torque' is a cause only when some joint has a limit: J_h, tau_max and tau_offset are given
        assert p.J_h is not None and p.tau_max is not None and p.tau_offset is not None
        tau = p.tau_offset + p.J_h.T @ f
        over = np.abs(tau) > p.tau_max * (1 + 1e-6) + 1e-9
        joints = tuple(str(j) for j in np.asarray(p.joint_names)[over])
        words.append(torque_words(joints, tau[over], p.tau_max[over]))
    else:
        f = socp.run_socp(p, "min_normal", frozenset(causes)).f
    if "force_cap" in causes:
        words.append("force_cap: the normal-force caps f_max are too low for the friction available")
    return causes, joints, "; ".join(words), f
