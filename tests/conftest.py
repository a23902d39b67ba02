import numpy as np
import pytest

from hand_ocp import Hand


@pytest.fixture(scope="session")
def hand():
    return Hand.default()


@pytest.fixture(scope="session")
def upper_limb():
    return Hand.upper_limb()


def random_states(hand, n, seed):
    """``n`` seeded states: q uniform within the joint limits, v ~ N(0, 2) rad/s, a ~ N(0, 20) rad/s²."""
    rng = np.random.default_rng(seed)
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    q = rng.uniform(lo, hi, size=(n, hand.nq))
    v = rng.normal(0.0, 2.0, size=(n, hand.nq))
    a = rng.normal(0.0, 20.0, size=(n, hand.nq))
    return q, v, a
