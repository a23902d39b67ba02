import numpy as np
import pytest

from hand_ocp import Hand


@pytest.fixture(scope="session")
def hand():
    return Hand.default()


@pytest.fixture(scope="session")
def upper_limb():
    return Hand.upper_limb()


EPS = np.finfo(float).eps


def central_difference_bound(d_h, d_2h, f_max, h, safety=4.0):
    """Elementwise error bound of a central difference ``d_h`` with step ``h``.

    The truncation error is O(h^2), so the same difference at 2h estimates it by Richardson:
    ``d_2h - d_h ~ 3 e(h)``; rounding adds ``eps f_max / h`` for function values of size
    ``f_max``. ``safety`` covers the higher-order terms of both estimates.
    """
    return safety * (np.abs(d_2h - d_h) / 3.0 + EPS * f_max / h)


def random_states(hand, n, seed):
    """``n`` seeded states: q uniform within the joint limits, v ~ N(0, 2) rad/s, a ~ N(0, 20) rad/s²."""
    rng = np.random.default_rng(seed)
    lo, hi = hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit
    q = rng.uniform(lo, hi, size=(n, hand.nq))
    v = rng.normal(0.0, 2.0, size=(n, hand.nq))
    a = rng.normal(0.0, 20.0, size=(n, hand.nq))
    return q, v, a


HINGE_URDF = (
    "<robot name='hinge'><link name='base'/><link name='arm'><inertial><mass value='0.1'/>"
    "<inertia ixx='1e-4' iyy='1e-4' izz='1e-4' ixy='0' ixz='0' iyz='0'/></inertial></link>"
    "<joint name='hinge_flex' type='revolute'><parent link='base'/><child link='arm'/>"
    "<axis xyz='0 0 1'/><limit lower='-2' upper='2' effort='1' velocity='1'/></joint></robot>"
)


def hinge_urdf(directory):
    """A one-hinge URDF (revolute about z at the origin) written into ``directory``."""
    path = directory / "hinge.urdf"
    path.write_text(HINGE_URDF)
    return path
