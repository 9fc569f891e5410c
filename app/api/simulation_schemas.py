"""Request and response bodies of `/api/v1/simulations` (issue 14): SI units, quaternions (w, x, y, z).

A simulation request has the grasp-plan request's hand, pose, object, friction and gravity fields (so a document
preset's `plan` body from `GET /hands/{id}` with `close` left out and a `duration` added is valid), plus the run's
`duration`, `dt`, `sample_rate` and `drive`.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field

from app.api.errors import ErrorDetail
from app.api.schemas import MAX_FINGERS, Finite, Friction, In, JointValues, Name, ObjectSpec, Out, Pose, Vec3, Wrench
from app.core import defaults
from app.sim.cffca import CffcaParams, PiParams
from app.sim.control import DEFAULT_RATE
from app.sim.sensors import SensorSettings

MAX_DURATION = 30.0  # s of simulated time per run
MAX_STEPS = 60_000  # steps per run (duration / dt)
MAX_TABLE_SAMPLES = 10_000
MAX_TABLE_JOINTS = 64


class StepInput(In):
    """ADAMS STEP(t, t0, v0, t1, v1): v0 until t0, v1 after t1, a cubic blend between."""

    step: Annotated[list[Finite], Field(min_length=4, max_length=4)] = Field(
        description="[t0 s, v0, t1 s, v1]; v in N·m (torques) or rad (servo targets)", examples=[[0, 0.1, 2, 0.7]]
    )


JointInput = Finite | StepInput
JointInputs = Annotated[dict[Name, JointInput], Field(max_length=512)]


class DocumentDrive(In):
    """How the hand's document closes it: 001's STEP torques (quad4), 002's proximal → medial → distal sequence
    (tri9), otherwise a servo toward the pose that closing until contact finds."""

    kind: Literal["document"] = Field("document", description="the document's close")


class TorqueDrive(In):
    """Torque motors on the named actuated joints (clipped to their torque limits); the others servo-hold the
    start pose."""

    kind: Literal["torques"] = Field(description="torque motors")
    torques: JointInputs = Field(description="N·m per actuated joint: a number or a STEP")


class ServoDrive(In):
    """Position servos on every actuated joint (force clipped to the torque limit)."""

    kind: Literal["servo"] = Field(description="position servos")
    targets: JointInputs = Field(
        default_factory=dict, description="rad per actuated joint: a number or a STEP; unnamed joints hold the start"
    )
    kp: float | None = Field(None, gt=0, le=1e4, description="N·m/rad; default 10 × each joint's torque limit")
    kv: float | None = Field(None, ge=0, le=1e3, description="N·m·s/rad; default kp × 20 ms")


class PlanDrive(In):
    """The static plan at the start pose (POST /grasp-plans' forces): its motor torques plus the hand's gravity
    torques, ramped in over 50 ms, as motors; the hold test of that plan."""

    kind: Literal["plan"] = Field(description="the static plan's torques")
    servo: bool = Field(False, description="servos at the start pose preloaded with the torques instead of motors")


class TableDrive(In):
    """A table of samples, linearly interpolated, held past its ends."""

    kind: Literal["table"] = Field(description="a table of samples")
    mode: Literal["torque", "servo"] = Field("torque", description="values are N·m (torque) or rad (servo)")
    joints: Annotated[list[Name], Field(min_length=1, max_length=MAX_TABLE_JOINTS)] = Field(
        description="actuated joints, the columns of `values`; the others servo-hold the start pose"
    )
    t: Annotated[list[Finite], Field(min_length=1, max_length=MAX_TABLE_SAMPLES)] = Field(description="s, increasing")
    values: Annotated[
        list[Annotated[list[Finite], Field(max_length=MAX_TABLE_JOINTS)]], Field(max_length=MAX_TABLE_SAMPLES)
    ] = Field(description="one row per time, one column per joint")


Drive = Annotated[DocumentDrive | TorqueDrive | ServoDrive | PlanDrive | TableDrive, Field(discriminator="kind")]


class NoController(In):
    """Open loop: the actuators follow `drive`."""

    kind: Literal["none"] = Field(default="none", description="open loop")


class ForceControllerBase(In):
    """What document 004's force controllers regulate: ΣF over every pad toward `target` (app.sim.cffca)."""

    target: float | None = Field(
        default=None, gt=0, le=1000.0, allow_inf_nan=False, description="N, F_q; default G / f = m |g| / μ (004)"
    )
    fingers: list[Name] | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_FINGERS,
        description="fingers that close; default close_fingers, else all",
    )
    strategy: Literal["power", "precision"] | None = Field(
        default=None,
        description="power: MP, then PIP, then DIP per finger; precision: all at once; default power with more "
        "than two fingers",
    )
    rate: float = Field(
        default=DEFAULT_RATE, gt=0, le=1000.0, allow_inf_nan=False, description="Hz, controller calls (<= 1 / dt)"
    )
    release_at: float | None = Field(
        default=None,
        ge=0,
        le=MAX_DURATION,
        allow_inf_nan=False,
        description="s, open the hand from then on (phase release)",
    )


