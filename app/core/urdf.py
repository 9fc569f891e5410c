"""Safe URDF reading: one parse of the XML into plain records, and a sanitized copy for Pinocchio.

Everything a hand file can contain that would trip Pinocchio or urdfdom is handled here, once:
entity expansion and DTDs are refused (defusedxml), every number must be finite and within a plausible
range for a hand (MAX_LENGTH for lengths and angles, MAX_MASS, MAX_INERTIA, MAX_ABS otherwise: 1e308 is
refused naming the element; inertias no body has are flagged by `app.core.plausibility`), mesh paths are
resolved against the hand's own folder and may not leave it, `<capsule>` is kept (urdfdom drops it),
`<mimic>` is read by us (Pinocchio refuses a mimic joint that comes before its source), and
`continuous` joints become revolute joints on [-pi, pi] so that every joint has one coordinate.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from defusedxml import DefusedXmlException
from defusedxml.ElementTree import fromstring as safe_fromstring

from app.core.errors import MeshError, UrdfError

MAX_URDF_BYTES = 8 * 1024 * 1024
MOVABLE_TYPES = ("revolute", "prismatic")
SUPPORTED_TYPES = ("revolute", "prismatic", "continuous", "fixed")
SHAPE_KINDS = ("box", "cylinder", "sphere", "capsule", "mesh")
MAX_ABS = 1e6  # any number of a URDF, in SI units (effort N·m / N, velocity rad/s / m/s, mimic, colours ...)
MAX_LENGTH = 1e3  # m (origins, shape sizes, prismatic limits) and rad (rpy, revolute limits)
MAX_MASS = 1e3  # kg of one link
MAX_INERTIA = 1e3  # kg·m², each inertia entry


@dataclass(frozen=True)
class UrdfMimic:
    """`<mimic>`: q_joint = multiplier * q_source + offset."""

    source: str
    multiplier: float
    offset: float


@dataclass(frozen=True)
class UrdfJoint:
    """One `<joint>` as written (continuous already turned into revolute on [-pi, pi])."""

    name: str
    type: str  # revolute | prismatic | fixed
    parent: str
    child: str
    lower: float  # rad or m
    upper: float  # rad or m
    effort: float | None  # N·m or N; None when absent or <= 0 ("unknown", never "cannot move")
    velocity: float | None  # rad/s or m/s
    mimic: UrdfMimic | None
    origin: np.ndarray = field(repr=False)  # (4, 4) T_parent_joint
    axis: np.ndarray = field(repr=False)  # (3,) unit axis in the joint frame


Rgba = tuple[float, float, float, float]  # colour, each in [0, 1]


@dataclass(frozen=True)
class UrdfShape:
    """One `<collision>` or `<visual>` geometry of a link."""

    link: str
    kind: str  # box | cylinder | sphere | capsule | mesh
    size: tuple[float, ...]  # box (x, y, z) full extents; cylinder/capsule (radius, length); sphere (radius,)
    T_link_shape: np.ndarray = field(repr=False)  # (4, 4)
    mesh_path: Path | None = None  # resolved, inside the hand's folder
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    rgba: Rgba | None = None


@dataclass(frozen=True)
class UrdfInertial:
    """A link's `<inertial>`: mass, centre of mass and inertia tensor about it."""

    mass: float  # kg
    T_link_com: np.ndarray = field(repr=False)  # (4, 4) pose of the inertial frame in the link frame
    inertia: np.ndarray = field(repr=False)  # (3, 3) kg·m², about the COM, in the inertial frame's axes


@dataclass(frozen=True)
class UrdfDoc:
    """A parsed, validated URDF."""

    name: str
    links: tuple[str, ...]
    root_link: str
    joints: tuple[UrdfJoint, ...]
    collisions: tuple[UrdfShape, ...]
    visuals: tuple[UrdfShape, ...]
    masses: dict[str, float]  # link -> kg (links without <inertial> are absent)
    pinocchio_xml: str = field(repr=False)  # links + joints only, no mimic, no geometry
    notes: tuple[str, ...] = ()  # what was changed or assumed while reading
    base_dir: Path | None = None
    inertials: dict[str, UrdfInertial] = field(default_factory=dict, repr=False)  # link -> its <inertial>

    def joint(self, name: str) -> UrdfJoint:
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise UrdfError(f"joint '{name}' not found; available: {', '.join(j.name for j in self.joints)}")


