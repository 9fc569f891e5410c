"""Honest about the model file: placeholder limits and inertias flagged, mimic ranges checked, fingers and the
thumb inferred from the tree and the actuation, ROS package layouts resolved inside their root."""

from __future__ import annotations

import re
import sys
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh

from app.core.defaults import MAX_FINGERTIP_FORCE
from app.core.errors import MeshError, UrdfError
from app.core.hand import infer_fingers, load_hand
from app.core.urdf import parse_urdf
from tests.conftest import public_hand
from tests.core.hand_file_builders import (
    deep_chain,
    mimic_hand,
    odd_names_hand,
    parallel_gripper,
    placeholder_hand,
    shadow_hand,
)

HALF_DIAGONAL = 0.5 * float(np.linalg.norm([0.016, 0.016, 0.04]))  # m, the 16 x 16 x 40 mm phalanx box


# ---- effort limits -------------------------------------------------------------------------------------------
def test_effort_flag_uses_the_largest_lever_of_each_joint():
    # closed form: ja moves a (box centre 20 mm up) and b (40 mm further): lever = 40 + 20 mm + half diagonal
    lever_b = 0.02 + HALF_DIAGONAL
    lever_a = 0.04 + lever_b
    hand = load_hand(placeholder_hand(effort=100.0))  # 100 N·m on 40 mm phalanges: a template value
    forces = {f.joint: f.value for f in hand.flags if f.kind == "effort"}
    assert forces == pytest.approx({"ja": 100.0 / lever_a, "jb": 100.0 / lever_b}, rel=1e-9)
    assert hand.flagged_joints() == {"ja", "jb"}
    # 20 N·m: ja pushes 241 N (plausible), jb 465 N (not)
    effort = 20.0
    assert effort / lever_a < MAX_FINGERTIP_FORCE < effort / lever_b
    assert load_hand(placeholder_hand(effort=effort)).flagged_joints() == {"jb"}
    assert load_hand(placeholder_hand(effort=1.0)).flags == ()  # a real finger motor: nothing to say


# ---- inertias ------------------------------------------------------------------------------------------------
def test_a_placeholder_inertia_on_a_small_link_is_flagged_and_a_solid_box_is_not():
    hand = load_hand(placeholder_hand(effort=1.0, inertia=1.0))  # 1 kg·m² on 20 g
    [flag] = [f for f in hand.flags if f.kind == "inertia"]
    assert flag.link == "b" and flag.value == pytest.approx(1.0)
    r = HALF_DIAGONAL  # the box's COM is its centre
    assert flag.limit == pytest.approx(2.0 * 0.02 * r**2, rel=1e-9)
    assert hand.flags_for("b") == (flag,) and hand.flagged_joints() == set()
    assert not [f for f in load_hand(placeholder_hand(effort=1.0)).flags if f.kind == "inertia"]


@pytest.mark.parametrize(
    ("moments", "why"),
    [((1e-6, 1e-6, 3e-6), "triangle"), ((-1e-7, 2e-6, 2e-6), "negative")],
)
def test_inertias_no_body_has_are_flagged(moments, why):
    text = placeholder_hand(effort=1.0)
    ixx, iyy, izz = moments
    text = re.sub(
        r'(<link name="b"><inertial>.*?)<inertia [^>]*/>',
        rf'\1<inertia ixx="{ixx}" ixy="0" ixz="0" iyy="{iyy}" iyz="0" izz="{izz}"/>',
        text,
    )
    flags = [f for f in load_hand(text).flags if f.link == "b"]
    assert [f.kind for f in flags] == ["inertia"] and why in flags[0].message


def test_a_massless_link_with_inertia_is_flagged():
    hand = load_hand(placeholder_hand(effort=1.0, inertia=1e-6, mass=0.0))
    assert [(f.kind, f.link) for f in hand.flags] == [("mass", "b")]


