"""What the tab's buttons do: one module per family, each a few handlers `(session, hand, payload) -> None`.

Quick actions set inputs and ask for a pass; slow ones become jobs on the session's worker
(`app.workbench.jobs`), whose results are shown only if the inputs they were computed for are still
the newest. A new tab adds its module and its names to `ACTIONS`; `Session` itself does not change.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

from app.workbench.actions import design, grasp, grasps, hand_upload, joints, plots, scene, scene_object, simulate

if TYPE_CHECKING:
    from app.core.hand import HandModel
    from app.workbench.session import Session

Action = Callable[["Session", "HandModel", Any], None]

ACTIONS: Mapping[str, Action] = {
    "open": joints.open_hand,
    "reset": joints.reset,
    "close": grasp.close,
    "plan": grasp.plan,
    "object_picked": scene_object.object_picked,
    "load_case_picked": scene_object.load_case_picked,
    "reset_object_pose": scene_object.reset_pose,
    "upload": scene_object.upload_mesh,
    "plot_torques": plots.plot_torques,
    "plot_force_map": plots.plot_force_map,
    "refresh_hands": joints.refresh_hands,
    "undo": scene.undo,
    "redo": scene.redo,
    "save_scene": scene.save_scene,
    "load_scene": scene.load_scene,
    "share_scene": scene.share_scene,
    "export_json": scene.export_json,
    "export_contacts": scene.export_contacts,
    "export_torques": scene.export_torques,
    "screenshot": scene.screenshot,
    "upload_hand": hand_upload.upload_hand,
    "add_hand": hand_upload.add_hand,
    "cancel_hand": hand_upload.cancel_hand,
    "find_grasps": grasps.find_grasps,
    "stop_grasps": grasps.stop_grasps,
    "show_grasp": grasps.show_grasp,
    "step_grasp": grasps.step_grasp,
    "export_grasps": grasps.export_grasps,
    "simulate": simulate.simulate,
    "cancel_simulation": simulate.cancel,
    "run_design": design.run_design,
    "cancel_design": design.cancel_design,
    "pick_design": design.pick_design,
    "export_design": design.export_design,
}

__all__ = ["ACTIONS", "Action"]
