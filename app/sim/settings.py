"""SimSettings: the physics and recording choices of a MuJoCo run, stated once (see the README's Simulation section).

Why these values (measured here on quad4 + its 3 kg cylinder, MuJoCo 4.2):
- `timestep` 2 ms with the `implicitfast` integrator: 0.5 ms gave the same steady forces (DESIGN.md).
- MuJoCo's constraints are soft, and how far one is violated scales with the acceleration the pushing force
  would give: a 0.07 N·m motor on a 20 g phalanx (~7000 rad/s²) overran its joint limit by 0.4 rad, and a
  coupled DIP lagged its PIP by 0.06 rad, with MuJoCo's defaults (solref 20 ms, solimp 0.9 … 0.95). So contacts,
  couplings and joint limits all get solref (4 ms, critically damped) and solimp (0.99 … 0.999 over 1 mm): the
  violation scales with (1 − d) T², ~400 times less. A time constant below two timesteps makes MuJoCo soften it
  again, so 4 ms is the floor at 2 ms steps. Measured: penetration and coupling residuals in the README tables.
- Elliptic friction cones (`cone`), `impratio` 1 and no noslip pass: a power grasp is statically indeterminate,
  and these choices change how its load splits among the contacts; the split is compliance's, not "the" one.
"""

from __future__ import annotations

from dataclasses import dataclass

DEFAULT_TORQUE_LIMIT = 1.0  # N·m: a motor whose limit the hand file does not give pushes at most this (flagged)


@dataclass(frozen=True)
class SimSettings:
    """Physics, drive and recording settings of one simulation. All SI."""

    timestep: float = 0.002
    """s, integration step."""
    sample_rate: float = 100.0
    """Hz, how often the series are recorded (rounded to a whole number of steps)."""
    integrator: str = "implicitfast"
    """MuJoCo integrator: euler | implicitfast | implicit | rk4."""
    cone: str = "elliptic"
    """Friction cone: elliptic | pyramidal."""
    impratio: float = 1.0
    """Ratio of frictional to normal constraint impedance (MuJoCo `impratio`)."""
    iterations: int = 100
    """Constraint-solver iterations per step (Newton solver)."""
    tolerance: float = 1e-10
    """Constraint-solver tolerance."""
    noslip_iterations: int = 0
    """Extra noslip iterations (0: off, MuJoCo's default)."""
    contact_condim: int = 3
    """MuJoCo condim of the hand–object contacts: 3 (point contacts with friction) or 4 (soft finger: also
    torsional friction about the normal, `torsional_friction`)."""
    torsional_friction: float = 0.0
    """m, MuJoCo's torsional friction coefficient (condim 4): the largest moment about the normal is this × the
    normal force (a pressure patch of radius a at friction μ: (2/3) μ a)."""
    contact_solref: tuple[float, float] = (0.004, 1.0)
    """(time constant s, damping ratio) of every hand–object contact."""
    contact_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)
    """MuJoCo solimp of the contacts: (d0, dwidth, width m, midpoint, power)."""
    equality_solref: tuple[float, float] = (0.004, 1.0)
    """(time constant s, damping ratio) of the coupling constraints (a coupled joint following its source)."""
    equality_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)
    """MuJoCo solimp of the coupling constraints."""
    limit_solref: tuple[float, float] = (0.004, 1.0)
    """(time constant s, damping ratio) of the joint-limit constraints."""
    limit_solimp: tuple[float, float, float, float, float] = (0.99, 0.999, 0.001, 0.5, 2.0)
    """MuJoCo solimp of the joint limits."""
    fixture_solref: tuple[float, float] = (0.02, 1.0)
    """(time constant s, damping ratio) of the weld holding the object until a lift (`simulate(fixed_until=)`):
    soft, a compliant holder, so the fingers' forces balance on the object as they would on a free one."""
    joint_damping: float = 0.0
    """N·m·s/rad viscous damping on every hand joint (0: none, as in the static model)."""
    default_torque_limit: float = DEFAULT_TORQUE_LIMIT
    """N·m for a motor whose limit is unknown (the result's warnings say which joints used it)."""
    gravity_compensation: bool = False
    """The actuators carry the hand's own weight (MuJoCo `gravcomp` on every hand link, through the actuators:
    `actuatorgravcomp`, so it counts against their force limits), as a geared servo hand's own stiffness does;
    False: the servos' kp alone holds the fingers up (dhmn5's abduction servos sag 0.05 rad under the fingers'
    weight, taking a pinched pencil 7 mm down with them)."""
    hand_collisions: bool = False
    """Collide hand links with each other (False: only hand–object and palm–object contacts)."""
    max_steps: int = 200_000
    """Refuse a run of more steps than this (duration / timestep)."""
    explosion_speed: float = 100.0
    """m/s: a faster object means the run diverged (free fall reaches 10 m/s in a second)."""
    explosion_joint_speed: float = 2000.0
    """rad/s: a faster hand joint means the run diverged (a light phalanx hitting its limit can reach ~100)."""
    slip_threshold: float = 0.002
    """m: the object moving this far relative to the palm after the grasp formed is a slip."""
    drop_distance: float = 0.05
    """m: the object this far from its start with no hand contact is dropped."""

    def steps(self, duration: float) -> int:
        """Number of steps of a run of `duration` s."""
        return int(round(duration / self.timestep))

    def record_every(self) -> int:
        """Steps between two recorded samples (>= 1)."""
        return max(1, int(round(1.0 / (self.sample_rate * self.timestep))))