class CffcaController(ForceControllerBase):
    """Document 004's CFFCA: our fuzzy reading of its printed rules (README "Closed-loop control")."""

    kind: Literal["cffca"] = Field(description="004's contact force feedback control")
    speed: float = Field(
        default=CffcaParams.speed, gt=0, le=10.0, allow_inf_nan=False, description="rad/s, servo speed forward"
    )
    slow: float = Field(
        default=CffcaParams.slow, gt=0, le=1.0, allow_inf_nan=False, description="fraction of speed, −0.5 ≤ ΔF/F_q < 0"
    )
    reverse: float = Field(
        default=CffcaParams.reverse,
        gt=0,
        le=1.0,
        allow_inf_nan=False,
        description="fraction of speed back, ΔF > 0.1 F_q",
    )
    blend: float = Field(
        default=CffcaParams.blend, gt=0, le=0.1, allow_inf_nan=False, description="membership ramp width (units of F_q)"
    )
    ec_gain: float = Field(
        default=CffcaParams.ec_gain, ge=0, le=10.0, allow_inf_nan=False, description="s, e + ec_gain·ec (0: as printed)"
    )


class PiController(ForceControllerBase):
    """The PI baseline on the same setpoint, joints and speed limit."""

    kind: Literal["pi"] = Field(description="PI force control")
    speed: float = Field(default=PiParams.speed, gt=0, le=10.0, allow_inf_nan=False, description="rad/s, speed limit")
    ki: float = Field(
        default=PiParams.ki, gt=0, le=100.0, allow_inf_nan=False, description="integral gain (speed fraction per e)"
    )
    kp: float = Field(default=PiParams.kp, ge=0, le=1.0, allow_inf_nan=False, description="rad per unit e = ΔF / F_q")


ControllerSpec = Annotated[NoController | CffcaController | PiController, Field(discriminator="kind")]


class SensorsIn(In):
    """The pads at the hand's sensor sites (app.sim.sensors; document 004 states none of these: assumed)."""

    range: float = Field(
        default=SensorSettings.range, gt=0, le=1000.0, allow_inf_nan=False, description="N, full scale"
    )
    resolution: float = Field(
        default=SensorSettings.resolution, ge=0, le=1000.0, allow_inf_nan=False, description="N, quantisation step"
    )
    noise: float = Field(
        default=SensorSettings.noise, ge=0, le=1000.0, allow_inf_nan=False, description="N, noise standard deviation"
    )
    sample_rate: float = Field(
        default=SensorSettings.sample_rate, gt=0, le=1000.0, allow_inf_nan=False, description="Hz (<= 1 / dt)"
    )
    latency: float = Field(
        default=SensorSettings.latency, ge=0, le=1.0, allow_inf_nan=False, description="s, sample to controller"
    )
    seed: int = Field(default=SensorSettings.seed, ge=0, le=2**31 - 1, description="noise seed")
    pad_half_size: Annotated[list[Annotated[float, Field(gt=0, le=0.1)]], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: list(SensorSettings.pad_half_size),
        description="m, pad box half-extents in the site frame (sites may declare their own `size`)",
    )


