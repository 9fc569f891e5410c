"""The hand library in hands/: generated files are current, load in pinocchio and yourdfpy, follow the
documents' kinematics, and their hand.toml metadata names only things that exist.

Document formulas are written out here independently of hands/generate.py (lengths in mm from the
documents, converted once), so a slip in the generator shows up as a mismatch, not as agreement.
"""

from __future__ import annotations

import math
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin
import pytest
import yourdfpy

from tests.core.test_documents import planar_jacobian_002

ROOT = Path(__file__).resolve().parents[2]
HANDS = ROOT / "hands"
IDS = ["tri8", "quad4", "tri9", "linkage3", "dhmn5"]
DEG = math.pi / 180
MM = 1e-3
TOL = 1e-9  # m, D-H fingertip frames
N_RANDOM = 50

# --------------------------------------------------------------------------- helpers


def rz(a):
    c, s = math.cos(a), math.sin(a)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    return T


def rx(a):
    c, s = math.cos(a), math.sin(a)
    T = np.eye(4)
    T[1:3, 1:3] = [[c, -s], [s, c]]
    return T


def tx(a):
    T = np.eye(4)
    T[0, 3] = a
    return T


def chain(*Ts):
    out = np.eye(4)
    for T in Ts:
        out = out @ T
    return out


def meta(hid):
    return tomllib.loads((HANDS / hid / "hand.toml").read_text(encoding="utf-8"))


def urdf_path(hid):
    return HANDS / hid / f"{hid}.urdf"


def xml_joints(hid):
    root = ET.parse(urdf_path(hid)).getroot()
    return root, root.findall("joint")


class Hand:
    """pinocchio model (mimic joints as ordinary joints) + helpers to pose it by joint name."""

    def __init__(self, hid):
        self.id = hid
        self.meta = meta(hid)
        self.model = pin.buildModelFromUrdf(str(urdf_path(hid)))
        self.data = self.model.createData()
        _, joints = xml_joints(hid)
        self.mimic = {}
        self.limits = {}
        for j in joints:
            if j.get("type") == "revolute":
                lim = j.find("limit")
                self.limits[j.get("name")] = (float(lim.get("lower")), float(lim.get("upper")))
                m = j.find("mimic")
                if m is not None:
                    self.mimic[j.get("name")] = (m.get("joint"), float(m.get("multiplier")), float(m.get("offset")))
        self.independent = [n for n in self.limits if n not in self.mimic]

    def q(self, values: dict) -> np.ndarray:
        full = {n: values.get(n, 0.0) for n in self.independent}
        for n, (src, mult, off) in self.mimic.items():
            full[n] = mult * full[src] + off
        q = pin.neutral(self.model)
        for n, v in full.items():
            q[self.model.joints[self.model.getJointId(n)].idx_q] = v
        return q

    def random(self, rng) -> dict:
        return {n: rng.uniform(*self.limits[n]) for n in self.independent}

    def fk(self, values: dict):
        pin.framesForwardKinematics(self.model, self.data, self.q(values))

    def T(self, frame: str) -> np.ndarray:
        return self.data.oMf[self.model.getFrameId(frame)].homogeneous

    def T_rel(self, a: str, b: str) -> np.ndarray:
        return np.linalg.inv(self.T(a)) @ self.T(b)


@pytest.fixture(scope="module", params=IDS)
def hand(request):
    return Hand(request.param)


def _generate(out: Path) -> None:
    """Run the generator as users do (`python hands/generate.py OUT`)."""
    subprocess.run([sys.executable, str(HANDS / "generate.py"), str(out)], check=True, capture_output=True)


# --------------------------------------------------------------------------- (a) generated files are current


def test_generated_files_match_committed(tmp_path):
    _generate(tmp_path)
    for hid in IDS:
        for name in (f"{hid}.urdf", "hand.toml", "README.md"):
            fresh = (tmp_path / hid / name).read_text(encoding="utf-8")
            committed = (HANDS / hid / name).read_text(encoding="utf-8")
            assert fresh == committed, f"hands/{hid}/{name} is stale: run `python hands/generate.py`"


def test_generator_is_deterministic(tmp_path):
    _generate(tmp_path / "a")
    _generate(tmp_path / "b")
    for hid in IDS:
        for name in (f"{hid}.urdf", "hand.toml", "README.md"):
            assert (tmp_path / "a" / hid / name).read_bytes() == (tmp_path / "b" / hid / name).read_bytes()


def test_every_hand_folder_has_its_builder():
    """Discovery is by folder: the folders with a build.py are exactly the library's hands, and each builds its id."""
    from hands.generate import builders

    with_toml = {p.parent.name for p in HANDS.glob("*/hand.toml")}
    found = builders()
    assert set(found) == with_toml == set(IDS)
    assert {hid: found[hid]().id for hid in IDS} == {hid: hid for hid in IDS}


