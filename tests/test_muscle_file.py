"""Malformed muscle files get an error naming the path and the field."""

import copy
import functools
import tomllib
from pathlib import Path

import pytest

from hand_ocp import Hand
from hand_ocp.model import muscle_design, muscle_file
from hand_ocp.musculotendon_paths import on_chain


@pytest.fixture(scope="module")
def default_data():
    with open(muscle_design.DEFAULT_FILE, "rb") as handle:
        return tomllib.load(handle)


def _parse(hand, data):
    links = [p.body for path in hand.muscle_paths for p in path.points]
    import pinocchio as pin

    links = [f.name for f in hand.pinocchio_model.frames if f.type == pin.FrameType.BODY]
    from hand_ocp.model import muscle_design as md

    return muscle_file.parse(data, links, md.reference_lengths(hand.geometry), on_chain=functools.partial(on_chain, hand.pinocchio_model))


def test_default_file_parses(hand, default_data):
    assert len(_parse(hand, default_data)) == 47


def test_unknown_body(hand, default_data):
    data = copy.deepcopy(default_data)
    data["paths"][4]["points"][3]["body"] = "index_prox"
    with pytest.raises(muscle_file.MuscleFileError, match=r"path 'FDP2', points\[3\], field 'body': unknown link 'index_prox'"):
        _parse(hand, data)


def test_missing_key(hand, default_data):
    data = copy.deepcopy(default_data)
    del data["paths"][8]["role"]
    with pytest.raises(muscle_file.MuscleFileError, match=r"path 'EDC2': missing key 'role'"):
        _parse(hand, data)
    data = copy.deepcopy(default_data)
    del data["paths"][8]["obstacles"][0]["axis"]
    with pytest.raises(muscle_file.MuscleFileError, match=r"path 'EDC2', obstacles\[0\]: missing key 'axis'"):
        _parse(hand, data)


def test_non_finite_number(hand, default_data):
    data = copy.deepcopy(default_data)
    data["paths"][0]["points"][2]["scaled"][1] = float("nan")
    with pytest.raises(muscle_file.MuscleFileError, match=r"path 'FDS2', points\[2\], field 'scaled': non-finite"):
        _parse(hand, data)
    data = copy.deepcopy(default_data)
    data["paths"][8]["obstacles"][0]["radius_scaled"] = float("inf")
    with pytest.raises(muscle_file.MuscleFileError, match=r"path 'EDC2', obstacles\[0\], field 'radius_scaled': non-finite"):
        _parse(hand, data)


def test_obstacle_on_a_body_the_segment_does_not_touch(hand, default_data):
    data = copy.deepcopy(default_data)
    data["paths"][8]["obstacles"][0]["body"] = "ring_distal"
    with pytest.raises(muscle_file.MuscleFileError, match=r"path 'EDC2', obstacles\[0\], field 'body': .*ring_distal.* does not touch"):
        _parse(hand, data)


def test_wrong_format_and_bad_toml(tmp_path, hand, default_data):
    data = copy.deepcopy(default_data)
    data["version"] = 7
    with pytest.raises(muscle_file.MuscleFileError, match="unsupported 'version' 7"):
        _parse(hand, data)
    bad = tmp_path / "bad.toml"
    bad.write_text("format = \n")
    with pytest.raises(muscle_file.MuscleFileError, match="not valid TOML"):
        muscle_file.load(bad, ["hand_base"])


def test_hand_without_muscles_says_how_to_get_them(tmp_path):
    hand = Hand.from_urdf(Hand.default().urdf_path)
    with pytest.raises(ValueError, match="Hand.from_files"):
        hand.moment_arms([0.0] * 26)


def test_default_file_regenerates_without_a_loadable_default(monkeypatch, tmp_path):
    """The design needs only the skeleton: with every muscle-file load failing, the default
    file is still regenerated, identical to the committed one."""

    def broken(*args, **kwargs):
        raise muscle_file.MuscleFileError("the default file is broken")

    monkeypatch.setattr(muscle_file, "load", broken)
    path = muscle_design.write_default_file(tmp_path / "muscles.toml")
    assert path.read_text() == muscle_design.DEFAULT_FILE.read_text()


def test_the_format_page_example_loads_and_means_what_it_says(tmp_path):
    """docs/muscle_file.md's complete example (a URDF and a muscle file) loads as written: the
    flexor shortens as the hinge flexes, the extensor lengthens, the cylinder is wrapped."""
    import re

    import numpy as np

    doc = (Path(__file__).resolve().parents[1] / "docs" / "muscle_file.md").read_text()
    (tmp_path / "hinge.urdf").write_text(re.findall(r"```xml\n(.*?)```", doc, flags=re.S)[0])
    (tmp_path / "muscles.toml").write_text(re.findall(r"```toml\n(.*?)```", doc, flags=re.S)[0])
    model = Hand.from_files(tmp_path / "hinge.urdf", tmp_path / "muscles.toml", passive="none")
    assert model.path_names == ["flexor", "extensor"]
    J = model.moment_arms(np.zeros(1))[:, 0]
    assert model.wrapping(np.zeros(1)).tolist() == [1]
    assert abs(J[0] - 0.006) <= 1e-12  # m: wrapped on a cylinder about the joint axis, the radius
    assert J[1] < -0.005  # the extensor, on the other side
    assert model.wrapping(np.array([0.5])).tolist() == [0]  # flexed, the flexor clears it
    assert model.hill_parameters.max_isometric_force.tolist() == [35.0, 28.000000000000004]


