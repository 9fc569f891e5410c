"""SimResult: what a run returns — sampled series, every contact, events, a steady-state summary, the static plan.

Contact frame as in the core: the normal points into the object; `normal_force` >= 0 is the force the hand link
pushes the object with along it, `tangential_force` the magnitude of the friction force. World forces act on the
object. Per-link sums are over the hand links that carry collision geometry (`SimSeries.links`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.sim.phases import PhaseEvent

INDETERMINATE = (
    "A power grasp is statically indeterminate: many force splits hold the object. The simulated split follows "
    "the contact compliance and solver settings (SimSettings); the static plan's is the SOCP optimum. Neither is "
    "'the' contact force."
)


@dataclass(frozen=True, eq=False)
class ContactTable:
    """Every recorded contact, flattened over samples (K rows)."""

    sample: np.ndarray  # (K,) index into SimSeries.t
    link: np.ndarray  # (K,) index into SimSeries.links
    position: np.ndarray  # (K, 3) m, world
    normal: np.ndarray  # (K, 3) unit, world, into the object
    normal_force: np.ndarray  # (K,) N
    tangential_force: np.ndarray  # (K,) N, magnitude
    penetration: np.ndarray  # (K,) m, > 0 inside the object
    force_world: np.ndarray  # (K, 3) N, world: the force the hand link applies to the object (normal + friction)


@dataclass(frozen=True, eq=False)
class SimSeries:
    """Sampled series (T samples at SimSettings.sample_rate); arrays in the hand's actuated / joint order."""

    t: np.ndarray  # (T,) s
    q: np.ndarray  # (T, n_act) rad, actuated joints
    dq: np.ndarray  # (T, n_act) rad/s
    ddq: np.ndarray  # (T, n_act) rad/s², the acceleration the step from this sample computed (MuJoCo qacc)
    q_joints: np.ndarray  # (T, n_joints) rad, every movable joint (couplings as simulated)
    tau: np.ndarray  # (T, n_act) N·m, motor torques
    object_position: np.ndarray  # (T, 3) m, world, object frame origin
    object_wxyz: np.ndarray  # (T, 4)
    links: tuple[str, ...]  # links with collision geometry (columns of the per-link arrays)
    fingers: tuple[str | None, ...]  # finger of each link (None: palm)
    link_normal_force: np.ndarray  # (T, n_links) N, summed normal force per link
    link_force_world: np.ndarray  # (T, n_links, 3) N, summed world force on the object per link
    contacts: ContactTable = field(repr=False)
    sensor_sites: tuple[str, ...] = ()  # the hand's sensor sites with a pad (columns of `sensors`)
    sensors: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)  # (T, n_sites) N, readings
    # as a controller sees them (sampled, delayed, noisy, quantised; app.sim.sensors)
    sensor_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)  # (T, n_sites) N, the
    # true normal force inside each pad (MuJoCo touch sensor) at the sample's instant
    ctrl: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), repr=False)  # (T, n_act) actuator inputs
    # (servo targets rad / motor torques N·m) in force during the step from the sample


@dataclass(frozen=True)
class FirstTouch:
    link: str
    finger: str | None
    t: float  # s


@dataclass(frozen=True)
class Events:
    first_touch: tuple[FirstTouch, ...]  # in time order
    slip_t: float | None  # s, when the object had moved slip_threshold relative to the palm (None: never)
    drop_t: float | None  # s, when it was drop_distance away with no contact (None: never)
    phases: tuple[PhaseEvent, ...] = ()  # grasp phases entered, in order (closed-loop runs with phase rules)


@dataclass(frozen=True)
class Summary:
    """The run's end state; "steady" quantities average the last 10 % of the samples."""

    held: bool  # neither slipped nor dropped
    object_displacement: float  # m, |final - initial| object position
    slip: float  # m, largest object displacement relative to the palm after `slip_from`
    slip_from: float  # s, when the drive stopped changing (the grasp is judged from then on)
    max_penetration: float  # m, deepest contact after `slip_from`
    peak_penetration: float  # m, deepest contact over the whole run (impacts)
    forces_per_link: dict[str, float]  # N, steady normal force per link (links in contact)
    coupling_residual: float  # rad, largest |q_coupled - (m q_source + o)| after `slip_from`


@dataclass(frozen=True)
class StaticComparison:
    """The static plan (app.core.plan.plan_grasp) at the settled pose, beside the simulated forces."""

    status: str  # feasible | infeasible | penetrating
    reason: str
    forces_per_link: dict[str, float]  # N, SOCP normal force summed per link
    simulated_per_link: dict[str, float]  # N, the run's steady forces (Summary.forces_per_link)
    max_payload: float | None  # kg, the plan's maximum payload (None: not computed)
    caveat: str = INDETERMINATE


@dataclass(frozen=True, eq=False)
class SimResult:
    status: str  # done | failed | cancelled
    reason: str  # empty when done; else what happened and what to change
    series: SimSeries | None
    events: Events | None
    summary: Summary | None
    static_plan: StaticComparison | None
    warnings: tuple[str, ...]
    drive: str  # the drive, in words
    duration: float  # s simulated
    steps: int
    wall_time: float  # s, the stepping loop (recording included)
    loop_cpu_time: float = 0.0  # s, the same loop in CPU time of the running thread
    controller: str = ""  # the closed-loop controller, in words ("" open loop)
    target_force: float | None = None  # N, the phase rules' total-force target F_q (None: no phase rules)
