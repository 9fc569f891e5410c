"""The documents' drives: how 001 closes quad4, how 002 closes tri9, and a servo close for any other hand.

- 001 (quad4): torque STEPs, thumb τ1,1 = STEP(t, 0, 100, 2, 700) N·mm on thumb_mcp and τ1,2 = STEP(t, 0, 30, 3,
  300) N·mm on thumb_pip (001's signs are its own frames': positive flexion closes here, see hands/quad4/README.md;
  001 does not say whether τ1,1 is the abduction or the MCP joint — we read MCP), fingers τi,1 = STEP(t, 0, 30,
  5, 200) on the MCP and τi,2 = STEP(t, 0, 20, 1, 70) N·mm on the PIP. thumb_abd servo-holds its open angle.
- 002 (tri9): the proximal joints close first, then the medial, then the distal ones. 002 gives the order and the
  touch times (≈ 0.2 / 0.5 / 0.8 s) but not its motion functions, so ours are stated here: each stage is a servo
  STEP from the open angle toward `SQUEEZE` rad past the angle at which closing (app.core.contact) finds contact,
  stage k over [STAGE_START[k], STAGE_START[k] + STAGE_TIME] s. The touch times are the simulation's.
- any other hand: one servo STEP over `CLOSE_TIME` s toward `SQUEEZE` rad past the contact pose.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.core.contact import close_until_contact
from app.core.hand import HandModel
from app.core.objects import GraspObject
from app.core.presets import GraspPreset
from app.sim.drives import Drive, Input, Step, servo_drive, torque_drive

SQUEEZE = 0.15  # rad past the contact pose the servos aim (the servo then pushes at up to its torque limit)
STAGE_START = (0.0, 0.3, 0.6)  # s, 002's stages: proximal, medial, distal
STAGE_TIME = 0.3  # s, length of each stage's STEP
CLOSE_TIME = 0.5  # s, the generic servo close


@dataclass(frozen=True, eq=False)
class Scene:
    """Where a closing starts: the open pose, the object, the fingers that close, the hand's base pose."""

    q_open: np.ndarray  # (n_act,) rad
    obj: GraspObject
    fingers: tuple[str, ...] | None = None  # None: every finger
    T_world_hand: np.ndarray | None = None  # (4, 4); None: identity


def preset_scene(hand: HandModel, preset: GraspPreset) -> Scene:
    """A document preset's open pose, object and fingers."""
    return Scene(preset.q_open(hand), preset.grasp_object(), tuple(preset.fingers))


def drive_001(hand: HandModel, scene: Scene) -> Drive:
    """001's STEP torques (hand.toml [extra.step_torques_001_Nm], N·m), thumb abduction held."""
    table = hand.metadata["extra"]["step_torques_001_Nm"]
    thumb_1, thumb_2 = [abs(x) for x in table["thumb_1"]], [abs(x) for x in table["thumb_2"]]  # sign: see above
    finger_1, finger_2 = table["finger_1"], table["finger_2"]
    torques: dict[str, Input] = {
        "thumb_mcp": Step(0.0, thumb_1[0], 2.0, thumb_1[1]),
        "thumb_pip": Step(0.0, thumb_2[0], 3.0, thumb_2[1]),
    }
    for f in ("index", "middle", "ring"):
        torques[f"{f}_mcp"] = Step(0.0, finger_1[0], 5.0, finger_1[1])
        torques[f"{f}_pip"] = Step(0.0, finger_2[0], 1.0, finger_2[1])
    return torque_drive(hand, torques, hold=scene.q_open, label="document 001's STEP torques")


def contact_pose(hand: HandModel, scene: Scene) -> np.ndarray:
    """(n_act,) rad: where closing from the open pose touches the object (statically, app.core.contact)."""
    fingers = list(scene.fingers) if scene.fingers is not None else None
    return close_until_contact(hand, scene.q_open, scene.obj, T_world_hand=scene.T_world_hand, fingers=fingers)


def drive_002(hand: HandModel, scene: Scene) -> Drive:
    """Sequential envelope: proximal, then medial, then distal joints, servo STEPs toward past-contact angles."""
    q_open, q_touch = scene.q_open, contact_pose(hand, scene)
    target = _past(hand, q_open, q_touch)
    targets: dict[str, Input] = {}
    names = scene.fingers if scene.fingers is not None else tuple(f.name for f in hand.fingers)
    for f in (hand.finger(n) for n in names):
        actuated = [j for j in f.joints if j in hand.actuated_names]
        for stage, name in enumerate(actuated[: len(STAGE_START)]):
            i = hand.actuated_names.index(name)
            t0 = STAGE_START[stage]
            targets[name] = Step(t0, float(q_open[i]), t0 + STAGE_TIME, float(target[i]))
    return servo_drive(hand, targets, base=q_open, label="document 002's sequence: proximal → medial → distal")


def drive_close(hand: HandModel, scene: Scene) -> Drive:
    """A servo STEP toward SQUEEZE rad past the contact pose on every joint closing moves."""
    q_open, q_touch = scene.q_open, contact_pose(hand, scene)
    target = _past(hand, q_open, q_touch)
    targets: dict[str, Input] = {
        n: Step(0.0, float(q_open[i]), CLOSE_TIME, float(target[i]))
        for i, n in enumerate(hand.actuated_names)
        if target[i] != q_open[i]
    }
    return servo_drive(hand, targets, base=q_open, label="servo toward the pose closing until contact finds")


def _past(hand: HandModel, q_open: np.ndarray, q_touch: np.ndarray) -> np.ndarray:
    moved = q_touch - q_open
    return np.clip(q_touch + np.sign(moved) * SQUEEZE, hand.lower, hand.upper)


def document_drive(hand: HandModel, scene: Scene) -> Drive:
    """How the hand's document closes it: 001 for quad4, 002 for tri9, else `drive_close`."""
    if "step_torques_001_Nm" in hand.metadata.get("extra", {}):
        return drive_001(hand, scene)
    if hand.id == "tri9":
        return drive_002(hand, scene)
    return drive_close(hand, scene)


@dataclass(frozen=True)
class DocumentSetpoint:
    """A document's printed force setpoint for one of the hand's grasp presets (004's F_q and its ±band)."""

    target: float  # N, F_q as printed
    band: float | None  # N, the oscillation the document reports about it (None: not printed)
    source: str  # where it is printed, e.g. "document 004"


def document_setpoint(hand: HandModel, preset: str) -> DocumentSetpoint | None:
    """The setpoint hand.toml `[extra.cffca_004]` states for preset `preset` (`Fq_<preset>_N`, `band_<preset>_N`:
    dhmn5's bottle and pencil), else None."""
    table = hand.metadata.get("extra", {}).get("cffca_004", {})
    target = table.get(f"Fq_{preset}_N")
    if target is None:
        return None
    band = table.get(f"band_{preset}_N")
    return DocumentSetpoint(float(target), None if band is None else float(band), "document 004")
