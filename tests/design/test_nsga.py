"""Document 003's NSGA-II dimensional synthesis (`003_c04659a870a4ef1f.txt`), run with pymoo.

Small runs (population 40, 25 generations) keep the suite fast; the 200 × 200 run is the benchmark
(`tests/benchmarks/bench_design.py`). Every design on a front is re-evaluated independently (the scalar,
raising path of the core, and the law of cosines for the transmission angle) and must satisfy the constraints.
"""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest

from app.core.budget import Budget, within
from app.core.errors import InvalidInputError, WorkCancelledError
from app.core.linkage import document003 as doc
from app.core.linkage import statics
from app.core.linkage.finger import checked
from app.design.evaluation import CONSTRAINTS, DesignCase, evaluate
from app.design.export import result_csv, result_json
from app.design.nsga import Settings, optimise

RELAXED = DesignCase(transmission=(np.radians(5.0), np.radians(175.0)))  # a constraint set with a front
SMALL = Settings(population=40, generations=25, seed=3)


@pytest.fixture(scope="module")
def relaxed():
    return optimise(SMALL, RELAXED)


def law_of_cosines_mu(bar, pose):
    pg = np.linalg.norm(pose.p - np.array([float(bar.ground), 0.0]), axis=-1)
    return np.arccos((bar.coupler**2 + bar.rocker**2 - pg**2) / (2 * bar.coupler * bar.rocker))


def test_every_front_design_reevaluated_satisfies_its_constraints(relaxed):
    assert relaxed.feasible and len(relaxed.pareto) >= 5
    lo, hi = RELAXED.transmission
    for p in relaxed.pareto:
        finger = doc.finger_003(p.variables, springs=False)
        f = statics.phalanx_forces(finger, RELAXED.theta, RELAXED.contacts, RELAXED.motor_torque)
        assert np.all(f > 0)
        assert np.allclose(f, p.forces, atol=1e-9)
        assert p.objectives[0] == pytest.approx(-f.sum(), abs=1e-9)
        assert p.objectives[1] == pytest.approx(3 * np.var(f), abs=1e-9)  # Σ (f̄ − f_i)²
        for th in statics.range_grid(finger, RELAXED.grid).reshape(-1, 3):
            state = checked(finger, th)  # raises if unassemblable or singular anywhere on the range
            for bar, pose in ((finger.linkage1, state.pose1), (finger.linkage2, state.pose2)):
                assert lo <= law_of_cosines_mu(bar, pose) <= hi


def test_the_front_is_non_dominated(relaxed):
    objectives = np.array([p.objectives for p in relaxed.pareto])
    for i, a in enumerate(objectives):
        dominated_by = np.all(objectives <= a, axis=1) & np.any(objectives < a, axis=1)
        assert not dominated_by.any(), f"design {i} is dominated"
    assert np.all(np.diff(objectives[:, 0]) >= 0)  # sorted by F1; then F2 falls along it
    assert np.all(np.diff(objectives[:, 1]) <= 1e-12)


def test_seeds_are_reproducible_and_differ(relaxed):
    again = optimise(SMALL, RELAXED)
    assert np.array_equal([p.variables for p in again.pareto], [p.variables for p in relaxed.pareto])
    other = optimise(Settings(population=40, generations=25, seed=4), RELAXED)
    assert not np.array_equal([p.variables for p in other.pareto][:3], [p.variables for p in relaxed.pareto][:3])