def test_generator_rejects_a_builder_whose_id_is_not_its_folder(tmp_path):
    from hands.generate import generate

    folder = tmp_path / "hands" / "alpha"
    folder.mkdir(parents=True)
    (folder / "build.py").write_text(
        "from hands._build import Hand\n\ndef build():\n    return Hand('beta', 'B', 'none.txt', 'a hand')\n"
    )
    with pytest.raises(ValueError, match="alpha/build.py builds hand 'beta'"):
        generate(tmp_path / "out", tmp_path / "hands")
    assert not (tmp_path / "out").exists()


def _as_toml_data(row) -> dict:
    """A spec dataclass as tomllib would read it back: None fields left out, tuples as lists."""
    from dataclasses import fields, is_dataclass

    def plain(v):
        if is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in fields(v) if getattr(v, f.name) is not None}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return plain(row)


def _close(a, b, path="") -> None:
    """Equal structure; floats equal to the 12 significant digits the files keep."""
    if isinstance(a, dict):
        assert set(a) == set(b), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-11, abs=1e-12), path
    else:
        assert a == b, path


@pytest.mark.parametrize("hid", IDS)
def test_hand_toml_reads_back_as_its_typed_spec(hid):
    """tomllib (an independent parser) reads each written hand.toml back as the builder's typed spec."""
    from hands._build import toml_text
    from hands.generate import builders

    spec = builders()[hid]().spec()
    parsed = tomllib.loads(toml_text(spec))
    expected = {k: v for k, v in _as_toml_data(spec).items() if v not in ([], {})}  # empty tables are not written
    _close(parsed, expected)
    assert parsed["counts"]["joints"] == len(parsed["joints"])


# --------------------------------------------------------------------------- (b) URDF rules and counts


EXPECTED_COUNTS = {  # movable joints, independent coordinates, motors — from the documents
    "tri8": (8, 8, 8),
    "quad4": (13, 9, 9),
    "tri9": (10, 10, 10),
    "linkage3": (11, 10, 4),
    "dhmn5": (20, 20, 20),
}


def test_counts(hand):
    joints, actuated, actuators = EXPECTED_COUNTS[hand.id]
    c = hand.meta["counts"]
    assert (c["joints"], c["actuated"], c["actuators"]) == (joints, actuated, actuators)
    assert hand.model.nq == joints  # mimic joints are ordinary joints without mimic=True
    reduced = pin.buildModelFromUrdf(str(urdf_path(hand.id)), True)
    assert reduced.nq == actuated
    u = yourdfpy.URDF.load(str(urdf_path(hand.id)))
    assert len(u.actuated_joint_names) == actuated
    assert sum(1 for j in u.robot.joints if j.type != "fixed") == joints
    assert len(hand.meta["joints"]) == joints
    assert len(hand.meta["actuators"]) == actuators


def test_urdf_rules(hand):
    root, joints = xml_joints(hand.id)
    assert root.get("name") == hand.id
    names = {lk.get("name") for lk in root.findall("link")}
    children = {j.find("child").get("link") for j in joints}
    roots = names - children
    assert roots == {"base"}, f"root link must be the hand base, got {roots}"
    toml_joints = {j["name"]: j for j in hand.meta["joints"]}
    for j in joints:
        assert j.get("type") in ("revolute", "fixed"), j.get("name")
        if j.get("type") != "revolute":
            continue
        lim = j.find("limit")
        assert lim is not None
        lo, hi, eff, vel = (float(lim.get(k)) for k in ("lower", "upper", "effort", "velocity"))
        assert -math.pi - 1e-12 <= lo < hi <= math.pi + 1e-12
        assert eff > 0 and vel > 0
        tj = toml_joints[j.get("name")]
        if "torque_limit" in tj:
            assert eff == pytest.approx(tj["torque_limit"], abs=0)
        mim = j.find("mimic")
        assert (mim is not None) == (tj["drive"] == "coupled"), j.get("name")
        if mim is not None:  # the mimic's range is the image of its source's
            src = hand.limits[mim.get("joint")]
            m, o = float(mim.get("multiplier")), float(mim.get("offset"))
            img = sorted((m * src[0] + o, m * src[1] + o))
            assert (lo, hi) == pytest.approx(tuple(img), abs=1e-12)
    for lk in root.findall("link"):
        for tag in ("visual", "collision"):
            for el in lk.findall(tag):
                g = el.find("geometry")
                assert [c.tag for c in g] in (["box"], ["cylinder"], ["sphere"]), lk.get("name")
        for v in lk.findall("visual"):
            mat = v.find("material")
            assert mat is not None and mat.find("color") is not None, lk.get("name")


