"""Pushes: the half-sine profile, its impulse, and the wrench written into MuJoCo."""

import math

import mujoco
import numpy as np
import pytest

from exostab.errors import ConfigError
from exostab.model.description import load_description
from exostab.model.mjcf import build_mujoco_model
from exostab.sim.push import Push, apply_pushes


def test_impulse_matches_the_integral_of_the_profile():
    push = Push(peak_force=250.0, direction=0.3, start=0.5, duration=0.15)
    times = np.linspace(0.4, 0.8, 40001)
    forces = np.array([push.force_at(t) for t in times])
    impulse = np.trapezoid(np.linalg.norm(forces, axis=1), times)
    assert impulse == pytest.approx(push.impulse, rel=1e-6)
    assert np.allclose(forces[:, 2], 0.0)
    heading = forces[np.argmax(np.linalg.norm(forces, axis=1))]
    assert math.atan2(heading[1], heading[0]) == pytest.approx(0.3)


def test_no_force_outside_the_window():
    push = Push(peak_force=100.0, start=1.0, duration=0.2)
    assert not push.force_at(0.999).any()
    assert not push.force_at(1.201).any()
    assert np.linalg.norm(push.force_at(1.1)) == pytest.approx(100.0)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"peak_force": -1.0}, "push.peak_force"), ({"peak_force": 1.0, "duration": 0.0}, "push.duration")],
)
def test_bad_push_names_the_field(kwargs, field):
    with pytest.raises(ConfigError, match=field):
        Push(**kwargs)


def test_wrench_in_mujoco_is_the_force_at_the_stated_point():
    description = load_description("atalante_loaded")
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    data.time = 1.1
    push = Push(peak_force=200.0, direction=math.pi / 2, start=1.0, duration=0.2, height=0.3)
    apply_pushes(model, data, (push,))
    force, torque = data.xfrc_applied[1, :3], data.xfrc_applied[1, 3:]
    assert np.allclose(force, [0.0, 200.0, 0.0], atol=1e-9)
    arm = data.xpos[1] + [0.0, 0.0, 0.3] - data.xipos[1]
    assert np.allclose(torque, np.cross(arm, force))
    data.time = 2.0
    apply_pushes(model, data, (push,))
    assert not data.xfrc_applied[1].any()
