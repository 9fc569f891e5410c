"""The contract between a workbench session and its browser tab: what the tab gives, what it is shown.

`SessionView` is the tab as the session sees it (`app.workbench.view.ClientView` implements it with
viser, the tests with a fake); the frozen dataclasses are what crosses it: the user's inputs
(`SessionInputs`, `PlanSettings`), a new hand's setup (`HandSetup`), a pass's outcome
(`SessionResult`), the camera and gizmo (`SceneState`) and a read-only copy of the session
(`SessionSnapshot`). A new tab adds its inputs and its `show_*` method here, and nothing else here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from app.core import defaults
from app.core.hand import HandModel
from app.core.joint_loads import Pin
from app.core.objects import GraspObject
from app.core.plan import GraspPlan, GraspRequest
from app.workbench.objects import LoadCase, ObjectInputs
from app.workbench.overlay import Drawn
from app.workbench.panel_grasps import GraspRow, GraspSearchInputs

if TYPE_CHECKING:
    from app.workbench.design_study import DesignInputs, DesignRun
    from app.workbench.simulation import SimInputs, SimRun


@dataclass(frozen=True)
class PlanSettings:
    """How forces are planned (the Forces tab)."""

    live: bool = True  # re-plan on every change (else only on "Plan grasp forces")
    method: str = defaults.METHOD  # socp | iterative
    margin: float = defaults.MARGIN  # lambda >= 1: cones tightened to mu / lambda (document 000's 1.2)
    gravity: tuple[float, float, float] = defaults.GRAVITY  # m/s^2, world (= hand base)
    wrench: tuple[float, ...] = (0.0,) * 6  # extra wrench on the object: N, N·m about its centre of mass
    newtons_per_cm: float = 0.0  # arrow scale; 0 = automatic


@dataclass(frozen=True)
class SessionInputs:
    """What the user has set in the tab, read from the view at the start of a pass."""

    hand_id: str  # the hand picker's choice
    q: Mapping[str, float]  # actuated joint name -> value (rad); names missing here stay where they are
    obj: ObjectInputs | None = None  # None: no object, or fields that do not parse (see input_error)
    object_pose: tuple[tuple[float, ...], tuple[float, ...]] | None = None  # gizmo position (m), wxyz
    settings: PlanSettings = PlanSettings()
    input_error: str = ""  # why `obj` is None, if it is


@dataclass(frozen=True)
class HandSetup:
    """What the view needs to (re)build a tab for a newly picked hand."""

    q: np.ndarray  # (n_actuated,) rad: the preset's open pose
    link_poses: np.ndarray  # (n_links, 4, 4), `visual_links(hand)` order
    object_choices: tuple[str, ...]
    object_inputs: ObjectInputs
    object_pose: tuple[tuple[float, ...], tuple[float, ...]]  # position (m), wxyz
    object_note: str = ""
    load: LoadCase | None = None  # the object's preset's margin and gravity (None: not a preset)
    object_volumes: Mapping[str, float] = field(default_factory=dict)  # m^3, entries that are watertight meshes


@dataclass(frozen=True)
class SessionResult:
    """The outcome of one pass."""

    hand_id: str
    q: np.ndarray  # (n_actuated,) rad, in the hand's actuated order, clipped to its limits
    joint_values: dict[str, float]  # every movable joint (couplings applied), rad
    elapsed_s: float  # time spent computing this result, s
    link_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 4, 4)))  # (n_links, 4, 4) world
    obj: GraspObject | None = None
    settings: PlanSettings = PlanSettings()
    plan: GraspPlan | None = None  # None when live planning is off, or without an object
    request: GraspRequest | None = None  # what `plan` answered (quality=False, diagnose=False)
    object_error: str = ""  # the object fields are invalid; `obj` is the last valid object
    plan_error: str = ""  # the settings are invalid (e.g. lambda < 1)


@dataclass(frozen=True)
class SceneState:
    """Where a tab's 3-D view looks from and where its object gizmo is: enough to aim a mouse at the
    gizmo (the browser tests drag it)."""

    camera_position: tuple[float, float, float]  # m, world
    camera_wxyz: tuple[float, float, float, float]  # R_world_camera, OpenCV convention: +z forward, +y down
    fov: float  # rad, vertical field of view
    image_size: tuple[int, int]  # px, width and height of the canvas
    gizmo_position: tuple[float, float, float]  # m, world
    gizmo_wxyz: tuple[float, float, float, float]
    gizmo_scale: float  # m, length of its arrows
    object_in_gizmo: tuple[float, float, float] = (0.0, 0.0, 0.0)  # m, gizmo frame: the object's origin
    visible: dict[str, bool] = field(default_factory=dict)  # layer -> whether its nodes are drawn now
    xray: str = "auto"  # the hand's see-through mode (app.workbench.layers.XRAY_MODES)
    see_through: int = 0  # hand visuals drawn see-through now
    finger_labels: tuple[str, ...] = ()  # the finger names drawn in the scene
    joint_highlight: str = "none"  # the joint drawn highlighted (View tab)
    inspect: str = ""  # what the View tab says about the clicked contact
    markers: tuple[tuple[float, float, float], ...] = ()  # m, world: the contact markers drawn
    framed: tuple[tuple[float, float, float], ...] = ()  # m, world: the points the last fit kept in view
    playback: dict[str, Any] | None = None  # the Simulate tab's playback as drawn (None: the live analysis)


@dataclass(frozen=True)
class SessionSnapshot:
    """A read-only copy of a session's state, e.g. for `GET /api/v1/workbench/sessions`."""

    session_id: int  # the viser client id of the tab
    hand_id: str | None  # None until the first pass has loaded a hand
    q: dict[str, float] = field(default_factory=dict)  # actuated joint name -> rad
    passes: int = 0  # completed update passes
    requests: int = 0  # update requests received (passes <= requests: the rest were coalesced)
    error: str | None = None  # message of the last failed pass, if the last pass failed
    object: str | None = None  # name of the object in the hand
    live: bool = True
    contacts: int = 0  # contacts of the plan shown
    status: str | None = None  # feasible | infeasible | penetrating | None (no plan shown)
    reason: str = ""
    warnings: tuple[str, ...] = ()  # the plan's warnings, as the status line shows them
    max_penetration: float = 0.0  # m, deepest hand link inside the object
    penetrating_links: tuple[str, ...] = ()  # links deeper than the tolerance, deepest first
    penetration_markers: int = 0  # red markers drawn at the penetrating links
    total_normal_force: float | None = None  # N
    epsilon: float | None = None  # once quality is computed
    payload_kg: float | None = None
    arrows: int = 0  # force arrows drawn
    cones: int = 0  # friction cones drawn
    message: str = ""  # the last input problem shown in the panel (object fields, upload, plots)
    busy: tuple[str, ...] = ()  # background jobs running or waiting
    upload: str | None = None  # name of the uploaded mesh the session keeps
    object_position: tuple[float, ...] | None = None  # m, world: where the last pass placed the object
    object_wxyz: tuple[float, ...] | None = None
    scene: SceneState | None = None  # the tab's camera and gizmo, as the browser last reported them
    hand_load_s: float | None = None  # s, the last hand picked: from its pass's start to its first frame sent


