"""Any URDF, not only ours: couplings, capsules, mesh paths, unknown limits, hostile files."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from app.core.errors import MeshError, UrdfError
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from tests.conftest import public_hand

LINK = (
    '<link name="{n}"><inertial><mass value="0.01"/>'
    '<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial>{g}</link>'
)


def robot(body: str) -> str:
    return f'<robot name="t">{body}</robot>'


def joint(name, parent, child, xyz="0 0 0.02", extra="", jtype="revolute", effort="1"):
    limit = f'<limit lower="-1" upper="1.5" effort="{effort}" velocity="1"/>' if jtype != "fixed" else ""
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="{xyz}"/><axis xyz="1 0 0"/>{limit}{extra}</joint>'
    )


def two_fingers(mimic_first: bool) -> str:
    """Finger a's distal joint mimics finger b's proximal joint; with mimic_first, a comes first in the tree."""
    body = "".join(LINK.format(n=n, g="") for n in ("palm", "a1", "a2", "b1", "b2"))
    a = joint("a_prox", "palm", "a1") + joint(
        "a_dist", "a1", "a2", extra='<mimic joint="b_prox" multiplier="0.5" offset="0.1"/>'
    )
    b = joint("b_prox", "palm", "b1", xyz="0.03 0 0.02") + joint("b_dist", "b1", "b2")
    return robot(body + (a + b if mimic_first else b + a))


@pytest.mark.parametrize("mimic_first", [True, False])
def test_mimic_before_or_after_its_source_is_applied(mimic_first):
    hand = load_hand(two_fingers(mimic_first))
    assert set(hand.actuated_names) == {"a_prox", "b_prox", "b_dist"}
    q = hand.q_from_names({"b_prox": 0.8, "a_prox": 0.2})
    values = hand.joint_values(q)
    assert values["a_dist"] == pytest.approx(0.5 * 0.8 + 0.1, abs=1e-15)
    # The coupled link really moves with the source: compare with an uncoupled copy of the file.
    free = load_hand(two_fingers(mimic_first).replace('<mimic joint="b_prox" multiplier="0.5" offset="0.1"/>', ""))
    q_free = free.q_from_names({"b_prox": 0.8, "a_prox": 0.2, "a_dist": 0.5 * 0.8 + 0.1})
    assert np.allclose(kinematics(hand, q).pose("a2"), kinematics(free, q_free).pose("a2"), atol=1e-12)


def test_mimic_chain_and_bad_source():
    body = "".join(LINK.format(n=n, g="") for n in ("p", "x", "y", "z"))
    chain = (
        joint("jx", "p", "x")
        + joint("jy", "x", "y", extra='<mimic joint="jx" multiplier="2" offset="0.1"/>')
        + joint("jz", "y", "z", extra='<mimic joint="jy" multiplier="3" offset="0.2"/>')
    )
    hand = load_hand(robot(body + chain))
    assert hand.actuated_names == ("jx",)
    assert hand.joint_values([0.3])["jz"] == pytest.approx(3 * (2 * 0.3 + 0.1) + 0.2, abs=1e-15)
    broken = chain.replace('joint="jx" multiplier="2"', 'joint="nope" multiplier="2"')
    with pytest.raises(UrdfError, match="nope"):
        load_hand(robot(body + broken))


def test_capsule_collision_is_kept():
    geom = '<collision><geometry><capsule radius="0.008" length="0.04"/></geometry></collision>'
    hand = load_hand(robot(LINK.format(n="p", g="") + LINK.format(n="f", g=geom) + joint("j", "p", "f")))
    (shape,) = hand.collisions
    assert shape.kind == "capsule"
    assert shape.geometry.radius == pytest.approx(0.008)
    assert 2 * shape.geometry.halfLength == pytest.approx(0.04)


def write_cube(path, size=0.02):
    trimesh.creation.box((size, size, size)).export(path)


@pytest.mark.parametrize(
    "filename", ["meshes/cube.stl", "package://myhand/meshes/cube.stl", "package://meshes/cube.stl"]
)
def test_relative_and_package_mesh_paths(tmp_path, filename):
    (tmp_path / "meshes").mkdir()
    write_cube(tmp_path / "meshes" / "cube.stl")
    geom = f'<collision><geometry><mesh filename="{filename}"/></geometry></collision>'
    urdf = tmp_path / "hand.urdf"
    urdf.write_text(robot(LINK.format(n="p", g="") + LINK.format(n="f", g=geom) + joint("j", "p", "f")))
    (shape,) = load_hand(urdf).collisions
    assert shape.kind == "mesh" and shape.geometry.num_points == 8


def test_missing_mesh_names_the_file(tmp_path):
    geom = '<collision><geometry><mesh filename="meshes/gone.stl"/></geometry></collision>'
    urdf = tmp_path / "hand.urdf"
    urdf.write_text(robot(LINK.format(n="p", g="") + LINK.format(n="f", g=geom) + joint("j", "p", "f")))
    with pytest.raises(MeshError, match="gone.stl"):
        load_hand(urdf)


@pytest.mark.parametrize(
    "filename", ["../outside.stl", "/etc/passwd", "package://x/../../outside.stl", "file:///etc/hostname"]
)
def test_mesh_path_escaping_the_folder_is_refused(tmp_path, filename):
    inner = tmp_path / "hand"
    inner.mkdir()
    write_cube(tmp_path / "outside.stl")
    geom = f'<visual><geometry><mesh filename="{filename}"/></geometry></visual>'
    (inner / "hand.urdf").write_text(
        robot(LINK.format(n="p", g="") + LINK.format(n="f", g=geom) + joint("j", "p", "f"))
    )
    with pytest.raises(MeshError, match="leaves the hand's folder"):
        load_hand(inner / "hand.urdf")


def test_zero_effort_is_unknown_not_immobile():
    hand = load_hand(robot(LINK.format(n="p", g="") + LINK.format(n="f", g="") + joint("j", "p", "f", effort="0")))
    assert hand.joint("j").effort_limit is None
    assert math.isnan(hand.torque_limits[0])
    assert any("torque limit unknown" in p for p in hand.problems)


BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
<!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">]>
<robot name="&lol3;"><link name="a"/></robot>"""
EXTERNAL = (
    '<?xml version="1.0"?><!DOCTYPE r [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
    '<robot name="&x;"><link name="a"/></robot>'
)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (b"this is not xml", "not well-formed"),
        ("<robot><link name='a'>", "not well-formed"),
        ("<html/>", "root element must be <robot>"),
        (BILLION_LAUGHS, "DTD / entity"),
        (EXTERNAL, "DTD / entity"),
        (
            robot(LINK.format(n="p", g="") + LINK.format(n="f", g="") + joint("j", "p", "f", xyz="0 nan 0")),
            "non-finite",
        ),
        (
            robot(LINK.format(n="p", g="") + LINK.format(n="f", g="") + joint("j", "p", "f", jtype="floating")),
            "not supported",
        ),
        (robot(LINK.format(n="p", g="") + joint("j", "p", "ghost")), "ghost"),
    ],
)
def test_malformed_or_hostile_files_are_refused(text, message):
    with pytest.raises(UrdfError, match=message):
        load_hand(text)


