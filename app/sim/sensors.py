"""Simulated pressure sensors at a hand's sensor sites (hand.toml `[[sensors]]`, document 004's F_ij pads).

Each site becomes a MuJoCo box *site* (the pad: `SensorSite.half_size`, else `SensorSettings.pad_half_size`, in
the site frame, centred on the site so it reaches a few mm both sides of the surface) carrying a MuJoCo `touch`
sensor. Why MuJoCo's touch sensor and not our own sum over contacts: MuJoCo already sums the normal force of every
contact of the pad's body whose point lies inside the pad's volume, in C, once per step; a pad then reads what a
real pad reads (a contact beside the pad, e.g. on the back of the phalanx, is not sensed). The test
`tests/sim/test_sensors.py` checks it against the contact forces inside each pad computed from `data.contact`.

What a controller sees (`SensorBank`): the touch force averaged over each sample period (an integrating ADC: contact
chatter faster than the sample rate — a light phalanx bouncing at 50 Hz on a stiff object, seen here — is not
aliased into the readings), sampled at `sample_rate`, available `latency` s later, plus Gaussian noise (σ `noise`,
a seeded generator), quantised to `resolution` and clipped to [0, `range`].
Document 004 states none of these; the defaults are an assumption (a thin-film force-sensing resistor read by a
12-bit ADC over 10 N at 100 Hz, as on hobby hands) stated in the README.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np

from app.core.errors import InvalidInputError
from app.core.hand import HandModel
from app.core.rotations import wxyz_from_matrices

PAD_HALF_SIZE = (0.024, 0.009, 0.005)  # m: 48 mm along the segment, 18 mm across, ±5 mm about the surface
MAX_SAMPLE_RATE = 10_000.0  # Hz
MAX_LATENCY = 1.0  # s
MAX_RANGE = 1000.0  # N


@dataclass(frozen=True)
class SensorSettings:
    """The pads' characteristics (every site alike). SI units. Defaults: assumed, 004 gives none."""

    range: float = 10.0
    """N, full scale: readings are clipped to [0, range]."""
    resolution: float = 10.0 / 4096
    """N, quantisation step (12-bit ADC over the range); 0: none."""
    noise: float = 0.002
    """N, standard deviation of the Gaussian noise added to each sample; 0: none."""
    sample_rate: float = 100.0
    """Hz, how often a pad is read."""
    latency: float = 0.01
    """s, from a sample to the controller seeing it (>= one timestep: the step computes the sample)."""
    seed: int = 0
    """Seed of the noise generator (the same seed, the same noise)."""
    pad_half_size: tuple[float, float, float] = PAD_HALF_SIZE
    """m, pad box half-extents in the site frame (x along the segment, z the outward normal), unless the site
    declares its own `size`."""

    def check(self, timestep: float) -> None:
        """Raise InvalidInputError naming the first setting out of its bounds."""
        bounds = (
            ("range", self.range, 0.0, MAX_RANGE, False),
            ("resolution", self.resolution, 0.0, self.range, True),
            ("noise", self.noise, 0.0, self.range, True),
            ("sample_rate", self.sample_rate, 0.0, min(MAX_SAMPLE_RATE, 1.0 / timestep), False),
            ("latency", self.latency, 0.0, MAX_LATENCY, True),
        )
        for name, value, lo, hi, closed in bounds:
            ok = math.isfinite(value) and (value >= lo if closed else value > lo) and value <= hi
            if not ok:
                bracket = "[" if closed else "("
                raise InvalidInputError(
                    f"sensors.{name} must be in {bracket}{lo:g}, {hi:g}], got {value}", field=f"sensors.{name}"
                )
        half = np.asarray(self.pad_half_size, dtype=float)
        if half.shape != (3,) or not np.all(np.isfinite(half)) or not np.all((half > 0) & (half <= 0.1)):
            raise InvalidInputError(
                f"sensors.pad_half_size must be three half-extents in (0, 0.1] m, got {self.pad_half_size}",
                field="sensors.pad_half_size",
            )

    def every(self, timestep: float) -> int:
        """Steps between two samples (>= 1)."""
        return max(1, int(round(1.0 / (self.sample_rate * timestep))))


def add_pads(spec: Any, hand: HandModel, bodies: dict[str, Any], settings: SensorSettings) -> tuple[str, ...]:
    """A box site and a touch sensor per sensor site whose link is a body; the names of the sites added."""
    names = []
    for s in hand.sensors:
        if s.link not in bodies:
            continue
        T = np.asarray(s.T_link_site, dtype=float)
        half = s.half_size or settings.pad_half_size
        bodies[s.link].add_site(
            name=f"pad/{s.name}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=np.asarray(half, dtype=float),
            pos=T[:3, 3].copy(),
            quat=wxyz_from_matrices(T[:3, :3])[0],
        )
        spec.add_sensor(
            name=f"touch/{s.name}",
            type=mujoco.mjtSensor.mjSENS_TOUCH,
            objtype=mujoco.mjtObj.mjOBJ_SITE,
            objname=f"pad/{s.name}",
        )
        names.append(s.name)
    return tuple(names)


class SensorBank:
    """The pads as a controller reads them: sampled, delayed, noisy, quantised, clipped."""

    def __init__(self, n_sites: int, settings: SensorSettings, timestep: float) -> None:
        self.settings = settings
        self.every = settings.every(timestep)
        self._rng = np.random.default_rng(settings.seed)
        self._queue: deque[tuple[float, np.ndarray]] = deque()
        self._current = np.zeros(n_sites)
        self._sum = np.zeros(n_sites)
        self._count = 0

    def step(self, t: float, force: np.ndarray) -> None:
        """The true pad forces (N) of the step from time `t`; every `every` steps their mean is a sample."""
        self._sum += force
        self._count += 1
        if self._count == self.every:
            self.sample(t, self._sum / self._count)
            self._sum[:] = 0.0
            self._count = 0

    def sample(self, t: float, force: np.ndarray) -> None:
        """A sample of the pad forces (N) taken at time `t`."""
        s = self.settings
        value = force + (self._rng.normal(0.0, s.noise, force.shape) if s.noise > 0 else 0.0)
        if s.resolution > 0:
            value = np.round(value / s.resolution) * s.resolution
        self._queue.append((t + s.latency, np.clip(value, 0.0, s.range)))

    def read(self, t: float) -> np.ndarray:
        """(n_sites,) N: the newest sample available at time `t` (zeros before the first)."""
        queue = self._queue
        while queue and queue[0][0] <= t + 1e-12:
            self._current = queue.popleft()[1]
        return self._current