def test_moving_links_have_inertia(hand):
    root, joints = xml_joints(hand.id)
    links = {lk.get("name"): lk for lk in root.findall("link")}
    for j in joints:
        if j.get("type") != "revolute":
            continue
        lk = links[j.find("child").get("link")]
        ine = lk.find("inertial")
        assert ine is not None, lk.get("name")
        m = float(ine.find("mass").get("value"))
        assert 0.001 <= m <= 1.0, (lk.get("name"), m)  # plausible part masses, kg
        a = ine.find("inertia")
        I = np.array(
            [[float(a.get(f"i{r}{c}" if f"i{r}{c}" in a.attrib else f"i{c}{r}")) for c in "xyz"] for r in "xyz"]
        )
        ev = np.linalg.eigvalsh(I)
        assert ev.min() > 0
        assert ev[0] + ev[1] >= ev[2] * (1 - 1e-9)  # triangle inequality


def test_colours_tell_parts_apart(hand):
    root, _ = xml_joints(hand.id)
    links = {lk.get("name"): lk for lk in root.findall("link")}

    def colours(link):
        return {v.find("material/color").get("rgba") for v in links[link].findall("visual")}

    palm = colours("palm")
    seen = set()
    for f in hand.meta["fingers"]:
        fc = [colours(lk) for lk in f["links"]]
        for c in fc:
            assert not (c & palm), f["name"]
        phal = [sorted(c) for c in fc]
        assert len({tuple(c) for c in phal}) == len(phal), f"{f['name']}: phalanges share a colour"
        allc = set().union(*fc)
        assert not (allc & seen), f"{f['name']} shares colours with another finger"
        seen |= allc


# --------------------------------------------------------------------------- (b) joint ranges vs the documents


def _rng(lo, hi):
    return (lo * DEG, hi * DEG)


def test_ranges_follow_documents(hand):
    L = hand.limits
    if hand.id == "tri8":  # 000: A in [-30, 0], B in [30, 60] operational; mechanical limits wider
        for f in ("middle", "left", "right"):
            lo, hi = L[f"{f}_mcp"]
            assert lo < -30 * DEG and hi > 0
            lo, hi = L[f"{f}_ip"]
            assert lo < 30 * DEG and hi > 60 * DEG
        for f in ("left", "right"):
            lo, hi = L[f"{f}_spread"]
            assert lo <= 0 <= 60 * DEG <= hi
    elif hand.id == "quad4":  # 001 gives no ranges; DIP = PIP
        for f in ("thumb", "index", "middle", "ring"):
            assert L[f"{f}_dip"] == L[f"{f}_pip"]
            assert L[f"{f}_mcp"][0] <= 0 < 80 * DEG < L[f"{f}_mcp"][1]
    elif hand.id == "tri9":  # 002 Table 1: 0-90 deg; wrist 360 deg
        for f in ("thumb", "index", "middle"):
            for j in ("mcp", "pip", "dip"):
                assert L[f"{f}_{j}"] == pytest.approx(_rng(0, 90), abs=1e-12)
        assert L["wrist"] == pytest.approx((-math.pi, math.pi), abs=1e-11)
    elif hand.id == "linkage3":  # 003: 70 <= theta1 <= 120, 0 <= theta2, theta3 <= 90
        for f in ("thumb", "left", "right"):
            assert L[f"{f}_theta1"] == pytest.approx(_rng(70, 120), abs=1e-12)
            assert L[f"{f}_theta2"] == pytest.approx(_rng(0, 90), abs=1e-12)
            assert L[f"{f}_theta3"] == pytest.approx(_rng(0, 90), abs=1e-12)
        assert hand.mimic["palm_right"] == ("palm_left", -1.0, 0.0)
    elif hand.id == "dhmn5":  # 004: CMC -20..20, MP/PIP/DIP 0..90
        for f in ("thumb", "index", "middle", "ring", "little"):
            assert L[f"{f}_cmc"] == pytest.approx(_rng(-20, 20), abs=1e-12)
            for j in ("mp", "pip", "dip"):
                assert L[f"{f}_{j}"] == pytest.approx(_rng(0, 90), abs=1e-12)