def rpy_matrix(rpy: np.ndarray) -> np.ndarray:
    """URDF fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _floats(
    text: str | None, count: int, what: str, default: tuple[float, ...] | None = None, bound: float = MAX_ABS
) -> np.ndarray:
    """`count` numbers from an attribute's text (or `default` when it is absent), each finite and within
    ±`bound`; UrdfError naming `what` otherwise. Checked in plain Python: this runs for every number."""
    if text is None:
        if default is None:
            raise UrdfError(f"{what}: missing value", field=what)
        return np.array(default, dtype=float)
    try:
        values = [float(t) for t in text.split()]
    except ValueError:
        raise UrdfError(f"{what}: '{text}' is not a list of numbers", field=what) from None
    if len(values) != count:
        raise UrdfError(f"{what}: expected {count} numbers, got {len(values)} ('{text}')", field=what)
    for value in values:
        if not math.isfinite(value):
            raise UrdfError(f"{what}: non-finite number in '{text}' (NaN or inf)", field=what)
        if abs(value) > bound:
            raise UrdfError(f"{what}: {value:g} is beyond the plausible range of ±{bound:g} (SI units)", field=what)
    return np.array(values, dtype=float)


def _float(element: ET.Element, attr: str, what: str, default: float | None = None, bound: float = MAX_ABS) -> float:
    text = element.get(attr)
    if text is None and default is not None:
        return default
    return float(_floats(text, 1, f"{what} {attr}", None, bound)[0])


def _origin(element: ET.Element, what: str) -> np.ndarray:
    node = element.find("origin")
    T = np.eye(4)
    if node is not None:
        T[:3, 3] = _floats(node.get("xyz"), 3, f"{what} origin xyz", (0.0, 0.0, 0.0), MAX_LENGTH)
        T[:3, :3] = rpy_matrix(_floats(node.get("rpy"), 3, f"{what} origin rpy", (0.0, 0.0, 0.0), MAX_LENGTH))
    return T


PACKAGE_SEARCH_LEVELS = 4  # parent folders of a URDF searched for its ROS package when no root is given


@dataclass(frozen=True)
class MeshResolver:
    """Where a URDF's mesh references point: one rule for `handbench check` and for uploads.

    Relative paths are read against `base_dir` (the URDF's folder). `package://<pkg>/<rest>` is read in the
    package folder: the nearest folder from `base_dir` up to the boundary whose `package.xml` names <pkg> or
    which is itself called <pkg>; failing that, <boundary>/<pkg>/<rest>, <boundary>/<rest> or <base_dir>/<rest>.
    The boundary is `root` when given (an upload's root folder); otherwise (a file on disk) the package root:
    the nearest parent (at most PACKAGE_SEARCH_LEVELS up) with a package.xml or called <pkg>, else `base_dir`.
    No file outside the boundary is read; messages name the reference as written, never a folder.
    """

    base_dir: Path  # folder relative mesh paths are read against (resolved)
    root: Path | None = None  # outermost folder meshes may come from; None: the package root found

    def resolve(self, filename: str, what: str) -> Path:
        package, rest = _split_package(filename)
        boundary = self._boundary(package)
        if package is not None:
            candidates = [d / rest for d in self._package_dirs(package, boundary)]
            candidates += [boundary / package / rest, boundary / rest, self.base_dir / rest]
        elif filename.startswith("file://"):
            candidates = [Path(filename[len("file://") :])]
        else:
            candidates = [Path(filename) if Path(filename).is_absolute() else self.base_dir / filename]
        for candidate in dict.fromkeys(candidates):
            resolved = candidate.resolve()
            if not resolved.is_relative_to(boundary):
                raise MeshError(f"{what}: mesh path '{filename}' leaves the hand's folder", field=what)
            if resolved.is_file():
                return resolved
        where = f"in package '{package}' or " if package is not None else ""
        raise MeshError(
            f"{what}: mesh file '{filename}' not found among the hand's files ({where}relative to the URDF)",
            field=what,
        )

    def _boundary(self, package: str | None) -> Path:
        if self.root is not None:
            return self.root
        parents = [self.base_dir, *self.base_dir.parents][: PACKAGE_SEARCH_LEVELS + 1]
        if package is not None:
            named = [d for d in parents if d.name == package or _package_name(d) == package]
            if named:
                return named[0]
        return next((d for d in parents if (d / "package.xml").is_file()), self.base_dir)

    def _package_dirs(self, package: str, boundary: Path) -> list[Path]:
        """Folders from base_dir up to `boundary` that are package <package> (by package.xml or by name)."""
        out, folder = [], self.base_dir
        while folder.is_relative_to(boundary):
            if folder.name == package or _package_name(folder) == package:
                out.append(folder)
            if folder == boundary or folder.parent == folder:
                break
            folder = folder.parent
        return out


def mesh_resolver(base_dir: Path | None, root: Path | None = None) -> MeshResolver | None:
    """The resolver of a URDF read from `base_dir` (None: text without a folder, meshes cannot be read)."""
    if base_dir is None:
        return None
    return MeshResolver(Path(base_dir).resolve(), None if root is None else Path(root).resolve())


def _split_package(filename: str) -> tuple[str | None, str]:
    """('pkg', 'rest/of/path') for package://pkg/rest/of/path, else (None, filename)."""
    if not filename.startswith("package://"):
        return None, filename
    parts = filename[len("package://") :].split("/", 1)
    return (parts[0], parts[1]) if len(parts) == 2 and parts[0] else (None, filename[len("package://") :])


def _package_name(folder: Path) -> str | None:
    """The <name> in folder/package.xml (a ROS package manifest), or None."""
    path = folder / "package.xml"
    try:
        if not path.is_file() or path.stat().st_size > 1 << 20:
            return None
        node = safe_fromstring(path.read_bytes(), forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except (OSError, ET.ParseError, DefusedXmlException):
        return None
    name = node.find("name")
    return name.text.strip() if name is not None and name.text else None


def _resolve_mesh(filename: str, resolver: MeshResolver | None, what: str) -> Path:
    if resolver is None:
        raise MeshError(f"{what}: mesh '{filename}' needs the hand's folder; load the URDF from a file", field=what)
    return resolver.resolve(filename, what)


def _shape(
    link: str,
    node: ET.Element,
    resolver: MeshResolver | None,
    what: str,
    materials: dict[str | None, Rgba],
) -> UrdfShape:
    geometry = node.find("geometry")
    if geometry is None or len(geometry) == 0:
        raise UrdfError(f"{what}: <geometry> is empty", field=what)
    g = geometry[0]
    T = _origin(node, what)
    rgba = _rgba(node.find("material"), materials, what)
    if g.tag == "box":
        size = tuple(_floats(g.get("size"), 3, f"{what} box size", None, MAX_LENGTH))
    elif g.tag in ("cylinder", "capsule"):
        size = (
            _float(g, "radius", f"{what} {g.tag}", None, MAX_LENGTH),
            _float(g, "length", f"{what} {g.tag}", None, MAX_LENGTH),
        )
    elif g.tag == "sphere":
        size = (_float(g, "radius", f"{what} sphere", None, MAX_LENGTH),)
    elif g.tag == "mesh":
        name = g.get("filename")
        if not name:
            raise UrdfError(f"{what}: <mesh> without filename", field=what)
        scale = tuple(_floats(g.get("scale"), 3, f"{what} mesh scale", (1.0, 1.0, 1.0), MAX_LENGTH))
        path = _resolve_mesh(name, resolver, what)
        return UrdfShape(link, "mesh", (), T, path, scale, rgba)
    else:
        raise UrdfError(f"{what}: unknown geometry <{g.tag}>; valid: {', '.join(SHAPE_KINDS)}", field=what)
    if min(size) <= 0.0:
        raise UrdfError(f"{what}: {g.tag} size must be positive, got {size}", field=what)
    return UrdfShape(link, g.tag, size, T, None, (1.0, 1.0, 1.0), rgba)


def _rgba(node: ET.Element | None, materials: dict[str | None, Rgba], what: str) -> Rgba | None:
    if node is None:
        return None
    color = node.find("color")
    if color is not None and color.get("rgba"):
        return tuple(_floats(color.get("rgba"), 4, f"{what} material rgba"))
    return materials.get(node.get("name"))


def _read_source(source: str | bytes | Path) -> tuple[bytes, Path | None]:
    if isinstance(source, Path) or (isinstance(source, str) and not source.lstrip().startswith("<")):
        path = Path(source)  # a path; text starts with "<"
        if not path.is_file():
            raise UrdfError(f"URDF file '{path}' not found", field="urdf")
        if path.stat().st_size > MAX_URDF_BYTES:
            raise UrdfError(f"URDF file '{path}' is larger than {MAX_URDF_BYTES} bytes", field="urdf")
        return path.read_bytes(), path.parent
    data = source.encode() if isinstance(source, str) else source
    if len(data) > MAX_URDF_BYTES:
        raise UrdfError(f"URDF text is larger than {MAX_URDF_BYTES} bytes", field="urdf")
    return data, None


def _parse_xml(data: bytes) -> ET.Element:
    try:
        root: ET.Element = safe_fromstring(data, forbid_dtd=True, forbid_entities=True, forbid_external=True)
    except DefusedXmlException as exc:
        raise UrdfError(f"URDF refused: DTD / entity declarations are not allowed ({type(exc).__name__})") from None
    except ET.ParseError as exc:
        raise UrdfError(f"URDF is not well-formed XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfError(f"URDF root element must be <robot>, got <{root.tag}>")
    return root


def _joint(node: ET.Element, notes: list[str]) -> UrdfJoint:
    name = node.get("name")
    if not name:
        raise UrdfError("a <joint> has no name")
    what = f"joint '{name}'"
    jtype = node.get("type", "")
    if jtype not in SUPPORTED_TYPES:
        raise UrdfError(
            f"{what}: type '{jtype}' is not supported for a fixed-base hand; valid: {', '.join(SUPPORTED_TYPES)}",
            field=name,
        )
    parent, child = node.find("parent"), node.find("child")
    parent_link = parent.get("link") if parent is not None else None
    child_link = child.get("link") if child is not None else None
    if not parent_link or not child_link:
        raise UrdfError(f"{what}: needs <parent link> and <child link>", field=name)
    axis_node = node.find("axis")
    axis = _floats(axis_node.get("xyz") if axis_node is not None else None, 3, f"{what} axis", (1.0, 0.0, 0.0))
    if jtype != "fixed":
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:
            raise UrdfError(f"{what}: axis is zero", field=name)
        axis = axis / norm
    limit = node.find("limit")
    lower = upper = 0.0
    effort = velocity = None
    if jtype == "continuous":
        jtype, lower, upper = "revolute", -math.pi, math.pi
        notes.append(f"{what}: continuous joint read as revolute on [-pi, pi]")
        limit_node = limit
    elif jtype in MOVABLE_TYPES:
        if limit is None:
            raise UrdfError(f"{what}: a {jtype} joint needs <limit lower upper>", field=name)
        lower = _float(limit, "lower", what, 0.0, MAX_LENGTH)
        upper = _float(limit, "upper", what, 0.0, MAX_LENGTH)
        if upper < lower:
            raise UrdfError(f"{what}: limit upper {upper} < lower {lower}", field=name)
        limit_node = limit
    else:
        limit_node = None
    if limit_node is not None:
        e = _float(limit_node, "effort", what, 0.0)
        effort = e if e > 0.0 else None
        v = _float(limit_node, "velocity", what, 0.0)
        velocity = v if v > 0.0 else None
    mimic_node = node.find("mimic")
    mimic = None
    if mimic_node is not None and jtype != "fixed":
        source = mimic_node.get("joint")
        if not source:
            raise UrdfError(f"{what}: <mimic> without joint attribute", field=name)
        mimic = UrdfMimic(
            source,
            _float(mimic_node, "multiplier", f"{what} mimic", 1.0),
            _float(mimic_node, "offset", f"{what} mimic", 0.0),
        )
    return UrdfJoint(
        name,
        jtype,
        parent_link,
        child_link,
        lower,
        upper,
        effort,
        velocity,
        mimic,
        _origin(node, what),
        axis,
    )


def _inertial(link: ET.Element, what: str) -> UrdfInertial | None:
    inertial = link.find("inertial")
    if inertial is None:
        return None
    T = _origin(inertial, f"{what} inertial")
    mass_node = inertial.find("mass")
    mass = _float(mass_node, "value", f"{what} mass", None, MAX_MASS) if mass_node is not None else 0.0
    node = inertial.find("inertia")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    v = dict.fromkeys(keys, 0.0)
    if node is not None:
        v = {key: _float(node, key, f"{what} inertia", 0.0, MAX_INERTIA) for key in keys}
    if mass < 0.0:
        raise UrdfError(f"{what}: negative mass {mass}", field=what)
    inertia = np.array([[v["ixx"], v["ixy"], v["ixz"]], [v["ixy"], v["iyy"], v["iyz"]], [v["ixz"], v["iyz"], v["izz"]]])
    return UrdfInertial(mass, T, inertia)


def _pinocchio_xml(root: ET.Element, links: tuple[str, ...], joints: tuple[UrdfJoint, ...]) -> str:
    robot = ET.Element("robot", {"name": root.get("name", "hand")})
    joint_nodes = {n.get("name"): n for n in root.findall("joint")}  # one lookup per joint: linear in joints
    for name, link in zip(links, root.findall("link"), strict=True):
        out = ET.SubElement(robot, "link", {"name": name})
        inertial = link.find("inertial")
        if inertial is not None:
            out.append(inertial)
    for j in joints:
        out = ET.SubElement(robot, "joint", {"name": j.name, "type": j.type})
        xyz = " ".join(repr(float(v)) for v in j.origin[:3, 3])
        node = joint_nodes[j.name].find("origin")
        rpy = node.get("rpy", "0 0 0") if node is not None else "0 0 0"
        ET.SubElement(out, "origin", {"xyz": xyz, "rpy": rpy})
        ET.SubElement(out, "parent", {"link": j.parent})
        ET.SubElement(out, "child", {"link": j.child})
        if j.type != "fixed":
            ET.SubElement(out, "axis", {"xyz": " ".join(repr(float(v)) for v in j.axis)})
            ET.SubElement(
                out,
                "limit",
                {
                    "lower": repr(j.lower),
                    "upper": repr(j.upper),
                    "effort": repr(j.effort or 0.0),
                    "velocity": repr(j.velocity or 0.0),
                },
            )
    return ET.tostring(robot, encoding="unicode")


def _check_connected(root: str, links: tuple[str, ...], joints: tuple[UrdfJoint, ...]) -> None:
    """Every link hangs below `root`: one linear walk. A joint whose parent is its own descendant (a cycle,
    which the one-parent and one-root checks let through when it is off the root's tree) leaves its links
    unreached, and every later walk up the tree would never end."""
    below: dict[str, list[str]] = {}
    for j in joints:
        below.setdefault(j.parent, []).append(j.child)
    reached, stack = {root}, [root]
    while stack:
        for child in below.get(stack.pop(), ()):
            if child not in reached:
                reached.add(child)
                stack.append(child)
    if len(reached) != len(links):
        lost = [name for name in links if name not in reached]
        raise UrdfError(
            f"{len(lost)} link(s) are not connected to the root link '{root}' (the joints form a cycle): "
            f"{', '.join(lost[:5])}",
            field=lost[0],
        )


def parse_urdf(source: str | bytes | Path, *, base_dir: Path | None = None, mesh_root: Path | None = None) -> UrdfDoc:
    """Read a URDF file (path) or text; meshes are resolved against `base_dir` or the file's folder, inside
    `mesh_root` (an upload's root folder) or, without one, inside the URDF's ROS package (see MeshResolver)."""
    data, folder = _read_source(source)
    base_dir = Path(base_dir) if base_dir is not None else folder
    resolver = mesh_resolver(base_dir, mesh_root)
    root = _parse_xml(data)
    notes: list[str] = []
    materials = {}
    for m in root.findall("material"):
        color = m.find("color")
        if m.get("name") and color is not None and color.get("rgba"):
            materials[m.get("name")] = tuple(_floats(color.get("rgba"), 4, f"material '{m.get('name')}' rgba"))
    link_nodes = root.findall("link")
    links = tuple(link.get("name") or "" for link in link_nodes)
    if not links or "" in links:
        raise UrdfError("URDF has no links, or a <link> without a name")
    if len(set(links)) != len(links):
        raise UrdfError("URDF has two links with the same name")
    joints = tuple(_joint(node, notes) for node in root.findall("joint"))
    names = [j.name for j in joints]
    if len(set(names)) != len(names):
        raise UrdfError("URDF has two joints with the same name")
    link_set = set(links)
    for j in joints:
        for end in (j.parent, j.child):
            if end not in link_set:
                raise UrdfError(f"joint '{j.name}' names link '{end}', which does not exist", field=j.name)
    children = [j.child for j in joints]
    if len(set(children)) != len(children):
        raise UrdfError("a link is the child of two joints (the URDF is not a tree)")
    child_set = set(children)
    roots = [name for name in links if name not in child_set]
    if len(roots) != 1:
        raise UrdfError(f"URDF must have exactly one root link, found {len(roots)}: {', '.join(roots[:5])}")
    _check_connected(roots[0], links, joints)
    collisions: list[UrdfShape] = []
    visuals: list[UrdfShape] = []
    masses: dict[str, float] = {}
    inertials: dict[str, UrdfInertial] = {}
    for name, node in zip(links, link_nodes, strict=True):
        inertial = _inertial(node, f"link '{name}'")
        if inertial is not None:
            masses[name] = inertial.mass
            inertials[name] = inertial
        for k, c in enumerate(node.findall("collision")):
            collisions.append(_shape(name, c, resolver, f"link '{name}' collision {k}", materials))
        for k, v in enumerate(node.findall("visual")):
            visuals.append(_shape(name, v, resolver, f"link '{name}' visual {k}", materials))
    return UrdfDoc(
        name=root.get("name", "hand"),
        links=links,
        root_link=roots[0],
        joints=joints,
        collisions=tuple(collisions),
        visuals=tuple(visuals),
        masses=masses,
        pinocchio_xml=_pinocchio_xml(root, links, joints),
        notes=tuple(notes),
        base_dir=base_dir,
        inertials=inertials,
    )
