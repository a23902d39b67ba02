"""Wrapping that cannot lie: points inside cylinders refused or flagged; wraps past half a turn
continuous and flagged (issue: geometry fidelity, item 5)."""

import math
import warnings

import casadi as ca
import numpy as np
import pytest

from hand_ocp import Hand
from hand_ocp.model import muscle_file
from hand_ocp.musculotendon_paths import wrap_length
from conftest import hinge_urdf

#: One hinge about z; a path from the base over a base-fixed cylinder (radius 5 mm at the
#: origin) to a point on the arm. ``{start}`` and ``{end}`` are the two bounding points, m.
HINGE_MUSCLES = """format = "hand_ocp.muscles"
version = 1
[[paths]]
name = "EXT"
muscle = "EXT"
role = "extensor"
points = [{{ body = "base", position = {start} }}, {{ body = "arm", position = {end} }}]
[[paths.obstacles]]
segment = 0
body = "base"
centre = [0.0, 0.0, 0.0]
axis = [0.0, 0.0, 1.0]
radius = 0.005
"""


def _hinge(tmp_path, start, end):
    muscles = tmp_path / "muscles.toml"
    muscles.write_text(HINGE_MUSCLES.format(start=start, end=end))
    return Hand.from_files(hinge_urdf(tmp_path), muscles, passive="none")


def _wrap(P, S, radius):
    return [float(x) for x in ca.evalf(ca.vertcat(*wrap_length(ca.DM(P), ca.DM(S), radius))).full().ravel()]


def test_a_point_inside_its_cylinder_at_rest_is_refused(tmp_path):
    with pytest.raises(muscle_file.MuscleFileError, match=r"path 'EXT', obstacle of segment 0 \(on 'base'\): bounding point 0 .* inside the cylinder .*2\.00 mm from its axis, radius 5\.00 mm"):
        _hinge(tmp_path, "[-0.002, 0.0, 0.0]", "[0.03, 0.0, 0.0]")


def test_a_point_that_enters_the_cylinder_is_flagged_at_run_time(tmp_path):
    """The cylinder (r = 5 mm) sits on the base at (20, 0) mm; the arm point at (0, 20) mm in
    the arm frame is 28 mm from its axis at rest and on the axis at q = -pi/2."""
    muscles = tmp_path / "muscles.toml"
    text = HINGE_MUSCLES.format(start="[-0.03, 0.0, 0.0]", end="[0.0, 0.02, 0.0]")
    muscles.write_text(text.replace("centre = [0.0, 0.0, 0.0]", "centre = [0.02, 0.0, 0.0]"))
    hand = Hand.from_files(hinge_urdf(tmp_path), muscles, passive="none")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert hand.wrapping(np.zeros(1)).tolist() == [0]  # at rest: clear of the cylinder
    inside = np.array([-math.pi / 2])
    assert float(hand.wrapping_fun()(inside)) == -1.0  # the Function reports it
    with pytest.warns(RuntimeWarning, match="EXT:0: a bounding point lies inside the cylinder"):
        assert hand.wrapping(inside).tolist() == [-1]  # and the numeric call warns
    assert np.isfinite(hand.musculotendon_length(inside)).all()


def test_wrap_past_half_a_turn_is_continuous_and_flagged():
    """P = (2, 0, 0) and S on a circle of radius 2 about a unit cylinder: tangent angles
    acos(1/2) = pi/3 each, so phi = Delta - 2 pi/3 reaches pi at Delta = 5 pi/3. The printed
    rule (Eq 3.6, phi <= pi) would switch there to the straight chord (2 m) from the wrapped
    2 sqrt(3) + pi m; the length stays continuous and the flag says 2."""
    P = np.array([2.0, 0.0, 0.0])
    radius = -1.0  # sense: counter-clockwise about +z from P to S
    at = lambda delta: np.array([2 * math.cos(delta), 2 * math.sin(delta), 0.0])  # noqa: E731
    onset = 5 * math.pi / 3
    (l_below, f_below), (l_above, f_above) = _wrap(P, at(onset - 1e-9), radius), _wrap(P, at(onset + 1e-9), radius)
    assert (f_below, f_above) == (1.0, 2.0)
    assert abs(l_above - l_below) < 1e-8  # m over 2e-9 rad of a 1 m/rad slope
    assert l_below == pytest.approx(2 * math.sqrt(3) + math.pi, abs=1e-8)
    # far from the flag: a wrap of a third of a turn, the closed form
    length, flag = _wrap(P, at(math.pi), radius)
    assert flag == 1.0 and length == pytest.approx(2 * math.sqrt(3) + math.pi / 3, abs=1e-14)


def test_numeric_wrapping_warns_about_suspect_flags(hand):
    q = np.random.default_rng(0).uniform(hand.pinocchio_model.lowerPositionLimit, hand.pinocchio_model.upperPositionLimit, (10000, hand.nq))
    with pytest.warns(RuntimeWarning, match="wraps beyond half a turn"):
        flags = hand.wrapping(q)
    assert set(np.unique(flags)) <= {0, 1, 2}
    assert (flags == -1).sum() == 0  # no default path enters a cylinder over the joint range
