"""The linkage finger of document 003 (`003_c04659a870a4ef1f.txt`): loop closure, transmission, quasistatics.

Every number is checked against a second route: the closed-form four-bar against a numeric root solve, the
velocity ratios and T(q) against finite differences of the loop closure and against Kennedy's instant
centres, J_m against 003's printed matrix and finite differences of the contact points, the forces against
003's explicit formulas and against the virtual-work balance, the transmission angle against the law of
cosines. Where 003's printed values cannot follow from its own formulas the tests say by how much.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import brentq, least_squares

from app.core.errors import InvalidInputError, SingularConfigurationError, UnassemblableError
from app.core.linkage import document003 as doc
from app.core.linkage import fourbar, statics
from app.core.linkage.finger import (
    LinkageFinger,
    checked,
    closure,
    envelope,
    motor_angle,
    solve_joint,
    transmission_matrix,
)
from app.core.linkage.fourbar import FourBar
from app.core.linkage.table import finger_from_table

MM = 1e-3


@pytest.fixture
def finger() -> LinkageFinger:
    return doc.finger_003(springs=False)


@pytest.fixture
def sprung() -> LinkageFinger:
    return doc.finger_003()


def random_theta(rng, n: int) -> np.ndarray:
    return rng.uniform(np.radians([70, 0, 0]), np.radians([120, 90, 90]), (n, 3))


# --- the four-bar ---------------------------------------------------------------------------------------


def test_loop_closes_to_rounding_over_the_range(finger, rng):
    th = random_theta(rng, 500)
    state = closure(finger, th)
    assert state.assembled.all()
    for bar, pose in ((finger.linkage1, state.pose1), (finger.linkage2, state.pose2)):
        gap = np.linalg.norm(pose.p - pose.q, axis=-1) - bar.coupler
        assert np.max(np.abs(gap)) < 1e-12  # m
        assert np.max(np.abs(np.linalg.norm(pose.p, axis=-1) - bar.crank)) < 1e-12
        g = np.array([bar.ground, 0.0])
        assert np.max(np.abs(np.linalg.norm(pose.q - g, axis=-1) - bar.rocker)) < 1e-12


def test_closed_form_crank_angle_equals_a_numeric_root(finger, rng):
    """The law-of-cosines solution against brentq on |P(α) − Q(φ)|² − b² near it (the same branch)."""
    bar = finger.linkage1
    for phi in rng.uniform(-np.pi, np.pi, 30):
        alpha = float(fourbar.crank_angle(bar, phi))
        if np.isnan(alpha):
            continue
        q = fourbar.rocker_tip(bar, phi)

        def gap(a, q=q):
            return float(np.sum((fourbar.crank_tip(bar, a) - q) ** 2) - bar.coupler**2)

        root = brentq(gap, alpha - 0.3, alpha + 1e-9) if gap(alpha - 0.3) * gap(alpha + 1e-9) < 0 else None
        root = root if root is not None else brentq(gap, alpha - 1e-9, alpha + 0.3)
        assert abs(root - alpha) < 1e-10


def test_rocker_from_crank_inverts_crank_from_rocker(finger, rng):
    for bar in (finger.linkage1, finger.linkage2):
        phi = rng.uniform(-np.pi, np.pi, 200)
        alpha = fourbar.crank_angle(bar, phi)
        ok = np.isfinite(alpha) & (fourbar.crank_rate(bar, fourbar.pose(bar, phi)) > 0)  # the working half
        assert ok.sum() > 50
        back = fourbar.rocker_angle(bar, alpha[ok])
        assert np.max(np.abs(np.angle(np.exp(1j * (back - phi[ok]))))) < 1e-9


def test_crank_rate_is_kennedys_ratio_and_the_finite_difference(finger, rng):
    """dα/dφ three ways: implicit differentiation, d/(d + ground) from the instant centre, central differences."""
    bar, h = finger.linkage1, 1e-6
    phi = rng.uniform(-1.0, 1.0, 50) + float(closure(finger, doc.ANALYSIS_THETA).pose1.phi)
    at = fourbar.pose(bar, phi)
    rate = fourbar.crank_rate(bar, at)
    d = fourbar.instant_centre_offset(bar, at)
    fd = (fourbar.crank_angle(bar, phi + h) - fourbar.crank_angle(bar, phi - h)) / (2 * h)
    ok = np.isfinite(rate) & np.isfinite(fd)
    assert ok.sum() > 20
    assert np.allclose(rate[ok], (d / (d + bar.ground))[ok], rtol=1e-9, atol=1e-12)
    assert np.allclose(rate[ok], fd[ok], rtol=1e-6, atol=1e-8)


def test_003s_d2_formula_with_its_angles_named(finger):
    """003: d2 = c1 [cos(θ2 − ψ2) − sin(θ2 − ψ2) cot β1]. It holds with θ2 − ψ2 = the rocker o2p2's angle from
    the proximal axis and β1 = the coupler line's angle from it (003 defines neither)."""
    state = closure(finger, doc.ANALYSIS_THETA)
    at = state.pose1
    phi = float(at.phi)
    p, q = at.p, at.q
    beta = np.arctan2(p[1] - q[1], p[0] - q[0])
    d2 = doc.AVERAGE[2] * (np.cos(phi) - np.sin(phi) / np.tan(beta))
    assert d2 == pytest.approx(float(fourbar.instant_centre_offset(finger.linkage1, at)), rel=1e-12)
    assert d2 == pytest.approx(37.8275 * MM, abs=1e-6)  # the nearest (d2, d3) to 003's printed forces


