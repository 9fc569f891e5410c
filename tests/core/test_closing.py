"""Closing directions: a hand whose fingers flex toward negative angles closes like its mirror image.

The reference is a mirrored copy of the library's tri8: every flexion axis negated and its limits
[l, u] mapped to [−u, −l] (a string transform of the URDF), which is the same mechanism under
q_flexion → −q_flexion. Whatever closing does on tri8 it must do, negated, on the mirror.
"""

from __future__ import annotations

import copy
import re

import numpy as np
import pytest

from app.cli import main
from app.core.closing import closing_directions
from app.core.contact import close_until_contact, detect_contacts, shape_distances
from app.core.defaults import CONTACT_BAND
from app.core.errors import UrdfError
from app.core.hand import load_hand
from app.core.kinematics import kinematics
from app.core.library import get_hand
from app.core.objects import pose_from, primitive
from app.core.presets import grasp_presets
from tests.core.urdf_builders import planar_finger

FLEXION = ("middle_mcp", "middle_ip", "left_mcp", "left_ip", "right_mcp", "right_ip")
SPREADS = ("left_spread", "right_spread")


def mirror_urdf(text: str, joints: tuple[str, ...]) -> str:
    """The URDF with each named revolute joint's axis negated and its limits [l, u] made [−u, −l]."""

    def flip(match: re.Match) -> str:
        block = match.group(0)
        name = re.search(r'name="([^"]+)"', block).group(1)
        if name not in joints:
            return block
        axis = re.search(r'<axis xyz="([^"]+)"', block).group(1)
        negated = " ".join(repr(-float(v) + 0.0) for v in axis.split())
        block = block.replace(f'<axis xyz="{axis}"', f'<axis xyz="{negated}"')
        lo = float(re.search(r'lower="([^"]+)"', block).group(1))
        hi = float(re.search(r'upper="([^"]+)"', block).group(1))
        block = re.sub(r'lower="[^"]+"', f'lower="{-hi!r}"', block)
        return re.sub(r'upper="[^"]+"', f'upper="{-lo!r}"', block)

    out = re.sub(r'<joint name="[^"]+" type="revolute">.*?</joint>', flip, text, flags=re.S)
    assert out.count("<axis") == text.count("<axis") and out != text
    return out


def mirror_q(hand, q: np.ndarray) -> np.ndarray:
    """A tri8 configuration as the mirrored hand holds it (flexion negated, spreads kept)."""
    sign = np.array([-1.0 if n in FLEXION else 1.0 for n in hand.actuated_names])
    return sign * np.asarray(q)


def mirror_metadata(meta: dict) -> dict:
    """tri8's hand.toml with the presets' open poses mirrored."""
    out = copy.deepcopy(meta)
    for p in out["grasp_presets"]:
        p["open_q"] = {k: (-v if k in FLEXION else v) for k, v in p["open_q"].items()}
    return out


@pytest.fixture(scope="module")
def tri8():
    return get_hand("tri8")


def load_mirror(tri8, meta: dict | None = None):
    text = mirror_urdf(tri8.urdf_path.read_text(), FLEXION)
    meta = mirror_metadata(tri8.metadata) if meta is None else meta
    return load_hand(text, metadata=meta, hand_id="tri8_mirror")


@pytest.fixture(scope="module")
def mirrored(tri8):
    return load_mirror(tri8)


def directions(hand) -> dict[str, tuple[int, str]]:
    return {d.joint: (d.direction, d.evidence) for d in closing_directions(hand)}


def test_the_mirror_is_the_same_mechanism(tri8, mirrored) -> None:
    """The reference itself: every fingertip of the mirror at mirror(q) is where tri8's is at q."""
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(tri8.lower, tri8.upper)
        a, b = kinematics(tri8, q), kinematics(mirrored, mirror_q(tri8, q))
        for f in tri8.fingers:
            assert np.allclose(a.tip(f.name), b.tip(f.name), atol=1e-12)


def test_directions_come_from_the_geometry(tri8, mirrored) -> None:
    plain, mirror = directions(tri8), directions(mirrored)
    for name in FLEXION:
        assert plain[name] == (1, "geometry")
        assert mirror[name] == (-1, "geometry")
    for name in SPREADS:  # not flexion: held while closing
        assert plain[name] == mirror[name] == (0, "held")


def contact_set(hand, q, obj):
    return sorted((c.link, *np.round(c.p_world, 6)) for c in detect_contacts(kinematics(hand, q), obj))


def test_closing_the_mirror_gives_the_negated_configuration_and_the_same_contacts(tri8, mirrored) -> None:
    (p,) = grasp_presets(tri8)
    (pm,) = grasp_presets(mirrored)
    obj = p.grasp_object()
    q = close_until_contact(tri8, p.q_open(tri8), obj, fingers=list(p.fingers))
    qm = close_until_contact(mirrored, pm.q_open(mirrored), obj, fingers=list(pm.fingers))
    assert np.allclose(pm.q_open(mirrored), mirror_q(tri8, p.q_open(tri8)))
    assert not np.allclose(q, p.q_open(tri8)), "the original closes"
    assert np.allclose(qm, mirror_q(tri8, q), atol=1e-6)
    contacts = contact_set(tri8, q, obj)
    assert len(contacts) >= 3
    mirror_contacts = contact_set(mirrored, qm, obj)
    assert [c[0] for c in mirror_contacts] == [c[0] for c in contacts]
    assert np.allclose([c[1:] for c in mirror_contacts], [c[1:] for c in contacts], atol=1e-5)