def test_torque_limits_cover_documents(hand):
    tl = {j["name"]: j.get("torque_limit") for j in hand.meta["joints"]}
    if hand.id == "tri8":  # 000: grasp forces ~0.6 N at ~0.09 m; dynamic torque peak 11.23 mN·m
        for f in ("middle", "left", "right"):
            assert tl[f"{f}_mcp"] >= 0.6 * 0.09
            assert tl[f"{f}_ip"] >= 0.6 * 0.035
            assert tl[f"{f}_mcp"] < 1.0  # Maxon-sized, not industrial
    elif hand.id == "quad4":  # 001 STEP torques: thumb 700 and 300 N·mm, fingers 200 and 70 N·mm
        assert tl["thumb_mcp"] >= 0.7 and tl["thumb_pip"] >= 0.3 and tl["thumb_abd"] >= 0.7
        for f in ("index", "middle", "ring"):
            assert tl[f"{f}_mcp"] >= 0.2 and tl[f"{f}_pip"] >= 0.07
            assert tl.get(f"{f}_dip") is None
    elif hand.id == "linkage3":  # 003: T_o1p1 = 1000 N·mm
        for f in ("thumb", "left", "right"):
            assert tl[f"{f}_theta1"] == pytest.approx(1.0)
            assert tl.get(f"{f}_theta2") is None and tl.get(f"{f}_theta3") is None


# --------------------------------------------------------------------------- (b) fingertip frames vs the documents


def _check_finger(hand, finger, formula, rng, extra=None):
    for _ in range(N_RANDOM):
        v = hand.random(rng)
        hand.fk(v)
        T = hand.T_rel(f"{finger}_base", f"{finger}_tip")
        full = {n: v.get(n, 0.0) for n in hand.limits}
        for n, (src, m, o) in hand.mimic.items():
            full[n] = m * v[src] + o
        T_doc = formula(full)
        assert np.abs(T[:3, 3] - T_doc[:3, 3]).max() < TOL, (finger, v)
        assert np.abs(T[:3, :3] - T_doc[:3, :3]).max() < 1e-9, (finger, v)
        if extra:
            extra(full, T)


def test_tri8_planar_model_000():
    """000: x = l1 cA + l2 c(A+B), y = l1 sA + l2 s(A+B) with A = <f>_mcp, B = <f>_ip; l1 = 55, l2 = 35 mm."""
    hand, rng = Hand("tri8"), np.random.default_rng(0)
    l1, l2 = 55 * MM, 35 * MM
    for f in ("middle", "left", "right"):

        def formula(q, f=f):
            return chain(rz(q[f"{f}_mcp"]), tx(l1), rz(q[f"{f}_ip"]), tx(l2))

        def printed(q, T, f=f):
            A, B = q[f"{f}_mcp"], q[f"{f}_ip"]
            assert T[0, 3] == pytest.approx(l1 * math.cos(A) + l2 * math.cos(A + B), abs=TOL)
            assert T[1, 3] == pytest.approx(l1 * math.sin(A) + l2 * math.sin(A + B), abs=TOL)
            # 000's (J^T)^-1 is the inverse transpose of this model's Jacobian
            J = np.array(
                [
                    [-l1 * math.sin(A) - l2 * math.sin(A + B), -l2 * math.sin(A + B)],
                    [l1 * math.cos(A) + l2 * math.cos(A + B), l2 * math.cos(A + B)],
                ]
            )
            c1, s1, c12, s12 = math.cos(A), math.sin(A), math.cos(A + B), math.sin(A + B)
            inv = np.array([[l2 * c12, -l1 * c1 - l2 * c12], [l2 * s12, -l1 * s1 - l2 * s12]]) / (l1 * l2 * math.sin(B))
            assert np.allclose(inv @ J.T, np.eye(2), atol=1e-9)

        _check_finger(hand, f, formula, rng, printed)


def _thumb_dh_001(q, L1, L2, L3):
    t1, t2, t3, t4 = q["thumb_abd"], q["thumb_mcp"], q["thumb_pip"], q["thumb_dip"]
    return chain(rz(t1), rx(math.pi / 2), rz(t2), tx(L1), rz(t3), tx(L2), rz(t4), tx(L3))


def _thumb_printed_001(q, L1, L2, L3):
    t1, t2, t3, t4 = q["thumb_abd"], q["thumb_mcp"], q["thumb_pip"], q["thumb_dip"]
    c1, s1 = math.cos(t1), math.sin(t1)
    c234, s234 = math.cos(t2 + t3 + t4), math.sin(t2 + t3 + t4)
    c23, s23, c2, s2 = math.cos(t2 + t3), math.sin(t2 + t3), math.cos(t2), math.sin(t2)
    R = np.array([[c1 * c234, -c1 * s234, s1], [s1 * c234, -s1 * s234, -c1], [s234, c234, 0.0]])
    P = np.array(
        [
            L3 * c1 * c234 + L2 * c1 * c23 + L1 * c1 * c2,
            L3 * s1 * c234 + L2 * s1 * c23 + L1 * s1 * c2,
            L3 * s234 + L2 * s23 + L1 * s2,
        ]
    )
    return R, P


def _quad4_thumb_lengths():
    a = meta("quad4")["extra"]["thumb_dh_001"]["a"]
    return a[1], a[2], a[3]


