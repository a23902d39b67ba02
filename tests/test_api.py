"""The public API: immutable models with copy-style variants, deprecated names, batched calls,
and the README's and the docstrings' examples run as written."""

import doctest
import importlib
import pkgutil
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import hand_ocp
from hand_ocp import checks, skeletal_dynamics
from conftest import random_states

README = Path(__file__).resolve().parents[1] / "README.md"


@pytest.mark.parametrize("name, value", [
    ("passive_parameters", None), ("gravity_vector", np.zeros(3)), ("muscle_paths", ()), ("joint_names", []), ("geometry", None), ("nq", 3),
])  # fmt: skip
def test_assigning_a_frozen_attribute_raises(hand, name, value):
    with pytest.raises(AttributeError, match="immutable"):
        setattr(hand, name, value)


def test_what_the_graphs_depend_on_cannot_be_changed_in_place(hand):
    with pytest.raises(ValueError, match="read-only"):
        hand.gravity_vector[2] = 0.0
    with pytest.raises(ValueError, match="read-only"):
        hand.passive_parameters.damping[0] = 0.0
    path = hand.muscle_paths[0]
    with pytest.raises(AttributeError):
        path.name = "other"
    with pytest.raises(ValueError, match="read-only"):
        path.points[0].position[0] = 1.0
    with pytest.raises(TypeError, match="immutable"):
        path.hill["optimal_fiber_length"] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        hand.hill_parameters.tendon_slack_length[0] = 0.0
    names = hand.joint_names
    names[0] = "changed"
    assert hand.joint_names[0] == "thumb_cmc_abd"  # a copy each call


def test_with_passive_changes_joint_torque(hand):
    q, v, a = random_states(hand, 3, seed=21)
    none = hand.with_passive("none")
    f_before = hand.joint_torque_fun()
    # no passive torque: the muscles supply exactly the link torque
    assert np.abs(none.joint_torque(q, v, a) - hand.inverse_dynamics(q, v, a)).max() < 1e-14
    assert np.abs(hand.joint_torque(q, v, a) - none.joint_torque(q, v, a)).max() > 1e-3  # N·m: the original keeps its own
    assert hand.joint_torque_fun() is f_before  # its cached graph is untouched
    # a user table: double the thesis damping; the damping torque doubles
    thesis = hand.passive_parameters
    doubled = skeletal_dynamics.PassiveParameters(2 * thesis.damping, thesis.linear, thesis.double_exponential, thesis.sources)
    assert np.allclose(hand.with_passive(doubled).damping_torque(v), 2 * hand.damping_torque(v), rtol=1e-14, atol=0)
    with pytest.raises(ValueError, match="passive must be"):
        hand.with_passive("thesys")


def test_with_gravity_changes_only_gravity(hand):
    q = random_states(hand, 1, seed=22)[0]
    upside_down = hand.with_gravity([0.0, 0.0, 9.81])
    assert np.allclose(upside_down.gravity(q), -hand.gravity(q), rtol=1e-13, atol=1e-15)
    assert np.all(upside_down.musculotendon_length(q) == hand.musculotendon_length(q))


def test_deprecated_names_warn_once(hand, monkeypatch):
    monkeypatch.setattr(checks, "_DEPRECATED_WARNED", set())
    with pytest.warns(DeprecationWarning, match="Hand.path_names"):
        assert hand.muscle_names == hand.path_names
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert hand.muscle_names == hand.path_names  # the second time: silent
    assert not hasattr(hand, "moment_arm_fun")  # removed after its deprecation


def test_numeric_twins_and_batches_equal_single_calls(hand):
    q, v, _ = random_states(hand, 3, seed=23)
    u = np.random.default_rng(23).uniform(0, 1, (3, hand.n_paths))
    M, X, W, F = hand.mass_matrix(q), hand.marker_positions(q), hand.wrapping(q), hand.muscle_force(u, q, v)
    P = hand.body_placements(q)
    assert M.shape == (3, hand.nq, hand.nq) and X.shape == (3, len(hand.marker_set), 3) and W.shape == (3, len(hand.obstacle_names))
    for k in range(3):
        assert np.abs(M[k] - hand.mass_matrix(q[k])).max() < 1e-15
        assert np.abs(X[k] - hand.marker_positions(q[k])).max() < 1e-15
        assert np.all(W[k] == hand.wrapping(q[k]))
        assert np.abs(F[k] - hand.muscle_force(u[k], q[k], v[k])).max() < 1e-12
        assert all(np.abs(P[name][k] - T).max() < 1e-15 for name, T in hand.body_placements(q[k]).items())


def _readme_python_blocks():
    return re.findall(r"```python\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_quick_examples_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the examples write files (view.html, pinch.png) into the working folder
    blocks = _readme_python_blocks()
    assert blocks, "the README has no python example"
    for code in blocks:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # reserve reports of the example motion
            exec(compile(code, str(README), "exec"), {})


def _docstring_modules():
    return [m.name for m in pkgutil.walk_packages(hand_ocp.__path__, "hand_ocp.") if m.name != "hand_ocp.cli"]


def test_docstring_examples_run():
    """Every ``Examples`` section of the package, as doctests."""
    attempted = 0
    for name in _docstring_modules():
        module = importlib.import_module(name)
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE, verbose=False)
        assert result.failed == 0, f"doctest failures in {name}"
        attempted += result.attempted
    assert attempted >= 5, f"only {attempted} docstring examples found"