class SessionView(Protocol):
    """The tab as the session sees it; `app.workbench.view.ClientView` is the viser implementation."""

    def bind(self, on_change: Callable[[], None], on_action: Callable[[str, Any], None]) -> None:
        """Call `on_change()` whenever the user changes an input, `on_action(name, payload)` on buttons."""

    def read_inputs(self) -> SessionInputs:
        """The inputs as they are now (called from the computing thread)."""

    def read_plot_inputs(self) -> tuple[str, tuple[float, ...] | None]:
        """The plots tab's finger and motor torques (N·m; None = limits); InvalidInputError if unparsable."""

    def read_sim_inputs(self) -> SimInputs:
        """The Simulate tab's drive, duration and gravity switch."""

    def show_simulation(self, run: SimRun | None, message: str) -> None:
        """A finished run (its summary, plots and playback), or None and a message (empty: clear it)."""

    def show_hand(self, hand: HandModel, setup: HandSetup) -> None:
        """Rebuild the hand-dependent GUI and drawing for `hand`."""

    def set_hand_ids(self, hand_ids: list[str]) -> None:
        """Offer these hands in the picker."""

    def select_hand(self, hand_id: str) -> None:
        """Put the picker on `hand_id` (one of its options) without it counting as a user edit."""

    def show_hand_preview(self, preview: dict | None) -> None:
        """Show an uploaded hand's check (`HandUploads.preview_hand`'s answer) with Add / Cancel; None closes it."""

    def set_joints(self, hand: HandModel, q: np.ndarray) -> None:
        """Put the sliders at `q` (rad) without it counting as a user edit."""

    def set_object(
        self,
        hand: HandModel,
        choices: tuple[str, ...] | None,
        inputs: ObjectInputs | None,
        pose: tuple[tuple[float, ...], tuple[float, ...]] | None,
    ) -> None:
        """Update the object picker's choices / fields / gizmo pose (None: leave as is)."""

    def set_volumes(self, volumes: Mapping[str, float]) -> None:
        """The volume (m³) of each object entry that is a watertight mesh: its mass follows a density there."""

    def set_load_case(self, load: LoadCase) -> None:
        """Put the Forces tab's margin and gravity at a preset's, without it counting as a user edit."""

    def show_result(self, session_id: int, hand: HandModel, result: SessionResult) -> Drawn:
        """Draw a finished pass (or an on-demand plan); return what was drawn."""

    def show_quality(self, plan: GraspPlan) -> None:
        """Show ε, force closure and payload of `plan` (a plan with quality)."""

    def read_pin(self) -> Pin | None:
        """The Forces tab's pin for the pin check (None: the check is off); InvalidInputError if out of range."""

    def show_pins(self, content: str) -> None:
        """The pin check's bars (HTML, `app.workbench.pin_bars`), or empty."""

    def show_error(self, session_id: int, message: str, hand: HandModel | None) -> None:
        """Tell the user a pass failed, and put the picker back on `hand`."""

    def show_message(self, where: str, message: str) -> None:
        """A problem with the user's input: `where` is fields (object fields), object (upload, closing,
        planning), plots, scene (scene files, undo, exports), hand (a hand upload refused) or hand_preview (adding
        it failed); empty clears it."""

    def show_progress(self, label: str, slot: str = "job") -> None:
        """Slow work running (`label`), or done (empty), in `slot`: "job" (the worker's) or "hand" (a newly
        picked hand loading, on the pass's thread)."""

    def show_plot(self, key: str, figure: Any) -> None:
        """Show a plotly figure: 'torques', 'force_map' (Plots tab) or 'utilisation' (Forces tab)."""

    def set_settings(self, settings: PlanSettings) -> None:
        """Put the Forces tab at `settings`, without it counting as a user edit."""

    def show_history(self, undo: int, redo: int) -> None:
        """How many steps undo and redo can take."""

    def show_link(self, path: str) -> None:
        """Show the link (a path on this server) that reopens the tab's scene."""

    def send_file(self, name: str, data: bytes) -> None:
        """Let the browser download `data` as the file `name`."""

    def render_png(self) -> bytes:
        """A PNG of the scene as the tab's camera sees it (blocks until the browser rendered it)."""

    def scene_state(self) -> SceneState | None:
        """The tab's camera and gizmo (None before the browser reported its camera)."""

    def read_grasp_inputs(self) -> GraspSearchInputs:
        """The Grasps tab's metric, budget and fingers; InvalidInputError naming a bad field."""

    def show_grasps(self, rows: Sequence[GraspRow], selected: int | None, message: str) -> None:
        """The Grasps tab's ranked list (best first), the selected entry, and a message (Markdown)."""

    def show_grasp_progress(self, fraction: float | None) -> None:
        """The Grasps tab's progress bar at `fraction` (0–1) while a search runs; None: no search runs."""

    def read_design_inputs(self) -> DesignInputs:
        """The Design tab's population, generations, seed and transmission band; InvalidInputError if bad."""

    def show_design(self, run: DesignRun | None, picked: int | None, message: str) -> None:
        """The Design tab's run (its front, the design `picked` marked; None: none yet) and a message."""

    def show_design_progress(self, fraction: float | None) -> None:
        """The Design tab's progress bar at `fraction` (0–1) while a run runs; None: no run."""
