"""The panel's text rules (issue 13, "Readable panel"): the hand's joints counted once, durations and
forces for people, no internal words; the status block's HTML escapes what it shows; sliders grouped by
finger, thumb first; one object entry per object, round sizes shown as diameters (mm), a mesh's mass
from its density and its volume."""

from __future__ import annotations

import io
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

from app.core.library import get_hand
from app.core.objects import preset, presets
from app.workbench import objects
from app.workbench.panel_hand import joint_groups, slider_hint
from app.workbench.panels import hand_line, milliseconds
from app.workbench.status import StatusBlock
from tests.workbench.headless import headless_tab
from tests.workbench.tinyhands import TinyLibrary

LIBRARY = ("tri8", "quad4", "tri9", "linkage3", "dhmn5")


def test_the_hand_line_counts_each_joint_once_by_what_drives_it() -> None:
    # README's table: joints / actuated / motors; linkage3's 11 joints: 4 motors, 6 passive, 1 coupled (palm)
    assert hand_line(get_hand("linkage3")) == "**linkage3** · 11 joints: 4 motors, 1 coupled, 6 passive"
    assert hand_line(get_hand("quad4")) == "**quad4** · 13 joints: 9 motors, 4 coupled"
    assert hand_line(get_hand("dhmn5")) == "**dhmn5** · 20 joints: 20 motors"
    for hand_id in LIBRARY:
        hand = get_hand(hand_id)
        line = hand_line(hand)
        counted = [int(w) for w in line.replace(",", " ").split() if w.isdigit()]
        assert counted[0] == hand.n_joints == sum(counted[1:]), line  # every joint once, nothing twice
        assert hand.title not in line, "the title (with counts of its own) stays in the Hand tab"


def test_durations_and_the_status_block_read_for_people() -> None:
    assert [milliseconds(s) for s in (0.00084, 0.0123, 0.4567, 1.234)] == ["0.84 ms", "12.3 ms", "457 ms", "1.23 s"]
    block = StatusBlock(7, hand="**tri8** · 8 joints: 8 motors", plan="✓ **feasible**  \n3 contacts · <b>x</b>")
    html = block.html()
    assert 'data-session-id="7"' in html and "Session" not in html
    assert "<strong>tri8</strong>" in html and "<strong>feasible</strong><br />" in html
    assert "&lt;b&gt;x&lt;/b&gt;" in html, "text is escaped, never interpreted as HTML"
    assert "hb-progress" not in html and "hb-progress" in block.with_(progress="Loading dhmn5…").html()


def test_sliders_are_grouped_by_finger_thumb_first_with_units_in_their_tooltips() -> None:
    for hand_id in LIBRARY:
        hand = get_hand(hand_id)
        groups = joint_groups(hand)
        names = [n for _, group in groups for n in group]
        assert sorted(names) == sorted(j.name for j in hand.joints), "every joint in exactly one group"
        if hand.thumb:
            assert groups[0][0] == hand.thumb
        for finger in hand.fingers:
            assert dict(groups)[finger.name] == tuple(j.name for j in hand.joints if j.name in finger.joints)
    assert [g for g, _ in joint_groups(get_hand("dhmn5"))] == ["thumb", "index", "middle", "ring", "little"]
    linkage = get_hand("linkage3")
    assert slider_hint(linkage, "left_theta2").startswith("left_theta2: passive: no motor")
    assert "N·m" not in slider_hint(linkage, "left_theta2"), "a passive joint has no motor torque limit"
    assert slider_hint(linkage, "left_theta1") == "left_theta1: motor; range 70.0 … 120.0 deg; torque limit 1 N·m"


def test_one_entry_per_object_the_document_s_when_it_is_one() -> None:
    for hand_id in LIBRARY:
        hand = get_hand(hand_id)
        entries = objects.choices(hand)
        assert len(entries) == len(set(entries))
        shapes = []  # (kind, size in µm) of every preset entry: no object offered twice
        for entry in entries:
            if entry in objects.PRIMITIVES:
                continue
            own = objects.own_presets(hand).get(entry)
            obj = own.grasp_object() if own is not None else preset(entry)
            shapes.append((obj.kind, tuple(round(s * 1e6) for s in obj.size)))
        # quad4 and linkage3 have two load cases of one object (quad4's cylinder with two μ; linkage3's sphere
        # resting on the palm and 3 mm above it)
        assert len(shapes) == len(set(shapes)) or hand_id in ("quad4", "linkage3"), (hand_id, entries)
    tri8 = objects.choices(get_hand("tri8"))
    assert "sphere60 (document)" in tri8 and "sphere60" not in tri8
    dhmn5 = objects.choices(get_hand("dhmn5"))
    assert {"bottle (document)", "pencil (document)"} <= set(dhmn5) and not {"bottle", "pencil"} & set(dhmn5)
    assert len(objects.choices(get_hand("tri9"))) == 1 + len(presets()) + len(objects.PRIMITIVES)


@pytest.fixture
def tab(tmp_path: Path):
    library = TinyLibrary(tmp_path)
    with headless_tab(library, ["tiny3"], "tiny3", wait_s=20.0) as (session, view):
        yield session, view


