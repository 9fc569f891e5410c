"""Transmission: how a hand's motors move its joints and which torques its passive joints carry.

A hand has configuration coordinates q (`HandModel.actuated_names`: the joints a user sets, one slider
each), joint coordinates (Pinocchio's q, couplings applied) and motors θ. Every consumer goes through the
one interface here:

- joints:  q_joints = S q + offset, a constant linear map (today's `<mimic>` couplings, `joints`/`S`);
- motors:  θ = θ(q) (`motor_angles`) with the velocity map A(q) = dθ/dq (`motor_jacobian`, n_motors × n_q);
- statics: the torques on the coordinates are τ = A(q)ᵀ t − τ_s(q) (+ stop reactions), t the motor torques,
  τ_s the passive springs' torques (`coordinate_torques`, `spring_torques`);
- free motion: q(θ) with every passive joint held by its spring on its stop (`free_configuration`) and its
  velocity map dq/dθ (`free_jacobian`).

A **linear** transmission has one motor per coordinate (θ = q, A = I, no springs): every result is today's.
A **linkage** transmission drives a finger's three coordinates θ1, θ2, θ3 with one motor through document
003's two four-bars (`app.core.linkage`): θa = θ1 + α1(θ2, θ3), A's row = the transmission matrix's first row
[1, R1, R1 R2]; θ2, θ3 are passive, pushed toward their lower stops by springs. In 003's pinch mode the
parallel four-bar locks θ2, θ3 to the proximal phalanx: the finger is one body, A's row = [1, 0, 0] and the
lock (not a spring) carries θ2's and θ3's torques. Configurations where a loop cannot close or the linkage
is at a dead point raise UnassemblableError / SingularConfigurationError (never clamped).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, cast

import numpy as np

from app.core.errors import InvalidInputError
from app.core.linkage import finger as linkage
from app.core.linkage.finger import LinkageFinger
from app.core.linkage.statics import spring_torques as linkage_spring_torques

MODES = ("enveloping", "pinch")  # 003's two grasp modes: spring-loaded self-adaptive, parallel four-bar
STOP_TOLERANCE = 1e-9  # rad: a passive joint this close to a stop rests on it


@dataclass(frozen=True)
class LinkageDrive:
    """One linkage finger: its motor and the three coordinates (θ1, θ2, θ3) its four-bars drive."""

    motor: str  # the motor's name (its torque limit is the θ1 joint's)
    joints: tuple[str, str, str]  # coordinate names of θ1, θ2, θ3 (actuated joints, proximal to distal)
    finger: LinkageFinger  # geometry, springs and stops (app.core.linkage)
    mode: str = "enveloping"  # one of MODES
    index: tuple[int, int, int] = (0, 1, 2)  # positions of `joints` in the coordinates


@dataclass(frozen=True, eq=False)
class Transmission:
    """The hand's transmission (see the module docstring). Arrays in coordinate order unless stated."""

    coordinates: tuple[str, ...]  # configuration coordinates q (= HandModel.actuated_names)
    S: np.ndarray = field(repr=False)  # (n_joints, n_q) joint map, q_joints = S q + offset
    offset: np.ndarray = field(repr=False)  # (n_joints,)
    linkages: tuple[LinkageDrive, ...] = ()

    # ---- structure ----------------------------------------------------------------------------------------
    @property
    def kind(self) -> str:
        """'linear' (one motor per coordinate) or 'linkage' (some fingers driven through four-bars)."""
        return "linkage" if self.linkages else "linear"

    @property
    def n_q(self) -> int:
        return len(self.coordinates)

    @cached_property
    def motors(self) -> tuple[str, ...]:
        """Motor names: one per coordinate no linkage drives (named as it), then one per linkage finger."""
        return tuple(self.coordinates[i] for i in self.direct) + tuple(d.motor for d in self.linkages)

    @property
    def n_motors(self) -> int:
        return len(self.motors)

    @cached_property
    def direct(self) -> tuple[int, ...]:
        """Coordinates that are motors themselves (linear drive)."""
        driven = {i for d in self.linkages for i in d.index}
        return tuple(i for i in range(self.n_q) if i not in driven)

    @cached_property
    def drivers(self) -> np.ndarray:
        """(n_motors,) the coordinate each motor's torque acts on directly (a linkage's θ1)."""
        return np.array([*self.direct, *(d.index[0] for d in self.linkages)], dtype=int)

    @cached_property
    def passive(self) -> tuple[int, ...]:
        """Coordinates no motor drives directly: a linkage finger's θ2, θ3 (in either mode)."""
        return tuple(i for d in self.linkages for i in d.index[1:])

    def passive_names(self) -> tuple[str, ...]:
        return tuple(self.coordinates[i] for i in self.passive)

    # ---- maps ---------------------------------------------------------------------------------------------
    def joints(self, q: np.ndarray) -> np.ndarray:
        """Every joint coordinate (Pinocchio q), couplings applied."""
        return cast(np.ndarray, self.S @ np.asarray(q, dtype=float) + self.offset)

    def _theta(self, q: np.ndarray, d: LinkageDrive) -> np.ndarray:
        return np.asarray(q, dtype=float)[list(d.index)]

    def motor_angles(self, q: np.ndarray) -> np.ndarray:
        """θ (n_motors,) rad at coordinates q; raises where a linkage cannot close."""
        q = np.asarray(q, dtype=float)
        out = [q[i] for i in self.direct]
        for d in self.linkages:
            th = self._theta(q, d)
            out.append(th[0] if d.mode == "pinch" else linkage.motor_angle(d.finger, th))
        return np.array(out, dtype=float)

    def motor_jacobian(self, q: np.ndarray) -> np.ndarray:
        """A = dθ/dq (n_motors, n_q); for a linkage finger the transmission matrix's first row."""
        A = np.zeros((self.n_motors, self.n_q))
        for row, i in enumerate(self.direct):
            A[row, i] = 1.0
        rows = self._transmission_rows(q)
        for k, d in enumerate(self.linkages):
            A[len(self.direct) + k, list(d.index)] = rows[k]
        return A

    @cached_property
    def _groups(self) -> tuple[tuple[LinkageFinger, tuple[int, ...]], ...]:
        """The enveloping-mode linkage fingers grouped by geometry: (finger, their indices in `linkages`)."""
        groups: dict[LinkageFinger, list[int]] = {}
        for k, d in enumerate(self.linkages):
            if d.mode == "enveloping":
                groups.setdefault(d.finger, []).append(k)
        return tuple((f, tuple(m)) for f, m in groups.items())

    def _transmission_rows(self, q: np.ndarray) -> list[np.ndarray]:
        """Each linkage finger's row of A over its θ1, θ2, θ3: [1, R1, R1 R2] (pinch: [1, 0, 0]). Fingers of one
        geometry close their loops in one vectorised call (the live update calls this per plan)."""
        rows: list[np.ndarray] = [np.array([1.0, 0.0, 0.0]) for _ in self.linkages]
        for finger, members in self._groups:
            theta = np.stack([self._theta(q, self.linkages[k]) for k in members])
            t = linkage.transmission_matrix(linkage.checked(finger, theta))
            for k, row in zip(members, t[:, 0], strict=True):
                rows[k] = row
        return rows

    def spring_torques(self, q: np.ndarray) -> np.ndarray:
        """τ_s (n_q,) N·m: the passive springs' torques resisting flexion (preload + stiffness·(θ − lower));
        zero on coordinates without a spring and on a pinch-mode finger (its lock holds θ2, θ3)."""
        tau = np.zeros(self.n_q)
        for d in self.linkages:
            if d.mode == "enveloping":
                tau[list(d.index)] = linkage_spring_torques(d.finger, self._theta(q, d))
        return tau

    def coordinate_torques(self, q: np.ndarray, motor_torques: np.ndarray) -> np.ndarray:
        """τ = Aᵀ t − τ_s (n_q,) N·m: what the motors (N·m, n_motors) and springs put on the coordinates."""
        t = np.asarray(motor_torques, dtype=float).reshape(-1)
        if t.size != self.n_motors:
            raise InvalidInputError(
                f"expected {self.n_motors} motor torques ({', '.join(self.motors)}), got {t.size}", field="tau"
            )
        return cast(np.ndarray, self.motor_jacobian(q).T @ t - self.spring_torques(q))

    def statics(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(P, E, stops, τ_s) for a grasp at q: the motor torques that balance required coordinate torques
        τ_req (N·m) are t = P (τ_req + τ_s), and the passive joints' balance leaves the stop reactions
        E (τ_req + τ_s), which must be 0 (stops = 0), ≥ 0 (+1: on its lower stop) or ≤ 0 (−1: upper stop).
        P (n_motors, n_q) picks each motor's driver coordinate; E (n_passive, n_q) = rows of I − Aᵀ P.
        A pinch-mode finger's θ2, θ3 have no rows (the lock takes any torque). Linear: P = I, E empty. θ1's own
        stops carry nothing here: the motor holds θ1 (its torque is θ1's balance)."""
        A = self.motor_jacobian(q)
        P = np.zeros((self.n_motors, self.n_q))
        P[np.arange(self.n_motors), self.drivers] = 1.0
        rows = [i for d in self.linkages if d.mode == "enveloping" for i in d.index[1:]]
        E = (np.eye(self.n_q) - A.T @ P)[rows]
        q = np.asarray(q, dtype=float)
        stops = np.zeros(len(rows))
        for r, i in enumerate(rows):
            d = next(d for d in self.linkages if i in d.index)
            j = d.index.index(i)
            if q[i] <= d.finger.lower[j] + STOP_TOLERANCE:
                stops[r] = 1.0
            elif q[i] >= d.finger.upper[j] - STOP_TOLERANCE:
                stops[r] = -1.0
        return P, E, stops, self.spring_torques(q)

    def force_terms(
        self, q: np.ndarray, J_h: np.ndarray, tau_offset: np.ndarray | None, tau_max: np.ndarray
    ) -> dict[str, Any]:
        """The hand arguments of `app.core.gfo.force_problem` for a grasp at q: J_h (k m, n_q) the contact
        Jacobian over the coordinates, tau_offset (n_q,) N·m or None, tau_max (n_q,) N·m per coordinate.

        Linear: those arrays as they are (today's problem). Linkage: the motors' rows, t = P (J_hᵀ f +
        tau_offset + τ_s) bounded by the motors' limits (their θ1 coordinate's), and one passive row per
        spring-loaded joint, J_p = J_h Eᵀ, tau_p = E (tau_offset + τ_s), with its stop sign (`statics`)."""
        names = [self.coordinates[i] for i in range(self.n_q)]
        if not self.linkages:
            return {"J_h": J_h, "tau_max": tau_max, "tau_offset": tau_offset, "joint_names": tuple(names)}
        P, E, stops, tau_s = self.statics(q)
        base = (np.zeros(self.n_q) if tau_offset is None else np.asarray(tau_offset, dtype=float)) + tau_s
        rows = [i for d in self.linkages if d.mode == "enveloping" for i in d.index[1:]]
        return {
            "J_h": J_h @ P.T,
            "tau_max": np.asarray(tau_max, dtype=float)[self.drivers],
            "tau_offset": P @ base,
            "joint_names": self.motors,
            "J_p": J_h @ E.T,
            "tau_p": E @ base,
            "stops": stops,
            "passive_names": tuple(names[i] for i in rows),
        }

    # ---- free motion --------------------------------------------------------------------------------------
    def free_configuration(self, motors: np.ndarray, q: np.ndarray) -> np.ndarray:
        """q for motor angles θ (n_motors, rad) with nothing touching: direct coordinates = their motor, each
        linkage finger's θ2, θ3 on their lower stops (the springs hold them) and θ1 from the loop; other
        entries of q as given. Raises (InvalidInputError) where θ1 would leave its range."""
        theta = np.asarray(motors, dtype=float).reshape(-1)
        out = np.array(q, dtype=float)
        out[list(self.direct)] = theta[: len(self.direct)]
        for k, d in enumerate(self.linkages):
            motor = theta[len(self.direct) + k]
            lower = d.finger.lower
            th = (
                np.array([motor, lower[1], lower[2]])
                if d.mode == "pinch"
                else linkage.solve_joint(d.finger, motor, [0.0, lower[1], lower[2]], 0)
            )
            if not lower[0] - STOP_TOLERANCE <= th[0] <= d.finger.upper[0] + STOP_TOLERANCE:
                raise InvalidInputError(
                    f"motor {d.motor} at {np.degrees(motor):.3f}° puts {d.joints[0]} at {np.degrees(th[0]):.3f}°, "
                    f"outside [{np.degrees(lower[0]):.3f}°, {np.degrees(d.finger.upper[0]):.3f}°]",
                    field=d.motor,
                )
            out[list(d.index)] = th
        return out

    def free_jacobian(self, q: np.ndarray) -> np.ndarray:
        """dq/dθ (n_q, n_motors) of free motion at q: a direct coordinate follows its motor, a linkage finger
        turns as one body about θ1 (θ̇1 = θ̇a: θ2, θ3 stay on their stops)."""
        B = np.zeros((self.n_q, self.n_motors))
        for row, i in enumerate(self.direct):
            B[i, row] = 1.0
        for k, d in enumerate(self.linkages):
            B[d.index[0], len(self.direct) + k] = 1.0
        return B


def linear(coordinates: tuple[str, ...], S: np.ndarray, offset: np.ndarray) -> Transmission:
    """Today's transmission: one motor per coordinate, joints by the constant map S, offset."""
    return Transmission(coordinates, S, offset)