def test_transmission_angle_is_the_law_of_cosines(finger, rng):
    th = random_theta(rng, 100)
    state = closure(finger, th)
    mu = statics.transmission_angles(finger, th)
    for k, (bar, pose) in enumerate(((finger.linkage1, state.pose1), (finger.linkage2, state.pose2))):
        pg = np.linalg.norm(pose.p - np.array([bar.ground, 0.0]), axis=-1)
        cos_mu = (bar.coupler**2 + bar.rocker**2 - pg**2) / (2 * bar.coupler * bar.rocker)
        assert np.allclose(np.cos(mu[:, k]), cos_mu, atol=1e-12)


def test_grashof_and_the_limits_of_a_non_grashof_linkage():
    """003's averaged linkages are Grashof (by hand: 17.82 + 45 < 32.92 + 40.57, 13.14 + 36.81 < 30 + 30.14).
    A non-Grashof one closes only while |OQ| ≤ crank + coupler: the limit from the law of cosines."""
    assert bool(fourbar.grashof(doc.finger_003().linkage1)) and bool(fourbar.grashof(doc.finger_003().linkage2))
    bar = FourBar(0.045, 0.010, 0.020, 0.030)  # 0.010 + 0.045 > 0.020 + 0.030
    assert not bool(fourbar.grashof(bar))
    # |OQ|² = g² + c² + 2 g c cos φ = (a + b)² at the limit
    limit = np.arccos(((0.030) ** 2 - 0.045**2 - 0.030**2) / (2 * 0.045 * 0.030))
    assert np.isfinite(fourbar.crank_angle(bar, limit + 1e-6))
    assert np.isnan(fourbar.crank_angle(bar, limit - 1e-6))
    assert fourbar.pose(bar, limit - 1e-6).margin > 0


def test_bad_four_bars_are_refused():
    with pytest.raises(InvalidInputError, match="coupler length"):
        FourBar(0.045, 0.03, -0.01, 0.02)
    with pytest.raises(InvalidInputError, match="valid: \\+1, -1"):
        FourBar(0.045, 0.03, 0.04, 0.02, branch=0)


# --- the finger: closure, transmission, joints from the motor ----------------------------------------------


