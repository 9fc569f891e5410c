"""The documents' experiments in simulation (001, 002, 000): invariants and the documents' orderings."""

from __future__ import annotations

import numpy as np
import pytest

from app.core.library import get_hand
from app.core.plan import plan_grasp
from app.core.presets import grasp_preset
from tests.plans import preset_request
from tests.sim.experiments import run_000, run_001, run_002

G = 9.81


@pytest.fixture(scope="module")
def run001():
    return run_001("cylinder3kg")


def test_001_palm_up_holds_with_stiff_couplings_and_shallow_contacts(run001):
    s = run001.summary
    assert run001.status == "done" and s.held
    assert s.coupling_residual < 0.005  # rad: each DIP within 0.005 rad of its PIP under 001's load
    assert s.max_penetration < 1e-3  # m, settled
    assert s.slip < 2e-3


def test_001_contact_forces_balance_the_weight(run001):
    """At rest the contact forces on the cylinder cancel its weight (3 kg, gravity -x): an invariant."""
    series = run001.series
    steady = series.t > series.t[-1] - 0.5
    total = series.link_force_world[steady].sum(axis=1).mean(axis=0)
    np.testing.assert_allclose(total, [3.0 * G, 0.0, 0.0], atol=0.01 * 3.0 * G)
    # the per-link sums are the sums of the individual contacts
    c = series.contacts
    k = int(np.nonzero(steady)[0][-1])
    rows = c.sample == k
    per_link = np.bincount(c.link[rows], weights=c.normal_force[rows], minlength=len(series.links))
    np.testing.assert_allclose(per_link, series.link_normal_force[k], atol=1e-9)


def test_001_static_plan_beside_the_simulation(run001):
    sp = run001.static_plan
    assert sp is not None and sp.simulated_per_link == run001.summary.forces_per_link
    assert "statically indeterminate" in sp.caveat
    assert set(sp.forces_per_link) & set(sp.simulated_per_link)  # the plan found the simulation's contacts


def test_001_friction_case_drops_as_the_socp_predicts():
    """Cylinder axis vertical: the SOCP calls the preset infeasible (limits; payload 0.35 kg of 3 kg). Simulated with
    gravity from the start, the cylinder falls before the fingers arrive; closed first and gravity switched on at 5 s,
    it slides out along its axis all the same."""
    hand = get_hand("quad4")
    plan = plan_grasp(preset_request(hand, grasp_preset(hand, "cylinder3kg_friction")))
    assert plan.status == "infeasible" and plan.payload.mass < 0.5
    r = run_001("cylinder3kg_friction", duration=1.0)
    assert not r.summary.held and r.events.drop_t is not None
    closed_first = run_001("cylinder3kg_friction", duration=7.0, gravity_from=5.0)
    touched = {f.link for f in closed_first.events.first_touch if f.t < 5.0}
    assert {"thumb_medial", "index_distal", "middle_distal", "ring_distal"} <= touched  # the hand had closed
    assert not closed_first.summary.held and closed_first.events.slip_t > 5.0


def test_002_first_touch_order_proximal_medial_distal():
    r = run_002()
    touch = {f.link: f.t for f in r.events.first_touch}
    for finger in ("thumb", "index", "middle"):
        assert touch[f"{finger}_proximal"] < touch[f"{finger}_medial"] < touch[f"{finger}_distal"], touch
    assert r.summary.held


def test_000_simulated_torques_equal_rnea():
    """Free space: the servos' torques equal RNEA on the simulated motion (MuJoCo's qacc) to rounding, and RNEA
    on the prescribed STEP motion to within the servo's tracking."""
    a = run_000()
    np.testing.assert_allclose(a.tau_sim, a.tau_rnea_sim, atol=1e-12)
    peak = np.abs(a.tau_rnea_ref).max()
    assert a.tracking < 1e-3
    assert np.abs(a.tau_sim - a.tau_rnea_ref).max() < 0.1 * peak
