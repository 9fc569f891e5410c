"""Shared fixtures: the public hands folder (tests that need it are skipped when it is absent)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

# The test session creates many apps in one process: freezing each one's heap (app.main.freeze_heap) would keep
# every finished test's app alive. Servers the tests start as processes inherit this too.
os.environ.setdefault("HANDBENCH_FREEZE_HEAP", "0")

PUBLIC_HANDS = Path(__file__).resolve().parents[2] / "shared" / "public-hands"


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


def public_hand(folder: str, urdf: str) -> Path:
    path = PUBLIC_HANDS / folder / urdf
    if not path.is_file():
        pytest.skip(f"public hand {path} not available (../shared/public-hands absent)")
    return path