def test_transmission_matrix_against_finite_differences_of_the_closure(finger, rng):
    h = 1e-6
    for th in random_theta(rng, 20):
        t = transmission_matrix(checked(finger, th))
        for j in range(3):
            e = np.eye(3)[j] * h
            fd = (motor_angle(finger, th + e) - motor_angle(finger, th - e)) / (2 * h)
            assert t[0, j] == pytest.approx(fd, rel=1e-6, abs=1e-8)
        assert np.allclose(t[1:], np.eye(3)[1:])
        # 003's J_n is T⁻¹ with the ratios d2/(d2 + l1), d3/(d3 + l2)
        state = closure(finger, th)
        d2 = fourbar.instant_centre_offset(finger.linkage1, state.pose1)
        d3 = fourbar.instant_centre_offset(finger.linkage2, state.pose2)
        r1, r2 = d2 / (d2 + doc.PHALANGES[0]), d3 / (d3 + doc.PHALANGES[1])
        jn = np.array([[1, -r1, -r1 * r2], [0, 1, 0], [0, 0, 1]])
        assert np.allclose(np.linalg.inv(t), jn, atol=1e-9)


def test_joint_angles_from_the_motor_angle_round_trip_and_match_a_numeric_solve(finger, rng):
    for th in random_theta(rng, 10):
        motor = motor_angle(finger, th)
        for free in range(3):
            start = th.copy()
            start[free] = 0.2
            solved = solve_joint(finger, motor, start, free)
            assert np.allclose(solved, th, atol=1e-10)
        # θ2 by brentq on the motor angle (monotone: R1 > 0 here) against the analytic inverse
        lo, hi = 0.0, np.radians(90)

        def residual(x, th=th, motor=motor):
            return motor_angle(finger, [th[0], x, th[2]]) - motor

        assert brentq(residual, lo, hi, xtol=1e-14) == pytest.approx(th[1], abs=1e-10)


def test_unassemblable_and_bad_requests_raise_clear_errors(finger):
    short = doc.finger_003(np.array([30, 10, 15, 27, 35, 10]) * MM)  # b1 = 10 mm cannot span o1 … p2
    with pytest.raises(UnassemblableError, match="linkage 1"):
        motor_angle(short, doc.ANALYSIS_THETA)
    with pytest.raises(UnassemblableError, match="no closed loop"):
        solve_joint(finger, 10.0, doc.ANALYSIS_THETA, 1)
    with pytest.raises(InvalidInputError, match="valid: 0"):
        solve_joint(finger, 1.0, doc.ANALYSIS_THETA, 3)
    state = closure(short, doc.ANALYSIS_THETA)
    assert not state.assembled and np.isnan(state.motor)  # the vectorised path reports, never clamps


def test_a_dead_point_is_reported_singular(finger):
    """003's averaged linkage 1 never reaches a dead point (|OQ| stays within g ± c, inside b − a … a + b: the
    reason 003's cosines leave [−1, 1]). A crank of 10 mm and a coupler of 40 mm do, at |OQ| = a + b: there
    the crank rate grows like 1/√(φ − φ_dead) and the finger reports the configuration singular, and just
    past it unassemblable."""
    g, a, b, c = 0.045, 0.010, 0.040, 0.030
    bar = FourBar(g, a, b, c)
    phi_dead = np.arccos(((a + b) ** 2 - g**2 - c**2) / (2 * g * c))
    r6, r9 = (abs(float(fourbar.crank_rate(bar, fourbar.pose(bar, phi_dead + e)))) for e in (1e-6, 1e-9))
    assert r9 / r6 == pytest.approx(np.sqrt(1e3), rel=1e-3)
    weak = replace(finger, linkage1=bar)
    alpha2 = float(fourbar.crank_angle(weak.linkage2, doc.ANALYSIS_THETA[2] + weak.distal_offset))
    for offset, error in ((1e-13, SingularConfigurationError), (-1e-6, UnassemblableError)):
        theta2 = phi_dead + offset - alpha2 + weak.ternary
        with pytest.raises(error, match="dead point|cannot close"):
            checked(weak, [1.5, theta2, doc.ANALYSIS_THETA[2]])


