"""Contact points, force arrows and friction cones as batched instances: the arithmetic the scene shows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.core.analyses import friction_use as friction_used
from app.core.analyses import margin_class_index, margin_classes
from app.core.grasp import Contact, contact_from_normal
from app.core.rotations import matrices_from_wxyz
from app.workbench.layers import nice_newtons_per_cm
from app.workbench.overlay import (
    MARGIN_COLORS,
    arrow_points,
    cone_instances,
    point_instances,
    scale_from_newtons_per_cm,
)
from app.workbench.shapes import unit_mesh


def random_contacts(rng: np.random.Generator, n: int) -> list[Contact]:
    return [contact_from_normal(rng.normal(size=3) * 0.05, rng.normal(size=3)) for _ in range(n)]


def test_a_cone_instance_has_its_apex_at_the_contact_and_its_axis_along_the_normal(rng) -> None:
    contacts = random_contacts(rng, 7)
    inst = cone_instances(contacts, mu=0.5, margin=1.2, height=0.015)
    R = matrices_from_wxyz(inst.wxyzs)
    cone = unit_mesh("cone")
    apex = cone.vertices[np.argmin(cone.vertices[:, 2])]
    for c, p, Ri, s in zip(contacts, inst.positions, R, inst.scales, strict=True):
        assert np.allclose(Ri[:, 2], c.normal, atol=1e-9), "the cone opens along the inward normal"
        world = (Ri @ (cone.vertices * s).T).T + p
        assert np.allclose(Ri @ (apex * s) + p, c.p_world, atol=1e-7), "apex at the contact point"
        heights = (world - c.p_world) @ c.normal
        assert heights.max() == pytest.approx(0.015, rel=1e-6) and heights.min() > -1e-9


def test_a_cone_instance_has_half_angle_atan_mu_over_lambda(rng) -> None:
    for mu, lam in ((0.3, 1.2), (0.5, 1.0), (1.0, 2.0)):
        inst = cone_instances(random_contacts(rng, 3), mu=mu, margin=lam, height=0.02)
        rx, ry, h = inst.scales[0]
        assert rx == ry
        assert math.atan2(rx, h) == pytest.approx(math.atan(mu / lam))
        cone = unit_mesh("cone")
        base = cone.vertices[np.isclose(cone.vertices[:, 2], 1.0)]
        rim = np.linalg.norm(base[:, :2], axis=1)
        assert np.allclose(rim[rim > 0.5], 1.0, atol=1e-6), "unit cone: radius 1 at height 1 (and the cap's centre)"


def test_cone_colours_follow_the_share_of_friction_used() -> None:
    mu = 0.5
    f = np.array(
        [
            [0.0, 0.0, 1.0],  # purely normal: inside
            [0.4, 0.0, 1.0],  # 80 %: inside
            [0.0, 0.48, 1.0],  # 96 %: near
            [0.6, 0.0, 1.0],  # 120 %: slips
            [0.0, 0.0, -1.0],  # pulls: violated
            [np.inf, 0.0, 1.0],  # unbounded: violated
            [np.nan, 0.0, 1.0],
        ]
    )  # no force known (infeasible, not diagnosed yet): unknown
    assert friction_used(f, mu)[:4] == pytest.approx([0.0, 0.8, 0.96, 1.2])
    assert margin_classes(f, mu) == ["inside", "inside", "near", "violated", "violated", "violated", "unknown"]
    contacts = [contact_from_normal(np.zeros(3), (0, 0, 1))] * 7
    colors = cone_instances(contacts, mu, 1.0, margin_class_index(f, mu)).colors
    assert tuple(colors[0]) == MARGIN_COLORS["inside"] and tuple(colors[3]) == MARGIN_COLORS["violated"]
    assert tuple(colors[6]) == MARGIN_COLORS["unknown"]


def test_an_unloaded_contact_with_solver_noise_is_not_flagged() -> None:
    f = np.array([[0.13, 0.0, 0.53], [3e-12, 0.0, 1e-12], [0.0, 0.0, -1e-13]])
    assert margin_classes(f, 0.3) == ["inside", "inside", "inside"]


def test_a_plan_on_the_tightened_boundary_is_inside_the_physical_cone() -> None:
    """lambda = 1.2 puts min-normal forces at mu/1.2: 83 % of the friction, drawn green."""
    mu, lam = 0.3, 1.2
    f = np.array([[mu / lam, 0.0, 1.0]])
    assert margin_classes(f, mu) == ["inside"]
    assert margin_classes(np.array([[mu, 0.0, 1.0]]), mu) == ["near"], "lambda = 1: on the real boundary"


def test_arrow_lengths_are_force_times_scale(rng) -> None:
    contacts = random_contacts(rng, 5)
    f = rng.normal(size=(5, 3))
    scale = scale_from_newtons_per_cm(0.5)  # 0.5 N per cm = 0.02 m per N
    assert scale == pytest.approx(0.02)
    points = arrow_points(contacts, f, scale)
    assert points.shape == (5, 2, 3)
    for c, fi, (start, end) in zip(contacts, f, points, strict=True):
        assert np.allclose(start, c.p_world)
        assert np.linalg.norm(end - start) == pytest.approx(np.linalg.norm(fi) * scale)
        assert np.allclose((end - start) / np.linalg.norm(end - start), fi / np.linalg.norm(fi))


def test_forces_without_a_solution_get_no_arrow(rng) -> None:
    contacts = random_contacts(rng, 3)
    f = np.array([[np.nan, 0, 0], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    assert arrow_points(contacts, f, 0.01).shape == (1, 2, 3)
    assert arrow_points([], np.zeros((0, 3)), 0.01).shape == (0, 2, 3)


@pytest.mark.parametrize(("largest", "expected"), [(0.45, 0.2), (1.0, 0.5), (3.0, 1.0), (250.0, 100.0), (0.0, None)])
def test_automatic_arrow_scale_is_a_round_number(largest: float, expected: float | None) -> None:
    npc = nice_newtons_per_cm(largest, longest_cm=3.0)
    assert npc == pytest.approx(expected)
    if npc is not None:
        assert largest / npc <= 3.0 + 1e-9, "the largest arrow is at most 3 cm"


def test_contact_points_are_small_spheres_at_the_contacts(rng) -> None:
    contacts = random_contacts(rng, 4)
    inst = point_instances(contacts, radius=0.002)
    assert np.allclose(inst.positions, [c.p_world for c in contacts])
    assert np.allclose(inst.scales, 0.002) and len(inst) == 4