def test_003s_constraint_set_is_infeasible_under_the_model_and_the_nearest_designs_are_shown():
    """With 40°–130° over the whole θ2 × θ3 range nothing within Table 1's bounds is feasible: the run says so
    and lists the least-violating designs; a dense random sample of the bounds box finds none either."""
    result = optimise(Settings(population=40, generations=25, seed=1))
    assert not result.feasible and result.pareto == ()
    violations = [p.violation for p in result.nearest]
    assert 1 <= len(violations) <= 10 and violations == sorted(violations) and violations[0] > 0
    box = DesignCase()
    sample = np.random.default_rng(0).uniform(box.lower, box.upper, (20000, 6))
    ev = evaluate(sample, box)
    assert not ev.feasible.any()
    # the GA does at least as well as the sample's best, and the transmission bound is what fails
    assert violations[0] <= np.min(np.sum(np.maximum(ev.constraints, 0), axis=1)) + 1e-9
    assert np.all(np.min(ev.constraints[:, [0, 2]], axis=1) > 0)  # μ1 or μ2 dips below 40° on every design
    # 003's own averaged design, evaluated the same way
    assert not result.document.feasible
    assert result.document.forces == pytest.approx([10.143, 8.756, 9.301], abs=1e-3)


def test_vectorised_evaluation_equals_one_design_at_a_time():
    x = np.random.default_rng(2).uniform(doc.BOUNDS[:, 0], doc.BOUNDS[:, 1], (15, 6))
    whole = evaluate(x, RELAXED)
    for i in range(len(x)):
        one = evaluate(x[i : i + 1], RELAXED)
        assert np.allclose(one.objectives, whole.objectives[i : i + 1], atol=1e-12)
        assert np.allclose(one.constraints, whole.constraints[i : i + 1], atol=1e-12)


def test_progress_budget_and_bad_settings():
    seen = []
    optimise(Settings(population=10, generations=5), progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0 and len(seen) == 5
    cancelled = Budget(60.0)
    cancelled.cancel()
    with within(cancelled), pytest.raises(WorkCancelledError, match="cancelled"):
        optimise(Settings(population=10, generations=5))
    with pytest.raises(InvalidInputError, match="population 1 out of range"):
        Settings(population=1)
    with pytest.raises(InvalidInputError, match="mutation probability"):
        Settings(mutation=2.0)


def test_export_json_and_csv_carry_every_design(relaxed):
    data = json.loads(json.dumps(result_json(relaxed)))
    assert data["feasible"] is True and len(data["pareto"]) == len(relaxed.pareto)
    first = data["pareto"][0]
    assert list(first["constraints"]) == list(CONSTRAINTS)
    assert first["variables"]["a1"] == pytest.approx(relaxed.pareto[0].variables[0])
    rows = list(csv.DictReader(io.StringIO(result_csv(relaxed))))
    assert len(rows) == len(relaxed.pareto) + len(relaxed.nearest) + 1 and rows[-1]["set"] == "document"
    assert float(rows[0]["c2"]) == relaxed.pareto[0].variables[5]
    assert float(rows[-1]["f1_N"]) == pytest.approx(relaxed.document.forces[0])


def test_free_angles_are_design_variables_too():
    """δ and ψ3 (undefined in 003) optimised with the lengths: each front design, rebuilt from its eight
    variables through the scalar core path, has the forces and angles the run reported."""
    case = DesignCase(transmission=(np.radians(5.0), np.radians(175.0)), free_angles=True)
    lower, upper = case.bounds()
    assert lower.shape == (8,) and np.allclose(upper[6:], np.pi)
    result = optimise(Settings(population=40, generations=15, seed=2), case)
    assert result.feasible and result.pareto[0].variables.shape == (8,)
    assert np.allclose(result.document.forces, [10.143, 8.756, 9.301], atol=1e-3)  # our δ, ψ3 appended
    for p in result.pareto[:5]:
        finger = doc.finger_003(p.variables, springs=False)
        assert float(finger.ternary) == p.variables[6] and float(finger.distal_offset) == p.variables[7]
        f = statics.phalanx_forces(finger, case.theta, case.contacts, case.motor_torque)
        assert np.allclose(f, p.forces, atol=1e-9) and np.all(f > 0)
    assert list(result_json(result)["pareto"][0]["variables"]) == [*doc.VARIABLES, *doc.ANGLES]