def test_the_enveloping_sequence_proximal_stops_then_the_distal_ones_wrap(finger):
    """003's enveloping mode: θ1 grows with θ2, θ3 on their stops until the proximal phalanx touches; then θ2
    alone; then θ3; the motor angle where each phase ends is the closure's own."""
    stops = np.radians([95.0, 40.0, 35.0])
    m1 = motor_angle(finger, [stops[0], 0, 0])
    m2 = motor_angle(finger, [stops[0], stops[1], 0])
    m3 = motor_angle(finger, stops)
    assert m1 < m2 < m3  # the motor keeps turning forward through all three phases
    for motor in np.linspace(m1 - 0.3, m3, 40):
        th = envelope(finger, motor, stops)
        assert motor_angle(finger, th) == pytest.approx(motor, abs=1e-10)
        if motor <= m1:
            assert th[1] == th[2] == 0.0 and th[0] <= stops[0] + 1e-12
        elif motor <= m2:
            assert th[0] == stops[0] and th[2] == 0.0 and 0 <= th[1] <= stops[1] + 1e-12
        else:
            assert th[0] == stops[0] and th[1] == stops[1] and 0 <= th[2] <= stops[2] + 1e-12
    with pytest.raises(InvalidInputError, match="past the enveloping grasp"):
        envelope(finger, m3 + 0.05, stops)
    m0 = motor_angle(finger, [finger.lower[0], 0, 0])
    with pytest.raises(InvalidInputError, match="below its stop"):
        envelope(finger, m0 - 0.01, stops)
    # no object in the way of θ2: it turns until its own upper stop (90°), then θ3 does
    free = envelope(finger, motor_angle(finger, [stops[0], np.pi / 2, 0.3]), [stops[0], 3.0, 3.0])
    assert np.allclose(free, [stops[0], np.pi / 2, 0.3], atol=1e-10)


# --- quasistatics ---------------------------------------------------------------------------------------


def jm_003(theta, k, l1, l2):
    """003's J_m, transcribed."""
    _, t2, t3 = theta
    k1, k2, k3 = k
    return np.array(
        [
            [k1, 0, 0],
            [k2 + l1 * np.cos(t2), k2, 0],
            [k3 + l1 * np.cos(t2 + t3) + l2 * np.cos(t3), k3 + l2 * np.cos(t3), k3],
        ]
    )


def forces_003(d2, d3, theta, k, l1, l2, torque):
    """003's explicit f1, f2, f3 (its Q), transcribed."""
    _, t2, t3 = theta
    k1, k2, k3 = k
    den = (d2 + l1) * (d3 + l2)
    q = (
        k2 * k3 * d3
        + k2 * k3 * l2
        - d2 * k3 * l2 * np.cos(t2)
        + d2 * d3 * l2 * np.cos(t2) * np.cos(t3)
        - d2 * d3 * k2 * np.cos(t2 + t3)
    )
    return np.array(
        [
            l1 * q * torque / (k1 * k2 * k3 * den),
            d2 * l2 * (k3 - d3 * np.cos(t3)) * torque / (k2 * k3 * den),
            d2 * d3 * torque / (k3 * den),
        ]
    )


def contact_points(finger, theta, k):
    th = np.cumsum(theta)
    axes = np.stack([np.cos(th), np.sin(th)], -1)
    joints = np.vstack([[0, 0], np.cumsum(np.array(finger.phalanges)[:2, None] * axes[:2], 0)])
    normals = np.stack([-np.sin(th), np.cos(th)], -1)
    return joints + np.asarray(k)[:, None] * axes, normals


def test_contact_jacobian_is_003s_and_the_finite_difference(finger, rng):
    h = 1e-6
    for th in random_theta(rng, 10):
        k = rng.uniform(0.005, 0.02, 3)
        jm = statics.contact_jacobian(finger, th, k)
        assert np.allclose(jm, jm_003(th, k, *doc.PHALANGES[:2]), atol=1e-15)
        _, n = contact_points(finger, th, k)
        for j in range(3):
            e = np.eye(3)[j] * h
            fd = (contact_points(finger, th + e, k)[0] - contact_points(finger, th - e, k)[0]) / (2 * h)
            assert np.allclose(np.sum(fd * n, axis=1), jm[:, j], atol=1e-9)


