"""The MuJoCo model is the same mechanism as the Pinocchio model: frames, masses, inertias, collision shapes."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from app.core.library import get_hand
from app.core.presets import grasp_preset
from app.sim.model import build_model

HANDS = ("quad4", "tri8", "tri9", "dhmn5", "linkage3")


def _random_q(hand, rng):
    return rng.uniform(hand.lower, hand.upper)


@pytest.mark.parametrize("hand_id", HANDS)
def test_body_frames_equal_pinocchio_frames(hand_id):
    hand = get_hand(hand_id)
    sim = build_model(hand)
    data = mujoco.MjData(sim.model)
    pdata = hand.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = hand.q_joints(_random_q(hand, rng))
        data.qpos[sim.qpos_joint] = q
        mujoco.mj_kinematics(sim.model, data)
        pin.framesForwardKinematics(hand.model, pdata, q)
        for link in hand.doc.links:  # every link, fixed ones included (fusestatic off)
            b = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, link)
            assert b >= 0, f"link {link} lost"
            M = pdata.oMf[hand.frame_id(link)]
            np.testing.assert_allclose(data.xpos[b], M.translation, atol=1e-12)
            np.testing.assert_allclose(data.xmat[b].reshape(3, 3), M.rotation, atol=1e-12)


@pytest.mark.parametrize("hand_id", HANDS)
def test_mass_matrix_and_masses_equal_pinocchio(hand_id):
    """Joint-space mass matrix (crba) and gravity torques: every link's mass, COM and inertia tensor enter."""
    hand = get_hand(hand_id)
    sim = build_model(hand)
    model, data = sim.model, mujoco.MjData(sim.model)
    for loop in sim.loops:  # a linkage finger's loop bodies (app.sim.linkages) are not in the Pinocchio model
        model.body_mass[list(loop.bodies)] = 0.0
        model.body_inertia[list(loop.bodies)] = 0.0
    pdata = hand.model.createData()
    masses = {link: i.mass for link, i in hand.doc.inertials.items()}
    for link, m in masses.items():
        b = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, link)
        assert model.body_mass[b] == pytest.approx(m, rel=1e-12)
    rng = np.random.default_rng(4)
    for _ in range(3):
        q = hand.q_joints(_random_q(hand, rng))
        data.qpos[sim.qpos_joint] = q
        mujoco.mj_forward(model, data)
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M)
        dof = sim.dof_joint
        M_pin = pin.crba(hand.model, pdata, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        np.testing.assert_allclose(M[np.ix_(dof, dof)], M_pin, atol=1e-12 + 1e-9 * np.abs(M_pin).max())
        g_pin = pin.computeGeneralizedGravity(hand.model, pdata, q)
        model.opt.gravity[:] = hand.model.gravity.linear
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(data.qfrc_bias[dof], g_pin, atol=1e-12 + 1e-9 * np.abs(g_pin).max())


def test_collision_shapes_and_object():
    hand = get_hand("quad4")
    preset = grasp_preset(hand, "cylinder3kg")
    obj = preset.grasp_object()
    sim = build_model(hand, obj)
    model = sim.model
    hand_geoms = [g for g in range(model.ngeom) if sim.geom_link[g] is not None]
    assert len(hand_geoms) == len(hand.collisions)
    assert model.body_mass[sim.object_body] == pytest.approx(3.0)
    I = np.diag(obj.inertia_object)
    np.testing.assert_allclose(np.sort(model.body_inertia[sim.object_body]), np.sort(I), rtol=1e-9)
    g = next(g for g in range(model.ngeom) if sim.geom_link[g] is None)
    assert model.geom_size[g][:2] == pytest.approx([0.035, obj.size[1] / 2])
    # hand-hand pairs never collide, hand-object pairs do
    hc, ha = model.geom_contype[hand_geoms], model.geom_conaffinity[hand_geoms]
    assert not np.any(hc[:, None] & ha[None, :])
    assert np.all(hc & model.geom_conaffinity[g])
    assert model.neq == sum(1 for j in hand.joints if not j.actuated)