def test_continuous_joint_becomes_revolute():
    text = robot(LINK.format(n="p", g="") + LINK.format(n="f", g="") + joint("j", "p", "f", jtype="continuous"))
    hand = load_hand(text)
    assert hand.joint("j").lower == pytest.approx(-math.pi) and hand.joint("j").upper == pytest.approx(math.pi)
    assert any("continuous" in p for p in hand.problems)


@pytest.mark.parametrize(
    ("folder", "urdf", "tips"),
    [
        (
            "allegro_right",
            "allegro_hand_right.urdf",
            {"link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"},
        ),
        (
            "leap_right",
            "leap_hand_right.urdf",
            {"thumb_tip_head", "index_tip_head", "middle_tip_head", "ring_tip_head"},
        ),
    ],
)
def test_public_hands_load(folder, urdf, tips):
    hand = load_hand(public_hand(folder, urdf))
    assert hand.n_act == 16 and hand.n_joints == 16
    assert len(hand.fingers) == 4 and {f.tip_link for f in hand.fingers} == tips
    assert all(len(f.joints) == 4 for f in hand.fingers)
    assert np.all(hand.torque_limits > 0)
    assert all(c.kind in ("mesh", "box") for c in hand.collisions) and hand.collisions


def test_a_link_and_a_joint_may_share_a_name():
    geom = '<collision><geometry><sphere radius="0.005"/></geometry></collision>'
    text = robot(LINK.format(n="p", g="") + LINK.format(n="f", g=geom) + joint("f", "p", "f"))
    hand = load_hand(text)
    assert hand.actuated_names == ("f",)
    kin = kinematics(hand, [0.5])
    assert np.allclose(kin.position("f"), [0, 0, 0.02])  # the link's frame, at the joint origin
    assert hand.collisions[0].link == "f"