def test_forces_are_003s_explicit_formulas(finger, rng):
    """Springs off (003's model): our J_m⁻ᵀ Tᵀ t equals 003's f1, f2, f3 with d2, d3 from the geometry."""
    for th in random_theta(rng, 20):
        k = rng.uniform(0.005, 0.02, 3)
        state = checked(finger, th)
        d2 = fourbar.instant_centre_offset(finger.linkage1, state.pose1)
        d3 = fourbar.instant_centre_offset(finger.linkage2, state.pose2)
        ours = statics.phalanx_forces(finger, th, k, 1.0)
        assert np.allclose(ours, forces_003(d2, d3, th, k, *doc.PHALANGES[:2], 1.0), rtol=1e-9, atol=1e-9)


def test_forces_balance_the_virtual_work_with_the_springs(sprung, rng):
    """t_motor·δθa − τ_s·δθ = Σ f_i (δc_i·n_i) for any virtual motion δθ, δθa and δc_i from finite differences
    of the loop closure and of the contact points (not from T or J_m), within 1e-9 (N·m per rad)."""
    h = 1e-5
    for th in random_theta(rng, 10):
        k = rng.uniform(0.005, 0.02, 3)
        f = statics.phalanx_forces(sprung, th, k, doc.MOTOR_TORQUE)
        tau = statics.spring_torques(sprung, th)
        assert np.all(tau > 0)  # the springs do act
        u = rng.normal(size=3)
        dmotor = (motor_angle(sprung, th + h * u) - motor_angle(sprung, th - h * u)) / (2 * h)
        dc = (contact_points(sprung, th + h * u, k)[0] - contact_points(sprung, th - h * u, k)[0]) / (2 * h)
        _, n = contact_points(sprung, th, k)
        work_in = doc.MOTOR_TORQUE * dmotor - tau @ u
        work_out = float(np.sum(f * np.sum(dc * n, axis=1)))
        assert work_in == pytest.approx(work_out, abs=1e-9)


def test_joint_torques_are_the_power_the_motor_and_springs_deliver(sprung, rng):
    """τ·θ̇ = T_a θ̇a − τ_s·θ̇ with θ̇a from finite differences of the loop closure: the passive joints' torques are
    fixed by the linkage and the springs (an equality for a grasp-force solver), the motor torque alone free."""
    h = 1e-6
    for th in random_theta(rng, 10):
        tau = statics.joint_torques(sprung, th, doc.MOTOR_TORQUE)
        u = rng.normal(size=3)
        dmotor = (motor_angle(sprung, th + h * u) - motor_angle(sprung, th - h * u)) / (2 * h)
        assert tau @ u == pytest.approx(doc.MOTOR_TORQUE * dmotor - statics.spring_torques(sprung, th) @ u, abs=1e-8)


def test_the_vectorised_force_map_equals_the_scalar_forces(sprung, rng):
    grid = statics.range_grid(sprung, 7)
    fmap = statics.force_map(sprung, grid, doc.CONTACTS, 1.0)
    for i, j in rng.integers(0, 7, (10, 2)):
        assert np.allclose(fmap[i, j], statics.phalanx_forces(sprung, grid[i, j], doc.CONTACTS, 1.0), atol=1e-12)
    eject = statics.ejection_map(fmap)
    assert np.array_equal(eject, np.any(fmap < 0, axis=-1))
    assert 0 < eject.mean() < 1  # 003: 'negative forces can occur in certain regions'
    # over contact locations instead: k1 × k2 at 003's θ, k3 fixed
    k1, k2 = np.meshgrid(np.linspace(0.005, 0.04, 8), np.linspace(0.005, 0.028, 6), indexing="ij")
    ks = np.stack([k1, k2, np.full_like(k1, 0.012)], -1)
    kmap = statics.force_map(sprung, doc.ANALYSIS_THETA, ks, 1.0)
    assert kmap.shape == (8, 6, 3)
    for i, j in ((0, 0), (7, 5), (3, 2)):
        assert np.allclose(kmap[i, j], statics.phalanx_forces(sprung, doc.ANALYSIS_THETA, ks[i, j], 1.0), atol=1e-12)


