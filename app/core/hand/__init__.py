"""The hand: `HandModel` (model.py), built from a URDF and its hand.toml table by `load_hand` (build.py),
with its fingers named in hand.toml or inferred from the kinematic tree (fingers.py)."""

from app.core.hand.build import load_hand
from app.core.hand.fingers import Finger, infer_fingers
from app.core.hand.model import CollisionShape, HandModel, JointInfo, SensorSite

__all__ = ["CollisionShape", "Finger", "HandModel", "JointInfo", "SensorSite", "infer_fingers", "load_hand"]
