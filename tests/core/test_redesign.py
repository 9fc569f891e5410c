"""A linkage hand rebuilt with another four-bar design (app/core/hand/redesign.py; document 003's dimensional
synthesis, `003_c04659a870a4ef1f.txt`, issue 16).

References independent of the code under test: the four-bar loop closed by hand in this file (law of cosines,
003's two linkages o1o2p2p1 and o2o3p4p3) and its finite differences; linkage3 as shipped (003's averaged
design, Table 2); what `hands/linkage3/build.py` writes for a design; the virtual-work balance of a grasp with
the transmission matrix of `document003.finger_003(design)` (not the rebuilt hand's) and Pinocchio's contact
Jacobians.
"""

from __future__ import annotations

import math
import types

import numpy as np
import pytest

from app.core.errors import InvalidInputError, UnassemblableError
from app.core.hand.redesign import design_of, redesigned
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.linkage import document003 as doc
from app.core.linkage import finger as linkage
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from app.design.evaluation import DesignCase
from app.design.nsga import Settings, optimise
from tests.plans import preset_request

# a front design of the relaxed run the README prints (a1 … c2, m)
FRONT = dict(zip(doc.VARIABLES, np.array([33.55, 42.88, 15.03, 32.94, 35.00, 14.97]) * 1e-3, strict=True))


@pytest.fixture(scope="module")
def hand():
    return get_hand("linkage3")


@pytest.fixture(scope="module")
def front_point():
    """A Pareto point of a small relaxed NSGA-II run (20 × 5, μ within 5°–175°), as app.design gives it."""
    r = optimise(Settings(20, 5, seed=2), DesignCase(transmission=(math.radians(5), math.radians(175))))
    assert r.feasible
    return dict(zip(doc.VARIABLES, map(float, r.pareto[0].variables), strict=True))


def analytic_motor_angle(design: dict, delta: float, psi3: float, theta: np.ndarray) -> float:
    """θa = θ1 + α1 by closing 003's two loops by hand: each crank tip on the circle of its crank about its
    ground pivot and of its coupler about the rocker tip, on the branch left of the pivot → rocker-tip line."""
    l1, l2 = doc.PHALANGES[:2]

    def crank(ground, a, b, c, phi):
        qx, qy = ground + c * math.cos(phi), c * math.sin(phi)
        r = math.hypot(qx, qy)
        return math.atan2(qy, qx) + math.acos((a * a + r * r - b * b) / (2 * a * r))

    alpha2 = crank(l2, design["a2"], design["b2"], design["c2"], theta[2] + psi3)
    alpha1 = crank(l1, design["a1"], design["b1"], design["c1"], alpha2 + theta[1] - delta)
    return theta[0] + alpha1


def test_the_rebuilt_hand_drives_its_fingers_by_the_analytic_four_bars(hand):
    """At random configurations the rebuilt hand's motor angles equal the loops closed by hand for the design
    (1e-9, mod 2π), and its motor Jacobian their central differences (1e-6); the design changed them."""
    d = redesigned(hand, FRONT, "linkage3-front")
    assert d.id == "linkage3-front" and d.transmission.kind == "linkage"
    rng = np.random.default_rng(3)
    moved = 0.0
    for _ in range(8):
        q = rng.uniform(hand.lower, hand.upper)
        motors = d.transmission.motor_angles(q)
        jac = d.transmission.motor_jacobian(q)
        for k, drive in enumerate(d.transmission.linkages):
            m = 1 + k  # motors: palm_left, then one per linkage finger
            cols = list(drive.index)
            expected = analytic_motor_angle(FRONT, doc.TERNARY, doc.DISTAL_OFFSET, q[cols])
            assert abs(math.remainder(motors[m] - expected, 2 * math.pi)) < 1e-9
            for j, col in enumerate(cols):
                step = np.zeros(3)
                step[j] = 1e-6
                fd = (
                    analytic_motor_angle(FRONT, doc.TERNARY, doc.DISTAL_OFFSET, q[cols] + step)
                    - analytic_motor_angle(FRONT, doc.TERNARY, doc.DISTAL_OFFSET, q[cols] - step)
                ) / 2e-6
                assert jac[m, col] == pytest.approx(fd, abs=1e-6)
        moved = max(moved, float(np.max(np.abs(motors - hand.transmission.motor_angles(q)))))
    assert moved > 1e-2  # rad: another design, another transmission