class Physics(In):
    """The solver and contact settings a run may change (app.sim.settings.SimSettings; defaults stated there)."""

    cone: Literal["elliptic", "pyramidal"] = Field(default="elliptic", description="friction cone")
    impratio: float = Field(
        default=1.0, ge=1.0, le=100.0, allow_inf_nan=False, description="frictional / normal impedance"
    )
    noslip_iterations: int = Field(default=0, ge=0, le=100, description="MuJoCo's noslip pass (0: off)")
    contact_time_constant: float = Field(
        default=0.004, ge=0.002, le=0.1, allow_inf_nan=False, description="s, contact stiffness (solref[0]; >= 2 dt)"
    )
    contact_damping_ratio: float = Field(
        default=1.0, gt=0, le=10.0, allow_inf_nan=False, description="contact solref[1]"
    )
    contact_condim: Literal[3, 4] = Field(
        default=3, description="3: point contacts with friction; 4: soft-finger pads (torsional friction too)"
    )
    torsional_friction: float = Field(
        default=0.0,
        ge=0.0,
        le=0.05,
        allow_inf_nan=False,
        description="m, torsional friction coefficient with contact_condim 4 ((2/3) μ a for a pad patch of radius a; "
        "004's experiments: 0.0004)",
    )
    gravity_compensation: bool = Field(
        default=False,
        description="the actuators carry the hand's own weight (MuJoCo gravcomp through the actuators, within "
        "their force limits), as a geared servo hand's does; 004's experiments: true",
    )


class SimulationRequest(In):
    """A run: the hand at `q` (closed first if `close`), the object at rest at its pose, `drive` for `duration` s."""

    model_config = {
        "json_schema_extra": {
            "examples": [
                {
                    "hand_id": "quad4",
                    "q": {"thumb_abd": 0.0},
                    "close_fingers": ["thumb", "index", "middle", "ring"],
                    "object": {
                        "kind": "cylinder",
                        "size": [0.035, 0.288716450053],
                        "mass": 3.0,
                        "mu": 0.5,
                        "pose": {"position": [0.0475, 0.0, 0.1], "quaternion": [0.7071068, 0.7071068, 0.0, 0.0]},
                    },
                    "friction": {"mu": 0.5, "margin": 1.2},
                    "gravity": [-9.81, 0.0, 0.0],
                    "duration": 6.0,
                }
            ]
        }
    }

    hand_id: Name = Field(description="hand id (GET /hands)")
    q: JointValues = Field(default_factory=dict)
    close: bool = Field(False, description="start from the pose closing until contact finds (static), not from `q`")
    close_fingers: list[Name] | None = Field(
        None, min_length=1, max_length=MAX_FINGERS, description="fingers that close (default drive, `close`)"
    )
    hand_pose: Pose = Field(default_factory=Pose, description="hand base in the world")
    object: ObjectSpec = Field(description="primitive, preset or uploaded mesh, with pose and mass")
    friction: Friction = Field(default_factory=Friction, description="μ (default the object's) and the plan's λ")
    gravity: Vec3 = Field(default=list(defaults.GRAVITY), description="m/s², world frame")
    external_wrench: Wrench = Field(
        default_factory=lambda: [0.0] * 6, description="[fx, fy, fz, mx, my, mz] N, N·m on the object at its COM"
    )
    duration: float = Field(gt=0, le=MAX_DURATION, allow_inf_nan=False, description=f"s, at most {MAX_DURATION:g}")
    dt: float = Field(0.002, gt=0, le=0.01, allow_inf_nan=False, description="s, timestep")
    sample_rate: float = Field(100.0, gt=0, le=1000.0, allow_inf_nan=False, description="Hz, recorded samples")
    physics: Physics = Field(default_factory=Physics, description="solver and contact settings")
    drive: Drive = Field(
        default_factory=lambda: DocumentDrive(kind="document"),
        description="what the motors do; default the document's close (with a controller: only a servo drive's "
        "kp / kv are used)",
    )
    controller: ControllerSpec = Field(
        default_factory=lambda: NoController(kind="none"), description="closed loop: none | cffca | pi"
    )
    sensors: SensorsIn = Field(default_factory=SensorsIn, description="the pads' characteristics")
    lift_at: float | None = Field(
        None,
        ge=0,
        le=MAX_DURATION,
        allow_inf_nan=False,
        description="s: until then the object is held by a soft holder without gravity; then it is let go and "
        "gravity comes in over 0.2 s (a lift; the grasp is judged from then on)",
    )


class SimulationCreated(Out):
    """A run was accepted."""

    id: str = Field(description="the run's id: GET /simulations/{id}")
    status: Literal["queued", "running", "done", "failed"] = Field(description="queued, or already running / done")


class FirstTouchOut(Out):
    """A link's first contact with the object."""

    link: str = Field(description="hand link")
    finger: str | None = Field(description="its finger (null: palm)")
    t: float = Field(description="s")


class PhaseOut(Out):
    """A grasp phase's start."""

    phase: Literal["approach", "contact", "loading", "holding", "release"] = Field(description="004's phase")
    t: float = Field(description="s")