def test_round_sizes_show_as_diameters_in_mm(tab) -> None:
    session, view = tab
    panel = view.panels.object
    panel.picker.value = "sphere_medium"  # document 003: radius 35 mm (app.core.objects)
    assert session.worker.wait_idle(20.0)
    assert panel.size.value == "70" and panel.size_hint.content == "size: diameter (mm)"
    inputs, _ = panel.read()
    assert inputs is not None and inputs.size_mm == pytest.approx((35.0,)), "the core gets the radius"
    panel.picker.value = "cylinder"
    assert panel.size_hint.content == "size: diameter, length (mm)"


def test_an_uploaded_mesh_is_named_by_its_file_and_its_mass_follows_its_density(tab) -> None:
    session, view = tab
    box = trimesh.creation.box(extents=(40.0, 30.0, 20.0))  # mm; 24 cm³
    data = io.BytesIO()
    box.export(data, file_type="stl")
    session.request_action("upload", ("brick.stl", data.getvalue(), "mm"))
    assert session.worker.wait_idle(20.0)
    panel = view.panels.object
    assert panel.picker.value == "brick.stl (uploaded mesh)"
    volume = trimesh.load(io.BytesIO(data.getvalue()), file_type="stl").volume * 1e-9  # m³, read by trimesh
    assert volume == pytest.approx(24e-6)
    assert "volume 24 cm³" in panel.volume_note.content and panel.density.visible and panel.mass.disabled
    assert panel.mass.value == pytest.approx(objects.DEFAULT_DENSITY * volume * 1e3, rel=1e-4)  # g
    panel.density.value = 2700.0  # aluminium; the panel's own callback runs, as on an edit
    deadline = time.monotonic() + 10
    while session.snapshot().passes == 0 or abs(panel.mass.value - 2700.0 * volume * 1e3) > 1e-3:
        assert time.monotonic() < deadline, panel.mass.value
        time.sleep(0.05)
    assert session.worker.wait_idle(20.0)
    assert session.result is not None and session.result.obj is not None
    assert session.result.obj.mass == pytest.approx(2700.0 * volume, rel=1e-4), "the object planned with it"
    assert np.isfinite(session.result.obj.mass)


def test_plots_carry_the_torque_limits_and_show_a_1d_dependence_as_a_curve() -> None:
    """tri8's middle finger (document 000): |F| at its tip does not depend on the first swept joint (the
    map's rows are equal: checked here on the numbers), so the figure is a curve over the other one; a map
    that depends on both stays a heat map. The STEP torques carry each motor's ±limit as dashed lines."""
    from app.core import analyses
    from app.workbench import plots

    hand = get_hand("tri8")
    fmap = analyses.force_map(hand, "middle", None, hand.q_neutral)
    rows = np.nan_to_num(fmap.force)
    assert np.allclose(rows, rows[0:1, :], rtol=1e-9, atol=0.0), "the reference: every row the same"
    fig = plots.force_map_figure(fmap)
    (trace,) = fig.data
    assert trace.type == "scatter" and np.allclose(trace.y, fmap.force[0, :], equal_nan=True)
    assert fig.layout.xaxis.title.text == f"{fmap.joint_b} (deg)" and fig.layout.yaxis.title.text == "|F| (N)"
    both = replace(fmap, a=fmap.a[:3], b=fmap.b[:4], force=np.add.outer(np.arange(3.0), np.arange(4.0)))
    assert plots.force_map_figure(both).data[0].type == "heatmap"

    q_open = objects.open_pose(hand, None)
    curves = analyses.step_torques(hand, "middle", q_open, np.asarray(hand.upper), (0.0, 0.0, -9.81))
    fig = plots.torque_figure(curves)
    for k, name in enumerate(curves.joints):
        limit_mnm = curves.limits[k] * 1e3
        dashed = [t for t in fig.data if t.legendgroup == name and t.line.dash == "dash"]
        assert sorted(t.y[0] for t in dashed) == pytest.approx([-limit_mnm, limit_mnm])
    assert fig.layout.title.x == 0.0 and fig.layout.modebar.orientation == "v", "title clear of the toolbar"
    assert fig.layout.yaxis.title.text == "τ (mN·m)" and fig.layout.xaxis.title.text == "t (s)"


def test_the_torque_bars_list_every_joint_in_the_sliders_order_even_without_forces(tab) -> None:
    session, view = tab
    hand = session.state.hand
    assert hand is not None
    box = view.panels.header.content.split('class="hb-torques"')[1]
    order = [n for _, group in joint_groups(hand) for n in group if hand.joint(n).actuated]
    positions = [box.index(f">{name}</span>") for name in order]
    assert positions == sorted(positions) and len(order) == hand.n_act, "every actuated joint, sliders' order"
    plan = session.result.plan if session.result is not None else None
    if plan is None or plan.forces is None:
        assert box.count("no forces") == hand.n_act
    else:
        assert box.count(" %</span>") == hand.n_act