def test_quad4_thumb_dh_001():
    """001's thumb: standard D-H, reproduces the printed 0_4R and 0_4P; theta4 = theta3."""
    hand, rng = Hand("quad4"), np.random.default_rng(1)
    L1, L2, L3 = _quad4_thumb_lengths()
    assert 0.02 < L3 < L2 < L1 < 0.06  # human-like: proximal > medial > distal

    def printed(q, T):
        R, P = _thumb_printed_001(q, L1, L2, L3)
        assert np.abs(T[:3, 3] - P).max() < TOL
        assert np.abs(T[:3, :3] - R).max() < 1e-9
        assert q["thumb_dip"] == q["thumb_pip"]

    _check_finger(hand, "thumb", lambda q: _thumb_dh_001(q, L1, L2, L3), rng, printed)


def test_quad4_modified_dh_reading_does_not_give_001_matrices():
    """001's table headings say a_{i-1}, alpha_{i-1} (modified D-H); that reading disagrees with its matrices."""
    L1, L2, L3 = _quad4_thumb_lengths()
    rng = np.random.default_rng(2)
    worst_std, best_mod = 0.0, np.inf
    for _ in range(N_RANDOM):
        t1, t2, t3 = rng.uniform(-1, 1, 3)
        q = {"thumb_abd": t1, "thumb_mcp": t2, "thumb_pip": t3, "thumb_dip": t3}
        R, P = _thumb_printed_001(q, L1, L2, L3)
        std = _thumb_dh_001(q, L1, L2, L3)
        # modified D-H, rows (a_{i-1}, alpha_{i-1}) = (0, pi/2), (L1, 0), (L2, 0), (L3, 0)
        mod = chain(rx(math.pi / 2), rz(t1), tx(L1), rz(t2), tx(L2), rz(t3), tx(L3), rz(t3))
        worst_std = max(worst_std, np.abs(std[:3, 3] - P).max(), np.abs(std[:3, :3] - R).max())
        best_mod = min(best_mod, np.abs(mod[:3, 3] - P).max())
    assert worst_std < 1e-12
    assert best_mod > 1e-3  # never within a millimetre


def test_quad4_fingers_planar():
    hand, rng = Hand("quad4"), np.random.default_rng(3)
    m = meta("quad4")
    for f in ("index", "middle", "ring"):
        lengths = [float(x) for x in _finger_lengths(m, f)]

        def formula(q, f=f, L=lengths):
            return chain(rz(q[f"{f}_mcp"]), tx(L[0]), rz(q[f"{f}_pip"]), tx(L[1]), rz(q[f"{f}_dip"]), tx(L[2]))

        _check_finger(hand, f, formula, rng, lambda q, T, f=f: _eq(q[f"{f}_dip"], q[f"{f}_pip"]))


def _eq(a, b):
    assert a == b


def _finger_lengths(m, finger):
    """Phalanx lengths from the URDF joint origins (the documents give none for quad4's fingers)."""
    root, joints = xml_joints(m["id"])
    by_parent = {j.find("parent").get("link"): j for j in joints}
    f = next(x for x in m["fingers"] if x["name"] == finger)
    out = []
    for lk in f["links"]:
        j = by_parent[lk]
        out.append(float(j.find("origin").get("xyz").split()[0]))
    return out


def test_tri9_planar_model_002():
    """002: planar three-link finger, l = 60, 45, 35 mm; its printed Jacobian is this model's."""
    hand, rng = Hand("tri9"), np.random.default_rng(4)
    l1, l2, l3 = 60 * MM, 45 * MM, 35 * MM
    for f in ("thumb", "index", "middle"):

        def formula(q, f=f):
            return chain(rz(q[f"{f}_mcp"]), tx(l1), rz(q[f"{f}_pip"]), tx(l2), rz(q[f"{f}_dip"]), tx(l3))

        def jac(q, T, f=f):
            J002 = planar_jacobian_002(l1, l2, l3, q[f"{f}_mcp"], q[f"{f}_pip"], q[f"{f}_dip"])
            hand.fk(q)
            fid = hand.model.getFrameId(f"{f}_tip")
            qv = hand.q(q)
            J = pin.computeFrameJacobian(hand.model, hand.data, qv, fid, pin.LOCAL_WORLD_ALIGNED)
            R_wb = hand.T(f"{f}_base")[:3, :3]
            cols = [hand.model.joints[hand.model.getJointId(f"{f}_{j}")].idx_v for j in ("mcp", "pip", "dip")]
            Jb = R_wb.T @ J[:3, cols]
            assert np.allclose(Jb[:2], J002, atol=1e-12)

        _check_finger(hand, f, formula, rng, jac)


