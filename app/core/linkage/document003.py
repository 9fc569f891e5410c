"""Document 003's finger and its numbers (`003_c04659a870a4ef1f.txt`), converted once to SI here.

What 003 leaves undefined and we chose (parameters of `LinkageFinger`, stated in the README):
- the ternary angle δ and the distal offset ψ3 (003's ψ2, β1 are then consequences of the geometry) and both
  assembly branches (+1): chosen so that 003's averaged design at its own analysis case (θ2 = 45°, θ3 = 40°,
  k = 22.5 / 15 / 12 mm, T = 1000 N·mm) comes as close as any geometry can to its printed forces. The forces
  depend on the geometry only through d2, d3, and no (d2, d3) gives the printed 11.75 / 12.10 / 12.08 N: the
  nearest, d2 = 37.83 mm and d3 = 9.70 mm, gives 10.14 / 8.76 / 9.30 N. Of the (δ, ψ3, branch) choices that
  reach it, this one keeps both velocity ratios positive over the whole range (the motor flexes every joint)
  and has the smallest ejection region (8 % of θ2 × θ3).
- the springs: 003 gives extension springs of 1, 0.7 and 1.2 N/mm but no lever arms; we put spring i on
  joint i with an assumed 5 mm lever (torsional stiffness k·r²) and no preload. 003's force model leaves the
  springs out: `springs=False` is that model.
"""

from __future__ import annotations

import numpy as np

from app.core.linkage.finger import JointSpring, LinkageFinger
from app.core.linkage.fourbar import FourBar

MM = 1e-3  # m per mm: 003 writes lengths in mm and torques in N·mm
PHALANGES = (45 * MM, 30 * MM, 24 * MM)  # l1, l2, l3, m
VARIABLES = ("a1", "b1", "c1", "a2", "b2", "c2")
ANGLES = ("delta", "psi3")  # the angles 003 leaves undefined, when the optimiser may choose them too
BOUNDS = np.array([[30, 35], [37, 43], [15, 20], [27, 33], [35, 40], [10, 15]]) * MM  # Table 1, m
RUNS = (
    np.array(  # Table 2, runs 1–10, m
        [
            [32.91, 41.74, 18.90, 28.53, 37.34, 11.68],
            [33.15, 41.66, 15.87, 30.57, 35.32, 14.69],
            [32.40, 39.94, 18.46, 30.29, 36.63, 14.27],
            [32.56, 41.19, 18.97, 28.90, 38.68, 12.38],
            [32.88, 39.49, 17.66, 28.59, 37.17, 14.34],
            [32.46, 40.63, 17.89, 28.90, 35.26, 12.81],
            [32.87, 40.68, 17.86, 30.27, 36.71, 12.83],
            [33.84, 39.08, 17.74, 30.63, 36.20, 14.02],
            [33.22, 41.03, 17.51, 31.98, 37.32, 13.97],
            [32.87, 40.24, 17.35, 32.73, 37.48, 10.37],
        ]
    )
    * MM
)
AVERAGE = np.array([32.92, 40.57, 17.82, 30.14, 36.81, 13.14]) * MM  # Table 2, 'Average' row, m
MOTOR_TORQUE = 1000 * MM  # T_o1p1 = 1000 N·mm, N·m
CONTACTS = np.array([22.5, 15.0, 12.0]) * MM  # k1, k2, k3 of the analysis case, m
ANALYSIS_THETA = np.radians([90.0, 45.0, 40.0])  # θ2 = 45°, θ3 = 40° (θ1 enters no force; 90° assumed)
PRINTED_FORCES = np.array([11.75, 12.10, 12.08])  # N, 003 at the averaged design
PRINTED_TOTAL = 35.93  # N
TRANSMISSION_BOUNDS = np.radians([40.0, 130.0])  # rad
SPRING_RATES = np.array([1.0, 0.7, 1.2]) * 1e3  # N/m (003: 1, 0.7, 1.2 N/mm)
SPRING_LEVER = 5 * MM  # m, assumed (003 gives none)

TERNARY = 1.18983326  # δ, rad (68.172°): see the module docstring
DISTAL_OFFSET = 5.32713721  # ψ3, rad (305.222°)


def finger_003(variables: np.ndarray = AVERAGE, *, springs: bool = True) -> LinkageFinger:
    """003's finger with four-bar lengths `variables` = (a1, b1, c1, a2, b2, c2), m, optionally followed by
    (δ, ψ3), rad (else our choice above); each a float or an array of designs. Springs as assumed above, or
    none (003's own force model)."""
    v = np.moveaxis(np.asarray(variables, dtype=float), -1, 0)
    a1, b1, c1, a2, b2, c2 = v[:6]
    delta, psi3 = (v[6], v[7]) if len(v) == 8 else (TERNARY, DISTAL_OFFSET)
    torsion = SPRING_RATES * SPRING_LEVER**2 if springs else np.zeros(3)
    return LinkageFinger(
        phalanges=PHALANGES,
        linkage1=FourBar(PHALANGES[0], a1, b1, c1, 1),
        linkage2=FourBar(PHALANGES[1], a2, b2, c2, 1),
        ternary=delta,
        distal_offset=psi3,
        springs=(JointSpring(float(torsion[0])), JointSpring(float(torsion[1])), JointSpring(float(torsion[2]))),
    )


def printed_transmission_cosines(variables: np.ndarray = AVERAGE) -> np.ndarray:
    """003's closed forms, as printed: cos γmin = (l² + c² − (b − a)²)/(2 l c), cos γmax with (b + a), for both
    linkages, shape (..., 2 linkages, 2 [min, max]). Outside [−1, 1] they name no angle."""
    v = np.asarray(variables, dtype=float)
    out = []
    for l_, a, b, c in (
        (PHALANGES[0], v[..., 0], v[..., 1], v[..., 2]),
        (PHALANGES[1], v[..., 3], v[..., 4], v[..., 5]),
    ):
        out.append(
            np.stack([(l_**2 + c**2 - (b - a) ** 2) / (2 * l_ * c), (l_**2 + c**2 - (b + a) ** 2) / (2 * l_ * c)], -1)
        )
    return np.stack(out, -2)