def test_the_documents_averaged_design_rebuilds_linkage3_as_shipped(hand):
    """003's Table 2 average, rebuilt into linkage3, gives the shipped transmission: motor angles, motor
    Jacobian and spring torques equal at several configurations (1e-9), and the same [[linkages]] tables."""
    average = dict(zip(doc.VARIABLES, map(float, doc.AVERAGE), strict=True))
    d = redesigned(hand, average)
    assert _same(d.metadata["linkages"], hand.metadata["linkages"])  # 003's mm × 1e-3: equal to 1e-12
    rng = np.random.default_rng(7)
    for q in [hand.q_neutral, hand.lower, *rng.uniform(hand.lower, hand.upper, size=(6, hand.n_act))]:
        for f in ("motor_angles", "motor_jacobian", "spring_torques"):
            a, b = getattr(d.transmission, f)(q), getattr(hand.transmission, f)(q)
            assert np.max(np.abs(a - b)) < 1e-9, f
    assert _same(design_of(d), design_of(hand))


def test_the_rebuild_writes_what_the_hands_builder_writes(hand):
    """hands/linkage3/build.py's `[[linkages]]` entry for a design (its `_linkage`, the generator's path)
    equals the rebuilt hand's entry of every finger."""
    from hands.generate import builders

    build = builders()["linkage3"]
    made = build()
    d = redesigned(hand, FRONT)
    fb = [FRONT[k] for k in doc.VARIABLES]
    dims = types.SimpleNamespace(fb=fb, springs=[1e3, 0.7e3, 1.2e3], Ls=doc.PHALANGES)
    for table, name in zip(d.metadata["linkages"], ("thumb", "left", "right"), strict=True):
        expected = build.__globals__["_linkage"](name, dims)
        assert _same(table, expected)
    assert len(made.linkages) == len(d.metadata["linkages"])
    assert d.metadata["extra"]["four_bar_003"]["a1"] == FRONT["a1"]


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float):
        return math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-15)
    return a == b


def test_a_rebuilt_pareto_design_obeys_the_virtual_work_of_its_linkages(hand, front_point):
    """A Pareto point of app.design rebuilt into linkage3 and closed on its sphere (resting on the palm): for
    random virtual motions the motors' work (θ̇a from document003.finger_003(design)'s transmission matrix)
    minus the springs' plus the stops' equals the contact forces' work from Pinocchio's Jacobians, 1e-9."""
    d = redesigned(hand, front_point)
    plan = plan_grasp(preset_request(d, grasp_preset(d, "sphere35_on_palm")))
    assert plan.forces is not None and plan.status == "feasible", plan.reason
    f = plan.forces
    kin = kinematics(d, plan.q)
    reference = doc.finger_003(np.array([front_point[k] for k in doc.VARIABLES]))
    reactions = np.zeros(d.n_act)
    reactions[[d.actuated_names.index(n) for n in f.passive_names]] = f.passive_reaction
    rng = np.random.default_rng(11)
    for _ in range(10):
        qdot = rng.normal(size=d.n_act)
        rates = [qdot[0]]
        for drive in d.transmission.linkages:
            T = linkage.transmission_matrix(linkage.checked(reference, plan.q[list(drive.index)]))
            rates.append(float(T[0] @ qdot[list(drive.index)]))
        motors = float(np.dot(f.joint_torque, rates))
        springs = float(d.transmission.spring_torques(plan.q) @ qdot)
        contacts = sum(
            float((c.R_world_contact @ fc[:3]) @ (kin.point_jacobian(c.link, c.p_world) @ qdot))
            for c, fc in zip(plan.contacts, f.f_contact, strict=True)
        )
        assert motors - springs + reactions @ qdot == pytest.approx(contacts, abs=1e-9)


def test_bad_designs_are_refused_naming_the_problem(hand):
    with pytest.raises(UnassemblableError, match=r"linkage 1 \(o1o2p2p1\) of the finger driven by thumb_motor"):
        redesigned(hand, {**FRONT, "a1": 0.010})
    with pytest.raises(InvalidInputError, match="unknown; valid: a1, b1, c1, a2, b2, c2, delta, psi3") as e:
        redesigned(hand, {**FRONT, "d1": 0.01})
    assert e.value.field == "design.d1"
    with pytest.raises(InvalidInputError, match="missing: c2"):
        redesigned(hand, {k: v for k, v in FRONT.items() if k != "c2"})
    with pytest.raises(InvalidInputError, match="b2 must be a length > 0"):
        redesigned(hand, {**FRONT, "b2": -0.03})
    with pytest.raises(InvalidInputError, match="no \\[\\[linkages\\]\\]"):
        redesigned(get_hand("quad4"), FRONT)