def test_linkage3_theta1_from_palm_plane_003():
    """003: theta1 measured from the palm plane (90 deg = perpendicular); l = 45, 30, 24 mm."""
    hand, rng = Hand("linkage3"), np.random.default_rng(5)
    l1, l2, l3 = 45 * MM, 30 * MM, 24 * MM
    for f in ("thumb", "left", "right"):

        def formula(q, f=f):
            return chain(rz(q[f"{f}_theta1"]), tx(l1), rz(q[f"{f}_theta2"]), tx(l2), rz(q[f"{f}_theta3"]), tx(l3))

        _check_finger(hand, f, formula, rng)
        # theta1 = 90 deg, theta2 = theta3 = 0: the finger stands perpendicular to the palm (+z)
        hand.fk({f"{f}_theta1": 90 * DEG, "palm_left": 0.3})
        d = hand.T(f"{f}_tip")[:3, 3] - hand.T(f"{f}_base")[:3, 3]
        assert d == pytest.approx([0, 0, 99 * MM], abs=1e-12)
        # theta1 = 70 deg leans outward (away from the hand axis), 120 deg over the palm
        for ang, sign in ((70, 1), (120, -1)):
            hand.fk({f"{f}_theta1": ang * DEG, "palm_left": 0.0})
            base, tip = hand.T(f"{f}_base")[:3, 3], hand.T(f"{f}_tip")[:3, 3]
            out = np.array([base[0], 0.0]) / abs(base[0])
            assert sign * (tip[:2] - base[:2]) @ out > 0.02


def test_linkage3_turntables_turn_oppositely():
    hand = Hand("linkage3")
    for a in (0.0, 0.5, 60 * DEG, 90 * DEG):
        hand.fk({"palm_left": a, "left_theta1": 100 * DEG, "right_theta1": 100 * DEG})
        tl = hand.T("left_tip")[:3, 3]
        tr = hand.T("right_tip")[:3, 3]
        assert tl[0] == pytest.approx(tr[0], abs=1e-12) and tl[1] == pytest.approx(-tr[1], abs=1e-12)


def test_linkage3_extra_003():
    x = meta("linkage3")["extra"]
    fb = x["four_bar_003"]
    assert [fb[k] for k in ("a1", "b1", "c1", "a2", "b2", "c2")] == pytest.approx(
        [0.03292, 0.04057, 0.01782, 0.03014, 0.03681, 0.01314], abs=1e-12
    )
    runs, bounds = x["four_bar_runs_003"], x["four_bar_bounds_003"]
    for k in ("a1", "b1", "c1", "a2", "b2", "c2"):
        assert np.mean(runs[k]) == pytest.approx(fb[k], abs=0.006e-3)  # Table 2 averages, 0.01 mm rounding
        assert all(bounds[k][0] <= v <= bounds[k][1] for v in runs[k] + [fb[k]])
    assert [x["springs_003"][k] for k in ("spring1", "spring2", "spring3")] == pytest.approx([1000, 700, 1200])
    case = x["analysis_case_003"]
    assert (case["k1"], case["k2"], case["k3"]) == pytest.approx((0.0225, 0.015, 0.012))
    assert (case["theta2"], case["theta3"]) == pytest.approx((45 * DEG, 40 * DEG))
    assert x["drive_003"]["T_o1p1"] == pytest.approx(1.0)


def test_dhmn5_dh_004():
    """004: T = Rz(t1) Tx(a1) Rx(pi/2) Rz(t2) Tx(a2) Rz(t3) Tx(a3) Rz(t4) Tx(a4), a = 58, 58, 58, 42 mm."""
    hand, rng = Hand("dhmn5"), np.random.default_rng(6)
    a1, a2, a3, a4 = 58 * MM, 58 * MM, 58 * MM, 42 * MM
    for f in ("thumb", "index", "middle", "ring", "little"):

        def formula(q, f=f):
            return chain(
                rz(q[f"{f}_cmc"]),
                tx(a1),
                rx(math.pi / 2),
                rz(q[f"{f}_mp"]),
                tx(a2),
                rz(q[f"{f}_pip"]),
                tx(a3),
                rz(q[f"{f}_dip"]),
                tx(a4),
            )

        def printed(q, T, f=f):
            t1, t2, t3, t4 = (q[f"{f}_{j}"] for j in ("cmc", "mp", "pip", "dip"))
            r = a4 * math.cos(t2 + t3 + t4) + a3 * math.cos(t2 + t3) + a2 * math.cos(t2) + a1
            p = [
                r * math.cos(t1),
                r * math.sin(t1),
                a4 * math.sin(t2 + t3 + t4) + a3 * math.sin(t2 + t3) + a2 * math.sin(t2),
            ]
            assert np.abs(T[:3, 3] - p).max() < TOL

        _check_finger(hand, f, formula, rng, printed)