class EventsOut(Out):
    """Part of a simulation result."""

    first_touch: list[FirstTouchOut] = Field(description="each link's first contact, in time order")
    slip_t: float | None = Field(description="s, when the object had moved 2 mm relative to the palm; null: never")
    drop_t: float | None = Field(description="s, when it was 5 cm away with no contact; null: never")
    phases: list[PhaseOut] = Field(description="grasp phases entered, in order (closed loop)")


class SummaryOut(Out):
    """Part of a simulation result."""

    held: bool = Field(description="neither slipped nor dropped")
    object_displacement: float = Field(description="m, final - initial object position")
    slip: float = Field(description="m, largest object motion relative to the palm after `slip_from`")
    slip_from: float = Field(description="s, when the drive stopped changing")
    max_penetration: float = Field(description="m, deepest contact after `slip_from`")
    peak_penetration: float = Field(description="m, deepest contact over the run (impacts)")
    forces_per_link: dict[str, float] = Field(description="N, steady normal force per link (last 10 % of samples)")
    coupling_residual: float = Field(description="rad, largest coupled-joint error after `slip_from`")


class StaticPlanOut(Out):
    """Part of a simulation result."""

    status: str = Field(description="feasible | infeasible | penetrating (or failed)")
    reason: str = Field(description="why not feasible, in words (empty when feasible)")
    forces_per_link: dict[str, float] = Field(description="N, SOCP normal force per link at the settled pose")
    simulated_per_link: dict[str, float] = Field(description="N, the run's steady forces, for comparison")
    max_payload: float | None = Field(description="kg; null if not computed or unbounded")
    caveat: str = Field(description="why the two splits differ: a power grasp is statically indeterminate")


class SeriesOut(Out):
    """Part of a simulation result."""

    t: list[float] = Field(description="s")
    joint_names: list[str] = Field(description="actuated joints, the columns of q and tau")
    q: list[list[float]] = Field(description="rad, per sample")
    tau: list[list[float]] = Field(description="N·m, motor torques per sample")
    torque_limits: list[float] = Field(description="N·m per actuated joint (the default where the hand has none)")
    object_position: list[list[float]] = Field(description="m, world")
    object_quaternion: list[list[float]] = Field(description="(w, x, y, z)")
    links: list[str] = Field(description="links with collision geometry, the columns of link_normal_force")
    link_normal_force: list[list[float]] = Field(description="N, summed normal force per link per sample")
    sensor_sites: list[str] = Field(description="the hand's sensor sites, the columns of sensors")
    sensors: list[list[float]] = Field(description="N, pad readings per sample (as the controller sees them)")
    sensor_force: list[list[float]] = Field(description="N, true normal force inside each pad per sample")


class SimContactOut(Out):
    """One contact of the run's last sample."""

    link: str = Field(description="hand link")
    finger: str | None = Field(description="its finger (null: palm)")
    position: list[float] = Field(description="m, world")
    normal: list[float] = Field(description="unit, world, into the object")
    normal_force: float = Field(description="N")
    tangential_force: float = Field(description="N, magnitude")
    penetration: float = Field(description="m, > 0 inside the object")


class SimulationResult(Out):
    """What a finished run returns."""

    drive: str = Field(description="the drive, in words")
    controller: str = Field(description="the closed-loop controller, in words (empty: open loop)")
    target_force: float | None = Field(description="N, the force controller's F_q (null: open loop)")
    warnings: list[str] = Field(description="what to read beside the result (assumed torque limits, massless links)")
    duration: float = Field(description="s simulated")
    steps: int = Field(description="steps taken")
    wall_time: float = Field(description="s the stepping took")
    events: EventsOut = Field(description="first touches, slip, drop")
    summary: SummaryOut = Field(description="the settled state")
    static_plan: StaticPlanOut | None = Field(
        description="the static plan at the settled pose, beside the run's forces"
    )
    contacts: list[SimContactOut] = Field(description="the contacts of the last sample")
    series: SeriesOut = Field(description="the sampled series (also GET /simulations/{id}/series.csv)")


class SimulationState(Out):
    """A run's state."""

    id: str = Field(description="the run's id")
    status: Literal["queued", "running", "done", "failed"] = Field(description="queued | running | done | failed")
    progress: float = Field(ge=0, le=1, description="fraction of the steps done")
    result: SimulationResult | None = Field(description="when done")
    error: ErrorDetail | None = Field(description="when failed: what happened and what to change")