# ---- mimic ranges --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("multiplier", "offset", "lower", "upper", "excess"),
    [(2.0, 0.0, 0.0, 1.5, 0.5), (1.5, 0.0, 0.0, 1.5, None), (-1.0, 1.0, 0.0, 1.0, None), (-1.0, 0.0, -0.6, 0.0, 0.4)],
)
def test_mimic_range_outside_the_coupled_joints_limits(multiplier, offset, lower, upper, excess):
    # ja in [0, 1] maps to [min, max] of {offset, multiplier + offset}
    hand = load_hand(mimic_hand(multiplier, offset, lower=lower, upper=upper))
    flags = [f for f in hand.flags if f.kind == "mimic_range"]
    if excess is None:
        assert flags == []
    else:
        assert [f.joint for f in flags] == ["jb"] and flags[0].value == pytest.approx(excess, abs=1e-12)
        assert hand.flagged_joints("mimic_range") == {"jb"}


# ---- fingers ---------------------------------------------------------------------------------------------------
def test_shadow_style_names():
    hand = load_hand(shadow_hand())
    by_prefix = {f.joints[0][:2].lower(): f.name for f in hand.fingers}
    assert by_prefix == {"ff": "index", "mf": "middle", "rf": "ring", "lf": "little", "th": "thumb"}
    assert hand.thumb == "thumb" and hand.finger("thumb").links[0] == "thbase"


def test_a_one_motor_parallel_gripper_has_two_jaws_with_their_knuckles():
    hand = load_hand(parallel_gripper())
    assert hand.n_act == 1 and sum(not j.actuated for j in hand.joints) == 5
    assert [f.name for f in hand.fingers] == ["left", "right"] and hand.thumb is None
    for side in ("left", "right"):
        jaw = hand.finger(side)
        assert jaw.tip_link == f"{side}_inner_finger_pad" and jaw.linkage_links == (f"{side}_inner_knuckle",)
        owners = {c.finger for c in hand.collisions if c.link.startswith(side)}
        assert owners == {side}  # the knuckle's collision shape belongs to its jaw


def test_odd_names_the_thumb_is_found_from_the_geometry():
    hand = load_hand(odd_names_hand())
    assert len(hand.fingers) == 4 and hand.thumb == "thumb"
    assert hand.finger("thumb").joints == ("12", "13", "14", "15")  # the chain built low and in front
    assert sorted(f.name for f in hand.fingers) == ["finger0", "finger1", "finger2", "thumb"]


def test_hand_toml_thumb_overrides_the_inference():
    hand = load_hand(odd_names_hand(), metadata={"thumb": "finger1"})
    assert hand.thumb == "thumb" and hand.finger("thumb").joints == ("4", "5", "6", "7")
    assert load_hand(odd_names_hand(), metadata={"thumb": ""}).thumb is None
    with pytest.raises(UrdfError, match="finger9.*fingers: finger0, finger1, finger2, finger3"):
        load_hand(odd_names_hand(), metadata={"thumb": "finger9"})


def test_finger_inference_is_one_pass_on_a_deep_tree():
    # a hinge below 3000 fixed links: the old recursive `movable_below` walked the fixed chain again from every
    # link of the path (quadratic) and passed the recursion limit
    n = 3000
    assert n > sys.getrecursionlimit()
    doc = parse_urdf(deep_chain(n))
    fingers, thumb = infer_fingers(doc, {})
    assert [(f.joints, f.tip_link) for f in fingers] == [(("hinge",), "tip")] and thumb is None


# ---- public hands ------------------------------------------------------------------------------------------
def test_allegro_thumb_is_the_chain_of_joints_12_to_15():
    hand = load_hand(public_hand("allegro_right", "allegro_hand_right.urdf"))
    assert len(hand.fingers) == 4 and hand.thumb == "thumb"
    assert hand.finger("thumb").joints == ("joint_12.0", "joint_13.0", "joint_14.0", "joint_15.0")


def _leap_thumb_joints(doc) -> set[str]:
    """From the URDF's own names: the movable joints whose child link is a thumb_* link."""
    return {j.name for j in doc.joints if j.type != "fixed" and j.child.startswith("thumb")}