def test_version_2_carries_gravity_passive_torques_and_the_muscles_own_numbers(tmp_path):
    """docs/muscle_file.md's version-2 example: gravity and passive torques from the file (never
    by joint name), no roles, forces and slack lengths as data, pennation used, and a path with
    no optimal fibre length that serves the ideal model only."""
    import math
    import re

    import numpy as np

    doc = (Path(__file__).resolve().parents[1] / "docs" / "muscle_file.md").read_text()
    (tmp_path / "hinge.urdf").write_text(re.findall(r"```xml\n(.*?)```", doc, flags=re.S)[0])
    (tmp_path / "v2.toml").write_text(re.findall(r"```toml\n(.*?)```", doc, flags=re.S)[1])
    model = Hand.from_files(tmp_path / "hinge.urdf", tmp_path / "v2.toml")
    np.testing.assert_array_equal(model.gravity_vector, [0.0, -9.81, 0.0])
    np.testing.assert_array_equal(model.passive_torque(np.ones(1), np.ones(1)), [0.0])
    assert [p.role for p in model.muscle_paths] == [None, None]
    hp = model.hill_parameters
    assert hp.max_isometric_force.tolist() == [40.0, 30.0] and hp.tendon_slack_length[0] == 0.065
    assert hp.pennation_angle.tolist() == [0.1, 0.0] and math.isnan(hp.optimal_fiber_length[1])
    q, u = np.zeros(1), np.array([0.5, 0.5])
    np.testing.assert_allclose(model.muscle_force(u, q, np.zeros(1), model="ideal"), [20.0, 15.0], rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="no optimal_fiber_length .* only model='ideal'"):
        model.muscle_force(u, q, np.zeros(1))
    # no passive fibre force on the flexor, stretched past l_m,o in extension: u = 0 gives 0 N,
    # where the same muscle with it on pulls
    from dataclasses import replace

    import casadi as ca

    from hand_ocp import musculotendon_dynamics as md

    assert hp.passive_fiber_force.tolist() == [0.0, 1.0]
    flexor, l_mt = hp.subset([0]), ca.DM(model.musculotendon_length(np.array([-1.5]))[:1])
    assert model.normalised_muscle_length(np.array([-1.5]))[0] > 1.2
    assert float(md.muscle_force_expr(ca.DM([0.0]), l_mt, ca.DM([0.0]), flexor)) == 0.0
    assert float(md.muscle_force_expr(ca.DM([0.0]), l_mt, ca.DM([0.0]), replace(flexor, passive_fiber_force=np.ones(1)))) > 1.0
    # the arguments still override the file
    other = Hand.from_files(tmp_path / "hinge.urdf", tmp_path / "v2.toml", gravity=(0, 0, -9.81), passive="thesis")
    np.testing.assert_array_equal(other.gravity_vector, [0.0, 0.0, -9.81])


@pytest.mark.parametrize("edit, message", [
    ({"max_isometric_force": -1.0}, "'max_isometric_force': must be positive"),
    ({"pcsa": 1e-4}, "exactly one of 'max_isometric_force'"),
    ({"pennation_angle": 2.0}, "'pennation_angle': must be in"),
    ({"tendon_slack": 0.1}, "unknown field"),
])
def test_version_2_hill_tables_are_checked(tmp_path, edit, message):
    import re

    doc = (Path(__file__).resolve().parents[1] / "docs" / "muscle_file.md").read_text()
    data = tomllib.loads(re.findall(r"```toml\n(.*?)```", doc, flags=re.S)[1])
    data["paths"][1]["hill"].update(edit)
    with pytest.raises(muscle_file.MuscleFileError, match=message):
        muscle_file.parse(data, {"base", "arm"}, source="v2.toml")


def test_version_2_takes_pcsa_with_max_stress_too():
    import re

    doc = (Path(__file__).resolve().parents[1] / "docs" / "muscle_file.md").read_text()
    data = tomllib.loads(re.findall(r"```toml\n(.*?)```", doc, flags=re.S)[1])
    del data["paths"][1]["hill"]["max_isometric_force"]
    data["paths"][1]["hill"]["pcsa"] = 2e-4  # m²
    with pytest.raises(muscle_file.MuscleFileError, match="needed by the pcsa"):
        muscle_file.parse(data, {"base", "arm"}, source="v2.toml")
    data["max_stress"] = 3.5e5  # N/m²
    assert muscle_file.parse(data, {"base", "arm"}, source="v2.toml")[1].hill["max_isometric_force"] == 3.5e5 * 2e-4