def _link(name: str) -> str:
    return f'<link name="{name}"><collision><geometry><box size="0.01 0.01 0.01"/></geometry></collision></link>'


def _hinge(name: str, parent: str, child: str) -> str:
    return (
        f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
        '<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
    )


@pytest.mark.timeout(20)  # the cycle used to make hand loading walk up the tree for ever
@pytest.mark.parametrize(
    "cycle",
    [
        [("a", "b", "c"), ("b", "c", "b")],  # a joint whose parent is its own child ('c' under 'b' under 'c')
        [("a", "b", "c"), ("b", "c", "d"), ("c", "d", "b")],  # a longer loop off the root's tree
    ],
)
def test_links_in_a_cycle_off_the_root_are_refused_naming_them(cycle):
    """One root and one parent per link still lets a cycle through when it is not connected to the root."""
    joints = [_hinge("j0", "palm", "finger")] + [_hinge(f"j{name}", parent, child) for name, parent, child in cycle]
    links = {"palm", "finger"} | {end for _, parent, child in cycle for end in (parent, child)}
    text = f'<robot name="loop">{"".join(_link(n) for n in sorted(links))}{"".join(joints)}</robot>'
    lost = sorted({child for _, _, child in cycle})
    with pytest.raises(UrdfError, match=r"not connected to the root link 'palm' \(the joints form a cycle\)") as exc:
        load_hand(text)
    assert all(name in exc.value.message for name in lost)


def _chain_urdf(n: int, fingers: int = 4) -> str:
    """`fingers` serial chains of `n` links each off one palm (boxes, revolute joints)."""
    links, joints = ['<link name="palm"/>'], []
    for f in range(fingers):
        parent = "palm"
        for k in range(n):
            name = f"f{f}_l{k}"
            links.append(
                f'<link name="{name}"><collision><geometry><box size="0.01 0.01 0.01"/></geometry></collision></link>'
            )
            joints.append(
                f'<joint name="f{f}_j{k}" type="revolute"><parent link="{parent}"/><child link="{name}"/>'
                f'<origin xyz="0 {0.02 * f} 0.01"/><axis xyz="1 0 0"/>'
                '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>'
            )
            parent = name
    return '<robot name="chains">' + "".join(links + joints) + "</robot>"


def test_parsing_and_finger_inference_are_linear_in_the_links() -> None:
    """Issue 11: hand loading walked the tree quadratically. Our own part (parse_urdf, finger inference) must
    scale linearly: 4x the links may take at most 8x the time (linear: 4x, quadratic: 16x). Pinocchio's own
    model and geometry building are superlinear (measured: addGeometryObject 0.08 s at 500 objects, 22 s at
    2,000), which is why uploads are capped at HANDBENCH_MAX_LINKS."""
    import time

    from app.core.hand.fingers import infer_fingers
    from app.core.urdf import parse_urdf

    def cost(n: int) -> float:
        text = _chain_urdf(n)
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            fingers, _ = infer_fingers(parse_urdf(text), {})
            times.append(time.perf_counter() - t0)
        assert len(fingers) == 4 and all(len(f.joints) == n for f in fingers)
        return min(times)  # the least disturbed run: a busy machine only adds time (the median of 3 once hit 8.4x)

    small, large = cost(100), cost(400)
    assert large < 8 * small, (small, large)
