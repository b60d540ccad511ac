"""Loading and validating model descriptions; the exported files."""

from __future__ import annotations

import tomllib
from importlib import resources

import numpy as np
import pytest

from exostab.errors import ConfigError
from exostab.model.description import load_description, parse_description


def builtin_data(name="atalante_loaded"):
    return tomllib.loads(resources.files("exostab.model").joinpath("data", f"{name}.toml").read_text())


def test_joint_order_and_henke_axis(description):
    sides = ["Left"] * 6 + ["Right"] * 6
    kinds = ["FrontalHip", "TransverseHip", "SagittalHip", "SagittalKnee", "SagittalAnkle", "HenkeAnkle"] * 2
    assert description.joint_names == tuple(f"{s}{k}Joint" for s, k in zip(sides, kinds, strict=True))
    for joint in description.joints:
        if "Henke" in joint.name:
            np.testing.assert_allclose(joint.axis, [0.788, 0.0, 0.616], atol=1e-3)
            assert abs(np.linalg.norm(joint.axis) - 1.0) < 1e-12


def test_torque_limits_and_gains_from_limits_yaml(description):
    np.testing.assert_array_equal(
        [j.torque_limit for j in description.joints], [350, 180, 219, 219, 184, 82] * 2
    )
    np.testing.assert_array_equal(
        [j.kp for j in description.joints], [41000, 16000, 16000, 24000, 3800, 2500] * 2
    )
    np.testing.assert_array_equal([j.kd for j in description.joints], [500, 140, 140, 200, 30, 15] * 2)


def test_content_hash_is_stable_and_sensitive():
    data = builtin_data()
    first = parse_description(data).content_hash()
    assert first == load_description("atalante_loaded").content_hash()
    data["body"][3]["mass"] += 1e-6
    assert parse_description(data).content_hash() != first


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["body"][3].__setitem__("mass", -1.0), "body[3].mass"),
        (lambda d: d["body"][2].__setitem__("com", [0.0, 1.0]), "body[2].com"),
        (lambda d: d["body"][1]["joint"].__setitem__("range", [0.3, -0.2]), "body[1].joint.range"),
        (lambda d: d["body"][1]["joint"].__setitem__("axis", [0.0, 0.0, 0.0]), "body[1].joint.axis"),
        (lambda d: d["body"][4].__setitem__("parent", "nowhere"), "parent"),
        (lambda d: d["foot"][0].__setitem__("side", "middle"), "foot[0].side"),
        (lambda d: d["foot"][1].__setitem__("load_cells", []), "foot[1].load_cells"),
        (lambda d: d["body"][5].pop("inertia_diag"), "body[5].inertia_diag"),
    ],
)
def test_bad_description_names_the_field(mutate, field):
    data = builtin_data()
    mutate(data)
    with pytest.raises(ConfigError) as error:
        parse_description(data)
    message = str(error.value)
    assert field in message and "\n" not in message


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="model: expected"):
        load_description(tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("[model\nname=")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_description(broken)


def test_sole_frame_is_the_bottom_face_centre(description):
    foot = description.foot("left")
    # Reference sole box: centre (0.06, -3.3e-5, -0.15975), thickness 2 x 0.0049535 (vertical).
    np.testing.assert_allclose(foot.position_sole_in_foot, [0.06, -3.3e-5, -0.15975 - 0.0049535], atol=1e-6)
    np.testing.assert_allclose(foot.sole_half_extent_in_foot, [0.1375, 0.059645, 0.0049535], atol=1e-5)
