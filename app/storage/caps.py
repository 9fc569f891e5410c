"""Structural caps on an upload, checked on its bytes before any parser sees it.

A URDF's `<link>` and `<joint>` tags are counted and its tree depth (the longest parent chain) is walked
from a regex scan of the joints' `<parent link>` / `<child link>`, linear and cycle-safe; a mesh's faces
come from its header (`app.core.objects.header_counts`), per object file and summed over a hand zip's
meshes. Every cap names its setting (`HANDBENCH_MAX_LINKS` ...), so a user who trusts the file can raise it.
A URDF over a structural cap is PayloadTooLargeError (413); a mesh over its face cap stays MeshError (422),
as the object face cap answered before these checks existed.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from app.core.errors import MeshError, PayloadTooLargeError
from app.core.objects import MESH_FORMATS, header_counts

_LINK = re.compile(rb"<link[\s/>]")
_JOINT = re.compile(rb"<joint[\s/>]")
_JOINT_BODY = re.compile(rb"<joint[\s>].*?</joint\s*>", re.S)
_PARENT = re.compile(rb"<parent\s[^>]*?link\s*=\s*[\"']([^\"']*)[\"']")
_CHILD = re.compile(rb"<child\s[^>]*?link\s*=\s*[\"']([^\"']*)[\"']")


@dataclass(frozen=True)
class UrdfShape:
    """What a URDF's bytes declare, counted without parsing."""

    links: int
    """`<link>` elements."""
    joints: int
    """`<joint>` elements."""
    depth: int
    """Links on the longest parent chain (a lone link: 1); a cycle ends the walk where it closes."""


def urdf_shape(data: bytes) -> UrdfShape:
    """Count a URDF's links and joints and measure its tree depth, in one linear pass over the bytes."""
    parent_of: dict[bytes, bytes] = {}
    for body in _JOINT_BODY.finditer(data):
        parent, child = _PARENT.search(body.group()), _CHILD.search(body.group())
        if parent and child:
            parent_of.setdefault(child.group(1), parent.group(1))
    return UrdfShape(len(_LINK.findall(data)), len(_JOINT.findall(data)), _depth(parent_of))


def _depth(parent_of: dict[bytes, bytes]) -> int:
    """Links on the longest chain child -> parent -> ...; each link is walked once (memoised), cycles stop."""
    depth: dict[bytes, int] = {}
    for start in parent_of:
        chain, node, seen = [], start, set()
        while node in parent_of and node not in depth and node not in seen:
            seen.add(node)
            chain.append(node)
            node = parent_of[node]
        base = depth.get(node, 1)
        for k, link in enumerate(reversed(chain), start=1):
            depth[link] = base + k
    return max(depth.values(), default=1)


def check_urdf(data: bytes, *, max_links: int, max_joints: int, max_tree_depth: int) -> UrdfShape:
    """The URDF's shape, or PayloadTooLargeError naming the first cap it is over and its setting."""
    shape = urdf_shape(data)
    for count, cap, what, setting in (
        (shape.links, max_links, "links", "HANDBENCH_MAX_LINKS"),
        (shape.joints, max_joints, "joints", "HANDBENCH_MAX_JOINTS"),
        (shape.depth, max_tree_depth, "links in one chain (tree depth)", "HANDBENCH_MAX_TREE_DEPTH"),
    ):
        if count > cap:
            raise PayloadTooLargeError(
                f"the URDF has {count} {what}, more than the cap of {cap} ({setting})", field="file"
            )
    return shape


def check_mesh(data: bytes, ext: str, name: str, *, max_faces: int, setting: str = "HANDBENCH_MAX_MESH_FACES") -> int:
    """The faces a mesh file declares (0 when its format does not say), or MeshError over `max_faces`."""
    counted = header_counts(data, ext)
    faces = 0 if counted is None else counted[0]
    if faces > max_faces:
        raise MeshError(
            f"mesh {name!r} declares {faces} faces, more than the cap of {max_faces} ({setting})", field="file"
        )
    return faces


def check_hand_meshes(files: Path, *, max_faces: int) -> int:
    """Total faces declared by the mesh files (STL, OBJ, PLY, GLB) of an unpacked hand upload; over
    `max_faces` together: MeshError. Other formats (DAE ...) are left to the sandbox's limits."""
    total = 0
    for path in sorted(files.rglob("*")):
        ext = path.suffix.lower().lstrip(".")
        if ext in MESH_FORMATS and path.is_file():
            total += check_mesh(
                path.read_bytes(), ext, path.name, max_faces=max_faces, setting="HANDBENCH_MAX_HAND_MESH_FACES"
            )
            if total > max_faces:
                raise MeshError(
                    f"the hand's meshes declare {total} faces together, more than the cap of {max_faces} "
                    "(HANDBENCH_MAX_HAND_MESH_FACES)",
                    field="file",
                )
    return total