def test_fingertip_model_is_003s_formula():
    """003: f3 = T / ((l1 + l2) sin θ1 + k3) for the finger locked as one body, with θ2 = 0 and the distal
    phalanx perpendicular to the palm (θ3 = 90° − θ1)."""
    finger = doc.finger_003(springs=False)
    for t1 in np.radians([75.0, 90.0, 112.6]):
        th = np.array([t1, 0.0, np.pi / 2 - t1])
        f3 = statics.fingertip_force(finger, th, 0.012, 1.0)
        assert f3 == pytest.approx(1.0 / ((0.075) * np.sin(t1) + 0.012), rel=1e-12)
    # 003's printed 12.31 N follows with k3 = 12 mm only at θ1 = 112.6° (unstated): (l1 + l2) sin θ1 = 69.2 mm
    t1 = np.pi - np.arcsin((1.0 / 12.31 - 0.012) / 0.075)
    assert np.degrees(t1) == pytest.approx(112.6, abs=0.05)


def test_isotropy_index_and_003s_table_3():
    """1 − σ/f̄ of 003's own simulated forces: the sphere's (11.5, 11.8, 11.9 N) gives 0.985 (printed 0.95),
    the cylinder's (4.8, 7.0, 10.8 N) 0.671 (printed 0.87): Table 3 does not follow from its own definition."""
    sphere, cylinder = [11.5, 11.8, 11.9], [4.8, 7.0, 10.8]
    assert statics.isotropy_index(sphere) == pytest.approx(1 - np.std(sphere) / np.mean(sphere))
    assert statics.isotropy_index(sphere) == pytest.approx(0.9855, abs=5e-4)
    assert statics.isotropy_index(cylinder) == pytest.approx(0.6708, abs=5e-4)
    assert statics.isotropy_index([12.3, 12.3, 12.3]) == pytest.approx(1.0, abs=1e-15)


# --- 003's printed numbers ------------------------------------------------------------------------------


def test_no_linkage_geometry_gives_003s_printed_forces():
    """The forces depend on the geometry only through d2, d3. With 003's printed f2, f3 its own formulas force
    f1 = −1.62 N (printed 11.75); the nearest (d2, d3) to all three, by least squares, misses by up to 3.34 N."""
    th, k, (l1, l2) = doc.ANALYSIS_THETA, doc.CONTACTS, doc.PHALANGES[:2]
    t = doc.MOTOR_TORQUE
    # f2/f3 fixes d3, f3 then d2 (closed form)
    ratio = doc.PRINTED_FORCES[1] / doc.PRINTED_FORCES[2]
    d3 = l2 * k[2] / (ratio * k[1] + l2 * np.cos(th[2]))
    r1 = doc.PRINTED_FORCES[2] * k[2] * (d3 + l2) / (d3 * t)
    d2 = r1 * l1 / (1 - r1)
    f = forces_003(d2, d3, th, k, l1, l2, t)
    assert f[1:] == pytest.approx(doc.PRINTED_FORCES[1:], rel=1e-12)
    assert f[0] == pytest.approx(-1.621, abs=1e-3)
    fit = least_squares(lambda d: forces_003(d[0], d[1], th, k, l1, l2, t) - doc.PRINTED_FORCES, [0.03, 0.01])
    assert np.max(np.abs(fit.fun)) == pytest.approx(3.344, abs=1e-3)
    # our chosen δ, ψ3 put 003's averaged design on that nearest point
    ours = statics.phalanx_forces(doc.finger_003(springs=False), th, k, t)
    assert np.allclose(ours, forces_003(*fit.x, th, k, l1, l2, t), atol=1e-6)
    assert np.allclose(ours, [10.143, 8.756, 9.301], atol=1e-3)