def test_the_mirror_closes_from_a_pre_flexed_pose_instead_of_opening(tri8, mirrored) -> None:
    (p,) = grasp_presets(tri8)
    obj = p.grasp_object()
    q_open = p.q_open(tri8)
    q = close_until_contact(tri8, q_open, obj)
    q_pre = q_open + 0.5 * (q - q_open)  # half way closed: still clear of the object
    assert min(d.distance for d in shape_distances(kinematics(tri8, q_pre), obj)) > CONTACT_BAND
    qm = close_until_contact(mirrored, mirror_q(tri8, q_pre), obj)
    assert np.allclose(qm, mirror_q(tri8, close_until_contact(tri8, q_pre, obj)), atol=1e-6)
    assert np.allclose(qm, mirror_q(tri8, q), atol=0.01)  # the same touch, bisected from another start
    assert len(detect_contacts(kinematics(mirrored, qm), obj)) >= 3


def with_closing(meta: dict, value) -> dict:
    out = copy.deepcopy(meta)
    for j in out["joints"]:
        if j["name"] in FLEXION:
            j["closing"] = value
    return out


def test_hand_toml_overrides_the_geometry_both_ways(tri8, mirrored) -> None:
    stated_plain = load_hand(tri8.urdf_path, metadata=with_closing(tri8.metadata, -1), hand_id="t")
    stated_mirror = load_mirror(tri8, with_closing(mirror_metadata(tri8.metadata), 1))
    for name in FLEXION:
        assert directions(stated_plain)[name] == (-1, "hand.toml")
        assert directions(stated_mirror)[name] == (1, "hand.toml")
    # and closing follows the statement: from the open pose the stated hands move their flexion joints the
    # stated way (away from the object, so to their limits), the unstated ones the geometric way
    (p,) = grasp_presets(tri8)
    obj = p.grasp_object()
    rows = [tri8.actuated_names.index(n) for n in FLEXION]
    q0 = p.q_open(tri8)
    q_plain = close_until_contact(stated_plain, q0, obj)
    assert np.all(q_plain[rows] <= q0[rows]) and np.allclose(q_plain[rows], stated_plain.lower[rows])
    q0m = mirror_q(tri8, q0)
    q_mirror = close_until_contact(stated_mirror, q0m, obj)
    assert np.allclose(q_mirror[rows], stated_mirror.upper[rows])


@pytest.mark.parametrize("value", [0, 2, "up", True, 1.5])
def test_a_bad_closing_value_is_refused_naming_the_joint(tri8, value) -> None:
    meta = copy.deepcopy(tri8.metadata)
    meta["joints"][0]["closing"] = value
    name = meta["joints"][0]["name"]
    with pytest.raises(UrdfError, match=f"joint '{name}': closing must be 1 or -1"):
        load_hand(tri8.urdf_path, metadata=meta, hand_id="t")


def test_closing_on_a_coupled_joint_is_refused() -> None:
    from tests.workbench.tinyhands import metadata, urdf_text

    meta = metadata("tiny3", 3) | {"joints": [{"name": "f0_dist", "closing": 1}]}
    with pytest.raises(UrdfError, match="joint 'f0_dist': closing is stated on actuated joints only"):
        load_hand(urdf_text("tiny3", 3), metadata=meta)


def test_an_ambiguous_joint_is_closed_the_way_that_reaches_the_object() -> None:
    """A lone planar finger on [−3.1, 3.1]: no other fingertip to aim at, a symmetric range — ambiguous.
    With the object on its negative side, closing must swing it that way (mirror of test_contact's case)."""
    finger = load_hand(planar_finger([0.055, 0.035], [0.03, 0.02]))
    assert {d.evidence for d in closing_directions(finger)} == {"ambiguous"}
    obj = primitive("sphere", (0.015,), mass=0.05, pose=pose_from((0.045, -0.035, 0.0)))
    q = close_until_contact(finger, [0.0, 0.0], obj)
    q_up = close_until_contact(
        finger, [0.0, 0.0], primitive("sphere", (0.015,), mass=0.05, pose=pose_from((0.045, 0.035, 0.0)))
    )
    assert q[0] < -0.1 and np.allclose(q, -q_up, atol=1e-6)  # the mirror image of the +y case
    assert min(d.distance for d in shape_distances(kinematics(finger, q), obj)) >= 0.0
    assert len(detect_contacts(kinematics(finger, q), obj)) >= 1


def test_check_prints_the_closing_directions(tri8, tmp_path, capsys) -> None:
    path = tmp_path / "mirror.urdf"
    path.write_text(mirror_urdf(tri8.urdf_path.read_text(), FLEXION))
    assert main(["check", str(path)]) == 0
    mirror = capsys.readouterr().out
    assert main(["check", str(tri8.urdf_path)]) == 0
    plain = capsys.readouterr().out
    assert "closing directions" in mirror and "closing directions" in plain
    for name in FLEXION:
        assert re.search(rf"^  {name}\s+-1  geometry", mirror, re.M), mirror
        assert re.search(rf"^  {name}\s+\+1  geometry", plain, re.M), plain
    for name in SPREADS:
        assert re.search(rf"^  {name}\s+0  held", mirror, re.M)


def test_check_reads_the_hand_toml_beside_the_urdf(tri8, tmp_path, capsys) -> None:
    """`handbench check` reads a hand.toml beside the URDF as an upload would: a stated closing shows."""
    (tmp_path / "mirror.urdf").write_text(mirror_urdf(tri8.urdf_path.read_text(), FLEXION))
    (tmp_path / "hand.toml").write_text("".join(f'[[joints]]\nname = "{n}"\nclosing = 1\n\n' for n in FLEXION))
    assert main(["check", str(tmp_path / "mirror.urdf")]) == 0
    out = capsys.readouterr().out
    for name in FLEXION:
        assert re.search(rf"^  {name}\s+\+1  hand.toml", out, re.M), out
    assert f"hand.toml: {tmp_path / 'hand.toml'}" in out
