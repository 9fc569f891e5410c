"""The Forces tab's pin-load bars (issue 16 part 4): each revolute joint's bar is app.core.joint_loads'
utilisation max(√3 τ, σ_b) / [σ] for the plan the scene shows, with the tab's pin (diameter, length, shear
planes, material); a bad pin size says what is wrong instead of bars."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from app.core.joint_loads import LY12, Pin, plan_joint_loads
from tests.workbench.headless import headless_tab
from tests.workbench.tinyhands import TinyLibrary

ROW = re.compile(
    r'data-hb-joint="([^"]+)" data-hb-utilisation="([^"]+)" data-hb-shear="([^"]+)" data-hb-bearing="([^"]+)"'
)


@pytest.fixture
def tab(tmp_path: Path):
    library = TinyLibrary(tmp_path)
    with headless_tab(library, ["tiny3"], "tiny3", wait_s=20.0) as (session, view):
        session.request_action("close")  # onto its ball: a plan with forces
        assert session.worker.wait_idle(20.0)
        session.request_update()
        assert session.worker.wait_idle(20.0)
        yield session, view


def _rows(view):
    return {m[0]: tuple(float(x) for x in m[1:]) for m in ROW.findall(view.panels.forces.pins.content)}


def _expected(session, pin):
    result = session.result
    loads = plan_joint_loads(result.plan, result.request, pin)
    return {x.joint: (x.pin.utilisation, x.pin.shear, x.pin.bearing) for x in loads.loads if x.pin is not None}


def test_pin_bars_are_the_cores_joint_loads_for_the_shown_plan(tab) -> None:
    session, view = tab
    plan = session.result.plan
    assert plan is not None and plan.forces is not None, "tiny3's ball: the live plan has forces"
    rows = _rows(view)
    expected = _expected(session, Pin(3e-3, 8e-3, 2, LY12))  # the tab's default pin
    assert rows == expected and len(rows) >= 2
    assert any(u > 0 for u, _, _ in rows.values()), "the grasp loads some pin"
    assert "[σ] = 173.3 MPa" in view.panels.forces.pins.content

    forces = view.panels.forces
    forces.pin_diameter.value = 2.0  # mm: a thinner pin in single shear
    forces.pin_shear.value = "single shear"
    assert session.worker.wait_idle(20.0)
    session.request_update()
    assert session.worker.wait_idle(20.0)
    thin = _rows(view)
    assert thin == _expected(session, Pin(2e-3, 8e-3, 1, LY12))
    for joint, (_, shear, _) in thin.items():  # same plan: (3/2)² the section, half the shear planes: 4.5 × τ
        assert shear == pytest.approx(4.5 * rows[joint][1], rel=1e-9, abs=1e-9)


def test_a_pin_too_large_says_so_instead_of_bars(tab) -> None:
    session, view = tab
    view.panels.forces.pin_length.value = 2000.0  # mm: 2 m, past the core's (0, 1] m
    session.request_update()
    assert session.worker.wait_idle(20.0)
    content = view.panels.forces.pins.content
    assert "pin_length must be in (0, 1] m" in content and not _rows(view)
    view.panels.forces.pin_check.value = False
    session.request_update()
    assert session.worker.wait_idle(20.0)
    assert view.panels.forces.pins.content == ""