def test_leap_thumb_by_name_and_by_geometry(tmp_path):
    path = public_hand("leap_right", "leap_hand_right.urdf")
    hand = load_hand(path)
    assert len(hand.fingers) == 4 and hand.thumb == "thumb"
    assert set(hand.finger("thumb").joints) == _leap_thumb_joints(hand.doc) == {"12", "13", "14", "15"}
    # the same hand with every link renamed l<k>: the thumb is still found, from where its base is
    root = ET.parse(path).getroot()
    rename = {link.get("name"): f"l{k}" for k, link in enumerate(root.findall("link"))}
    for link in root.findall("link"):
        link.set("name", rename[link.get("name")])
    for k, joint in enumerate(root.findall("joint")):
        for end in ("parent", "child"):
            joint.find(end).set("link", rename[joint.find(end).get("link")])
        if joint.get("type") == "fixed":
            joint.set("name", f"fixed{k}")  # thumb_tip, index_tip ...: no finger word is left in any name
    anonymous = tmp_path / "leap.urdf"
    anonymous.write_text(ET.tostring(root, encoding="unicode"))
    hand2 = load_hand(anonymous, base_dir=path.parent, mesh_root=path.parent)
    assert hand2.thumb == "thumb" and set(hand2.finger("thumb").joints) == {"12", "13", "14", "15"}


def test_public_hands_flags():
    """Allegro's 10 N·m placeholder pushes at most 139 N at its distal joints' lever: under the 300 N criterion;
    its inertias break the triangle inequality (checked here from the file with numpy). LEAP: nothing."""
    path = public_hand("allegro_right", "allegro_hand_right.urdf")
    hand = load_hand(path)
    assert hand.flagged_joints() == set()
    broken = set()
    for link in ET.parse(path).getroot().findall("link"):
        node = link.find("inertial/inertia")
        if node is None:
            continue
        v = {k: float(node.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        i1, i2, i3 = np.linalg.eigvalsh(
            [[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]]
        )
        if i1 + i2 < i3 * (1 - 1e-3):
            broken.add(link.get("name"))
    triangle = {f.link for f in hand.flags if "triangle" in f.message}
    assert triangle == broken and len(broken) >= 10
    assert load_hand(public_hand("leap_right", "leap_hand_right.urdf")).flags == ()


# ---- ROS package layouts ---------------------------------------------------------------------------------------
def ros_package(root, mesh_ref: str = "package://mypkg/meshes/x.stl", *, manifest: bool = True):
    """root/mypkg/{package.xml, urdf/hand.urdf, meshes/x.stl}; the URDF's palm is the mesh."""
    pkg = root / "mypkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "meshes").mkdir()
    if manifest:
        (pkg / "package.xml").write_text(
            '<?xml version="1.0"?><package format="2"><name>mypkg</name><version>0.1.0</version></package>'
        )
    trimesh.creation.box(extents=(0.04, 0.03, 0.02)).export(pkg / "meshes" / "x.stl")
    urdf = pkg / "urdf" / "hand.urdf"
    urdf.write_text(
        placeholder_hand(effort=1.0).replace(
            '<link name="palm">',
            f'<link name="palm"><collision><geometry><mesh filename="{mesh_ref}"/></geometry></collision>',
            1,
        )
    )
    return urdf


@pytest.mark.parametrize("manifest", [True, False])
def test_package_uri_resolves_in_the_package_root(tmp_path, manifest):
    hand = load_hand(ros_package(tmp_path, manifest=manifest))
    palm = [c for c in hand.collisions if c.link == "palm" and c.kind == "mesh"]
    assert len(palm) == 1 and palm[0].radius == pytest.approx(0.5 * np.linalg.norm([0.04, 0.03, 0.02]), rel=1e-6)


def test_relative_path_inside_the_package_root(tmp_path):
    assert any(c.kind == "mesh" for c in load_hand(ros_package(tmp_path, "../meshes/x.stl")).collisions)


@pytest.mark.parametrize("ref", ["package://mypkg/../outside.stl", "../../outside.stl"])
def test_a_mesh_outside_the_package_root_is_refused(tmp_path, ref):
    trimesh.creation.box(extents=(0.01, 0.01, 0.01)).export(tmp_path / "outside.stl")  # exists, but outside
    with pytest.raises(MeshError, match="leaves the hand's folder"):
        load_hand(ros_package(tmp_path, ref))
