"""The shared hand builder: what every `hands/<id>/build.py` imports. Plain Python + numpy."""

from .hand import Hand, Param
from .maths import DEG, G, Rx_T, T_of, Tx, axes, box_inertia, cyl_inertia, frame_from_axes, quat_wxyz_of, rot_x, rpy_of
from .parts import (
    KNUCKLE_SHADE,
    PlanarFinger,
    Seg,
    base_link,
    box_palm,
    cylinder_link,
    finger,
    knuckle_link,
    planar_finger,
    planar_segs,
    shade,
)
from .spec import ActuatorSpec, Counts, FingerSpec, GraspPresetSpec, HandSpec, JointSpec, SensorSpec, toml_text
from .text import fmt
from .urdf import GREY_BASE, GREY_MOUNT, GREY_PALM, Joint, Link, Prim

__all__ = [
    "DEG", "G", "GREY_BASE", "GREY_MOUNT", "GREY_PALM", "KNUCKLE_SHADE", "ActuatorSpec", "Counts", "FingerSpec",
    "GraspPresetSpec", "Hand", "HandSpec", "Joint", "JointSpec", "Link", "Param", "PlanarFinger", "Prim", "Rx_T",
    "Seg", "SensorSpec", "T_of", "Tx", "axes", "base_link", "box_inertia", "box_palm", "cyl_inertia",
    "cylinder_link", "finger", "fmt", "frame_from_axes", "knuckle_link", "planar_finger", "planar_segs",
    "quat_wxyz_of", "rot_x", "rpy_of", "shade", "toml_text",
]