def test_dhmn5_sensors():
    m = meta("dhmn5")
    hand = Hand("dhmn5")
    sensors = m["sensors"]
    assert len(sensors) == 20
    segs = {s["link"] for s in sensors}
    assert segs == {
        f"{f}_{s}"
        for f in ("thumb", "index", "middle", "ring", "little")
        for s in ("metacarpal", "proximal", "medial", "distal")
    }
    hand.fk(hand.random(np.random.default_rng(7)))
    for s in sensors:
        T = hand.T_rel(s["link"], s["name"])
        assert T[:3, 3] == pytest.approx(s["xyz"], abs=1e-12)
        R = pin.rpy.rpyToMatrix(*s["rpy"])
        assert T[:3, :3] == pytest.approx(R, abs=1e-12)
    assert set(m["extra"]["sensor_index"].values()) == {s["name"] for s in sensors}


# --------------------------------------------------------------------------- conventions


def test_open_hand_extends_along_z(hand):
    """With every joint at zero (or the lower limit where zero is outside), fingertips are above the base."""
    v = {n: min(max(0.0, lo), hi) for n, (lo, hi) in hand.limits.items() if n in hand.independent}
    if hand.id == "linkage3":
        v.update({f"{f}_theta1": 90 * DEG for f in ("thumb", "left", "right")})
    hand.fk(v)
    for f in hand.meta["fingers"]:
        tip, base = hand.T(f["tip_link"])[:3, 3], hand.T(f"{f['name']}_base")[:3, 3]
        assert tip[2] > base[2] + 0.02, f["name"]


def test_positive_flexion_closes(hand):
    """Flexing a finger's joints moves its tip toward the grasp region (x > 0 side, or toward the hand axis)."""
    anthropomorphic = hand.id in ("quad4", "dhmn5")
    for f in hand.meta["fingers"]:
        flex = [j for j in f["joints"] if j in hand.independent and _is_flexion(j)]
        v0 = {n: min(max(0.0, lo), hi) for n, (lo, hi) in hand.limits.items() if n in hand.independent}
        if hand.id == "linkage3":
            v0.update({j: 90 * DEG for j in hand.independent if j.endswith("theta1")})
        hand.fk(v0)
        p0 = hand.T(f["tip_link"])[:3, 3].copy()
        v1 = dict(v0)
        for j in flex:
            v1[j] = v0[j] + 20 * DEG
        hand.fk(v1)
        p1 = hand.T(f["tip_link"])[:3, 3]
        if anthropomorphic and f["name"] != "thumb":
            assert p1[0] > p0[0] + 0.01, f["name"]
        elif not anthropomorphic:
            assert np.linalg.norm(p1[:2]) < np.linalg.norm(p0[:2]) or p1[2] < p0[2], f["name"]


def _is_flexion(joint: str) -> bool:
    return not any(joint.endswith(s) for s in ("_spread", "_abd", "_cmc")) and not joint.startswith(("palm_", "wrist"))


# --------------------------------------------------------------------------- (c) hand.toml


def test_toml_names_exist(hand):
    m = hand.meta
    root, joints = xml_joints(hand.id)
    links = {lk.get("name") for lk in root.findall("link")}
    movable = [j.get("name") for j in joints if j.get("type") == "revolute"]
    child_of = {j.get("name"): j.find("child").get("link") for j in joints}
    for key in ("id", "title", "source", "urdf", "summary"):
        assert isinstance(m[key], str) and m[key]
    assert m["id"] == hand.id and m["urdf"] == f"{hand.id}.urdf"
    assert (Path("/work/shared/seeds") / m["source"]).name == m["source"] and m["source"][:3].isdigit()
    assert [j["name"] for j in m["joints"]] == movable
    for j in m["joints"]:
        assert j["drive"] in ("motor", "coupled", "passive")
        assert ("torque_limit" in j) == (j["drive"] == "motor")
        assert j["range_provenance"]
        if j["drive"] == "motor":
            assert j["torque_provenance"]
    finger_joints = []
    for f in m["fingers"]:
        assert set(f["links"]) <= links and f["tip_link"] in links and f"{f['name']}_base" in links
        assert f["tip_link"] == f"{f['name']}_tip"
        assert [child_of[j] for j in f["joints"]] == f["links"]  # the finger's joints move its links, in order
        finger_joints += f["joints"]
    assert len(finger_joints) == len(set(finger_joints))
    motors = [j["name"] for j in m["joints"] if j["drive"] == "motor"]
    driven = [jn for a in m["actuators"] for jn in a["joints"]]
    assert sorted(set(driven)) == sorted(driven)
    assert set(motors) <= set(driven) <= set(movable)
    for a in m["actuators"]:
        assert any(jn in motors for jn in a["joints"])
    for s in m.get("sensors", []):
        assert s["link"] in links and s["name"] in links
        assert len(s["xyz"]) == 3 and len(s["rpy"]) == 3
    assert m["grasp_presets"]
    for p in m["grasp_presets"]:
        assert p["object"] in ("sphere", "cylinder", "box")
        assert len(p["size"]) == {"sphere": 1, "cylinder": 2, "box": 3}[p["object"]]
        assert len(p["xyz"]) == 3 and np.linalg.norm(p["quat_wxyz"]) == pytest.approx(1.0)
        assert p["mass"] > 0
        assert set(p["open_q"]) <= set(hand.independent)
        for n, v in p["open_q"].items():
            lo, hi = hand.limits[n]
            assert lo - 1e-12 <= v <= hi + 1e-12, n
        assert set(p["fingers"]) <= {f["name"] for f in m["fingers"]}


