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
