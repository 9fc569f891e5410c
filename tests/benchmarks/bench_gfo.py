"""GFO benchmark: clarabel SOCP with in-place data updates vs the same problem in cvxpy, solved fresh.

A 20-joint hand (5 fingers x 4 joints); each contact sits on one finger, so its Jacobian is non-zero
only in that finger's 4 columns (0.02-0.08 m lever arms). Contacts on a 35 mm sphere, weight of
0.2 kg plus a small disturbance, mu = 0.6, lambda = 1.2, torque limits 0.6 N m on every joint.
The workbench solves a stream of slightly different problems of the same structure (pose jitter), so
ours cycles through 20 jittered instances with the cached solver. Run: python -m tests.benchmarks.bench_gfo
"""

from __future__ import annotations

import itertools

import cvxpy as cp
import numpy as np

from app.core import gfo
from app.core.grasp import contact_from_normal
from tests.benchmarks.common import ms, print_table, ratio, time_call

N_JOINTS, FINGERS = 20, 5


def spread(m: int) -> np.ndarray:
    """(m, 3) well-spread unit directions: an equilateral great circle for 3, a Fibonacci sphere above."""
    if m == 3:
        a = np.deg2rad([0.0, 120.0, 240.0])
        return np.column_stack([np.cos(a), np.sin(a), np.zeros(3)])
    k = np.arange(m) + 0.5
    z, phi = 1 - 2 * k / m, np.pi * (1 + 5**0.5) * k
    r = np.sqrt(1 - z * z)
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def instance(m: int, rng: np.random.Generator, base: np.ndarray) -> gfo.ForceProblem:
    d = base + rng.normal(size=base.shape) * 0.02  # jittered contact directions
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    contacts = [contact_from_normal(0.035 * v, -v) for v in d]
    J = np.zeros((3 * m, N_JOINTS))
    for i in range(m):
        finger = i % FINGERS
        levers = rng.uniform(0.02, 0.08, (3, 4)) * rng.choice([-1, 1], (3, 4))  # m
        J[3 * i : 3 * i + 3, 4 * finger : 4 * finger + 4] = levers
    w = gfo.object_wrench(0.2, np.zeros(3), np.zeros(3), disturbance=[0.1, 0, 0, 0, 0.002, 0])
    return gfo.force_problem(
        contacts, w, p_world_ref=np.zeros(3), mu=0.6, margin=1.2, J_h=J, tau_max=np.full(N_JOINTS, 0.6)
    )


def cvxpy_solve(p: gfo.ForceProblem) -> float:
    """The same SOCP (min total normal force) written in cvxpy, built and solved from scratch."""
    m = p.n_contacts
    f = cp.Variable(3 * m)
    tau = p.tau_offset + p.J_h.T @ f
    cons = [p.G @ f == -p.w_ext, cp.abs(tau) <= p.tau_max]
    cons += [cp.norm(f[3 * i : 3 * i + 2]) <= p.mu[i] / p.margin * f[3 * i + 2] for i in range(m)]
    cons += [f[3 * i + 2] >= 0 for i in range(m)]
    prob = cp.Problem(cp.Minimize(cp.sum(f[2::3])), cons)
    prob.solve(solver=cp.CLARABEL)
    return float(prob.value)


def main() -> None:
    rows = []
    for m in (3, 5, 10, 20):
        rng = np.random.default_rng(m)
        base = spread(m)
        problems = [instance(m, rng, base) for _ in range(20)]
        sols = [gfo.solve(p) for p in problems]
        assert all(s.feasible for s in sols), [s.reason for s in sols if not s.feasible]
        worst = max(
            abs(s.total_normal_force - cvxpy_solve(p)) / s.total_normal_force
            for s, p in zip(sols, problems, strict=True)
        )
        stream = itertools.cycle(problems)
        ours = time_call(lambda s=stream: gfo.solve(next(s)), repeats=2000, warmup=20, budget=3.0)
        theirs = time_call(lambda p=problems[0]: cvxpy_solve(p), repeats=100, warmup=2, budget=8.0)
        rows.append(
            [
                m,
                3 * m,
                N_JOINTS,
                ms(ours.median),
                ms(ours.p99),
                ms(theirs.median),
                ms(theirs.p99),
                ratio(theirs.median, ours.median),
                f"{worst:.1e}",
            ]
        )
    print_table(
        [
            "contacts",
            "vars",
            "joints",
            "ours med ms",
            "ours p99 ms",
            "cvxpy med ms",
            "cvxpy p99 ms",
            "speed-up",
            "rel. diff",
        ],
        rows,
        title="GFO: clarabel with data update (ours) vs cvxpy+clarabel built fresh, min total normal force",
    )


if __name__ == "__main__":
    main()
