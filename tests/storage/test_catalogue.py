"""HandCatalogue: one owner answers "id -> HandModel" for seed and uploaded hands; its LRU and the
consumers' per-hand caches let go of a hand that is evicted or deleted; no consumer writes into a hand."""

from __future__ import annotations

import dataclasses
import gc
import weakref

import numpy as np
import pytest

from app.core import closing, dynamics
from app.core.contact import moved_shapes
from app.core.errors import ConflictError, ForbiddenError, HandNotFoundError
from app.core.hand import HandModel
from app.core.library import HANDS_DIR, read_metadata
from app.core.memo import Bounded, PerHand
from app.storage import HandCatalogue, Store
from tests.api.conftest import gripper_urdf

LIBRARY = ("dhmn5", "linkage3", "quad4", "tri8", "tri9")


@pytest.fixture
def catalogue(tmp_path) -> HandCatalogue:
    return HandCatalogue(Store(tmp_path / "data"))


def test_library_hands_come_first_and_are_built_once(catalogue):
    assert [e.id for e in catalogue.list_hands()] == sorted(LIBRARY)
    tri8 = catalogue.get_hand("tri8")
    assert catalogue.get_hand("tri8") is tri8
    counts = read_metadata(HANDS_DIR / "tri8")["counts"]  # the hand file's own statement
    assert (tri8.n_joints, tri8.n_act) == (counts["joints"], counts["actuated"])
    assert catalogue.origin("tri8") == "library"


def test_an_upload_is_listed_loaded_and_forgotten_when_deleted(catalogue):
    manifest = catalogue.add_hand(gripper_urdf("grip").encode(), "grip.urdf")
    assert manifest["id"] == "grip" and [e.id for e in catalogue.list_hands()][-1] == "grip"
    hand = catalogue.get_hand("grip")
    assert hand.n_act == 4 and catalogue.origin("grip") == "upload"  # two fingers of two revolute joints
    assert "grip" in catalogue.cached_ids()
    catalogue.delete_hand("grip")
    assert "grip" not in catalogue.cached_ids()
    with pytest.raises(HandNotFoundError) as err:
        catalogue.get_hand("grip")
    assert "tri8" in err.value.message  # lists the valid choices


def test_a_hand_replaced_by_another_process_is_built_anew(tmp_path):
    """Two catalogues on one data folder (two server processes): one deletes and re-uploads the id, the
    other serves the new revision, not its kept model."""
    first, second = HandCatalogue(Store(tmp_path)), HandCatalogue(Store(tmp_path))
    first.add_hand(gripper_urdf("grip", effort=2.0).encode(), "grip.urdf")
    old = first.get_hand("grip")
    assert old.joint("index_j0").effort_limit == pytest.approx(2.0)
    second.delete_hand("grip")
    with pytest.raises(HandNotFoundError):
        first.get_hand("grip")  # deleted elsewhere: not served from the kept model
    second.add_hand(gripper_urdf("grip", effort=5.0).encode(), "grip.urdf")
    new = first.get_hand("grip")
    assert new is not old and new.joint("index_j0").effort_limit == pytest.approx(5.0)


def test_library_ids_are_reserved(catalogue):
    with pytest.raises(ConflictError):
        catalogue.add_hand(gripper_urdf().encode(), "g.urdf", "tri8")
    with pytest.raises(ForbiddenError):
        catalogue.delete_hand("tri8")


def test_the_lru_keeps_at_most_max_hands_and_drops_the_least_recent(tmp_path):
    catalogue = HandCatalogue(Store(tmp_path), max_hands=2)
    tri8 = catalogue.get_hand("tri8")
    catalogue.get_hand("quad4")
    catalogue.get_hand("tri8")  # tri8 is now the most recent
    catalogue.get_hand("tri9")
    assert catalogue.cached_ids() == ["tri8", "tri9"]
    assert catalogue.get_hand("tri8") is tri8
    catalogue.get_hand("quad4")
    catalogue.get_hand("tri9")
    assert catalogue.get_hand("tri8") is not tri8  # evicted, then built again


def test_consumers_write_nothing_into_the_hand_and_let_go_of_a_deleted_one(catalogue):
    assert "derived" not in {f.name for f in dataclasses.fields(HandModel)}
    catalogue.add_hand(gripper_urdf("grip").encode(), "grip.urdf")
    hand = catalogue.get_hand("grip")
    before = dict(vars(hand))
    closing.closing_directions(hand)
    moved_shapes(hand, 0)
    dynamics.gravity_torques(hand, hand.q_neutral)
    assert vars(hand).keys() == before.keys() and all(vars(hand)[k] is v for k, v in before.items())
    ref = weakref.ref(hand)
    catalogue.delete_hand("grip")
    del hand
    gc.collect()
    assert ref() is None  # neither the catalogue nor any consumer cache keeps a deleted hand alive


def test_gravity_models_per_hand_are_bounded_and_linear_in_g(catalogue):
    hand = catalogue.get_hand("tri8")
    q = np.asarray(hand.q_neutral, dtype=float) + 0.1
    g1, g2 = np.array([0.0, 0.0, -9.81]), np.array([1.5, -2.0, 0.0])
    taus = [dynamics.gravity_torques(hand, q, k * g1) for k in range(1, 21)]  # 20 distinct vectors
    assert len(dynamics._gravity_models(hand)) == dynamics.GRAVITY_MODELS_PER_HAND
    np.testing.assert_allclose(taus[19], 20 * taus[0], rtol=1e-9, atol=1e-12)  # gravity torque is linear in g
    both = dynamics.gravity_torques(hand, q, g1 + g2)
    np.testing.assert_allclose(both, taus[0] + dynamics.gravity_torques(hand, q, g2), rtol=1e-9, atol=1e-12)


def test_per_hand_and_bounded_caches(catalogue):
    made = []
    per_hand: PerHand[str] = PerHand(lambda hand: made.append(hand.id) or hand.id.upper())
    a, b = catalogue.get_hand("tri8"), catalogue.get_hand("quad4")
    assert (per_hand(a), per_hand(b), per_hand(a)) == ("TRI8", "QUAD4", "TRI8") and made == ["tri8", "quad4"]
    bounded: Bounded[int] = Bounded(3)
    assert [bounded.get(k, lambda k=k: k * k) for k in range(5)] == [0, 1, 4, 9, 16] and len(bounded) == 3
    assert bounded.get(0, lambda: -1) == -1  # the oldest was forgotten, so it is made again