# --------------------------------------------------------------------------- grasp presets


class Scene:
    """Collision geometry of a hand (coal) and a preset object, for clearance / contact checks."""

    def __init__(self, hand: Hand, preset: dict):
        self.hand = hand
        self.geom = pin.buildGeomFromUrdf(hand.model, str(urdf_path(hand.id)), pin.COLLISION)
        self.gdata = self.geom.createData()
        kind, size = preset["object"], preset["size"]
        self.obj = {
            "sphere": lambda: coal.Sphere(size[0]),
            "cylinder": lambda: coal.Cylinder(size[0], size[1]),
            "box": lambda: coal.Box(*size),
        }[kind]()
        w, x, y, z = preset["quat_wxyz"]
        R = pin.Quaternion(w, x, y, z).toRotationMatrix()  # pinocchio's constructor takes w, x, y, z
        self.T_obj = coal.Transform3s(R, np.array(preset["xyz"]))
        self.link_of = [hand.model.frames[g.parentFrame].name for g in self.geom.geometryObjects]

    def distances(self, values: dict, links=None) -> float:
        pin.updateGeometryPlacements(self.hand.model, self.hand.data, self.geom, self.gdata, self.hand.q(values))
        best = np.inf
        for i, g in enumerate(self.geom.geometryObjects):
            if links is not None and self.link_of[i] not in links:
                continue
            M = self.gdata.oMg[i]
            req, res = coal.DistanceRequest(), coal.DistanceResult()
            d = coal.distance(g.geometry, coal.Transform3s(M.rotation, M.translation), self.obj, self.T_obj, req, res)
            best = min(best, d)
        return best


def _presets():
    return [(hid, p["name"]) for hid in IDS for p in meta(hid)["grasp_presets"]]


@pytest.mark.parametrize(("hid", "name"), _presets())
def test_preset_open_pose_is_clear_and_closing_makes_contact(hid, name):
    hand = Hand(hid)
    p = next(x for x in hand.meta["grasp_presets"] if x["name"] == name)
    scene = Scene(hand, p)
    q = dict(p["open_q"])
    clearance = scene.distances(q)
    assert clearance > 1e-4, f"object intersects the hand in the open pose (distance {clearance:.4g} m)"
    assert clearance < 0.03, "object too far from the hand to be grasped"
    fingers = {f["name"]: f for f in hand.meta["fingers"]}
    for fname in p["fingers"]:
        f = fingers[fname]
        links = set(f["links"])
        touched = False
        for j in [j for j in f["joints"] if j in hand.independent and _is_flexion(j)]:  # proximal first
            lo, hi = hand.limits[j]
            for v in np.linspace(q.get(j, 0.0), hi, 91)[1:]:
                q[j] = v
                if scene.distances(q, links) <= 0.0:
                    touched = True
                    break
            if touched:
                break
        assert touched, f"{hid}/{name}: closing {fname} never touches the object"
    if hid in ("quad4", "dhmn5"):
        assert p["xyz"][0] > 0  # held in front of the palm
    else:
        assert p["xyz"][2] > 0.03  # held above the palm


def test_the_library_listing_is_read_again_only_when_a_hand_toml_changes(tmp_path) -> None:
    """Listing is polled while workbench tabs are open: an unchanged folder is not parsed again, and an
    edited, added or removed hand.toml is seen at once."""
    import shutil

    from app.core import library

    for hid in ("tri8", "quad4"):
        shutil.copytree(library.HANDS_DIR / hid, tmp_path / hid)
    folder = library.LibraryFolder(tmp_path)
    first = folder.entries()
    again = folder.entries()
    assert [e.id for e in first] == ["quad4", "tri8"] and all(a is b for a, b in zip(first, again, strict=True))
    toml = tmp_path / "tri8" / "hand.toml"
    toml.write_text(toml.read_text().replace('title = "', 'title = "Edited: ', 1))
    assert next(e for e in folder.entries() if e.id == "tri8").title.startswith("Edited: ")
    shutil.rmtree(tmp_path / "quad4")
    assert [e.id for e in folder.entries()] == ["tri8"]