def test_003s_printed_transmission_cosines_leave_minus_one_to_one():
    c = doc.printed_transmission_cosines()
    assert c[0, 0] == pytest.approx(1.424, abs=1e-3) and c[0, 1] == pytest.approx(-1.907, abs=1e-3)
    assert c[1, 0] == pytest.approx(1.304, abs=1e-3) and c[1, 1] == pytest.approx(-4.325, abs=1e-3)
    assert np.all(np.abs(c) > 1)


def test_transmission_angles_of_003s_design_over_its_range(finger):
    """Over θ2, θ3 in 0–90°: μ1 spans 13.5°–112.7° and μ2 7.8°–69.5°, so 003's 40°–130° bound fails on both
    linkages under our geometry (and the printed formulas give no angle at all)."""
    grid = statics.range_grid(finger, 91)
    mu = np.degrees(statics.transmission_angles(finger, grid))
    assert mu[..., 0].min() == pytest.approx(13.55, abs=0.05) and mu[..., 0].max() == pytest.approx(112.67, abs=0.05)
    assert mu[..., 1].min() == pytest.approx(7.85, abs=0.05) and mu[..., 1].max() == pytest.approx(69.51, abs=0.05)
    # μ2 depends on θ3 only (linkage 2's rocker is the distal phalanx): constant along θ2
    assert np.allclose(mu[:, :, 1], mu[:1, :, 1], atol=1e-12)


# --- the table a hand.toml will carry -------------------------------------------------------------------


def table_003():
    import tomllib
    from pathlib import Path

    extra = tomllib.loads((Path(__file__).parents[2] / "hands" / "linkage3" / "hand.toml").read_text())["extra"]
    v, springs = extra["four_bar_003"], extra["springs_003"]
    lever = doc.SPRING_LEVER
    return {
        "phalanges": list(doc.PHALANGES),
        "ternary": doc.TERNARY,
        "distal_offset": doc.DISTAL_OFFSET,
        "linkage1": {"crank": v["a1"], "coupler": v["b1"], "rocker": v["c1"]},
        "linkage2": {"crank": v["a2"], "coupler": v["b2"], "rocker": v["c2"]},
        "springs": [{"stiffness": springs[f"spring{i}"] * lever**2} for i in (1, 2, 3)],
    }


def test_a_finger_from_linkage3s_recorded_design_is_003s(rng):
    """linkage3's hand.toml records 003's averaged design; the finger read from a table of it behaves as
    finger_003 (same forces at random configurations)."""
    finger = finger_from_table(table_003())
    ref = doc.finger_003()
    for th in random_theta(rng, 5):
        assert np.allclose(
            statics.phalanx_forces(finger, th, doc.CONTACTS, 1.0),
            statics.phalanx_forces(ref, th, doc.CONTACTS, 1.0),
            atol=1e-12,
        )


@pytest.mark.parametrize(
    ("change", "error", "text"),
    [
        (lambda t: t.pop("ternary"), InvalidInputError, "missing ternary"),
        (lambda t: t.update(gears=1), InvalidInputError, "unknown key\\(s\\) gears; valid: phalanges"),
        (lambda t: t["linkage1"].update(coupler=-0.01), InvalidInputError, "linkage.linkage1.coupler must be > 0"),
        (lambda t: t["linkage2"].update(branch=2), InvalidInputError, "branch 2 unknown; valid: 1, -1"),
        (lambda t: t.update(phalanges=[0.045, 0.03]), InvalidInputError, "list of 3 numbers"),
        (lambda t: t["linkage1"].update(coupler=0.005), UnassemblableError, "linkage 1 .* cannot close"),
        (lambda t: t.update(lower=[2.0, 0.0, 0.0], upper=[1.0, 1.0, 1.0]), InvalidInputError, "below its upper"),
        (lambda t: t["springs"][1].update(rate=3), InvalidInputError, "springs\\[1\\]: unknown key"),
    ],
)
def test_bad_tables_name_the_problem(change, error, text):
    table = table_003()
    change(table)
    with pytest.raises(error, match=text):
        finger_from_table(table)
