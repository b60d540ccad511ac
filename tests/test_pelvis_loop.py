"""The pelvis loop's ankle corrections undo the pelvis roll/pitch error (small-angle map)."""

import math

import numpy as np

from exostab.control.pelvis_loop import pelvis_loop_correction


def test_correction_turns_the_body_back_onto_the_setpoint():
    rng = np.random.default_rng(0)
    for _ in range(20):
        axis_sagittal = np.array([0.0, 1.0, 0.0]) + 0.2 * rng.normal(size=3)
        axis_henke = np.array([1.0, 0.0, 0.3]) + 0.2 * rng.normal(size=3)
        yaw = rng.uniform(-0.3, 0.3)
        rpy = np.array([*rng.uniform(-0.1, 0.1, 2), yaw])
        setpoint = np.array([*rng.uniform(-0.1, 0.1, 2), 0.0])
        omega = rng.normal(size=3)
        correction, rate = pelvis_loop_correction(
            rpy, omega, setpoint, np.zeros(3), axis_sagittal, axis_henke
        )
        # The body above a fixed foot turns by −(s Δq_sa + a Δq_ha): that must be the error
        # rotated from the heading frame to the world.
        turned = -(axis_sagittal * correction[0] + axis_henke * correction[1])[:2]
        c, s = math.cos(yaw), math.sin(yaw)
        error_world = np.array([[c, -s], [s, c]]) @ (setpoint[:2] - rpy[:2])
        assert np.allclose(turned, error_world, atol=1e-12)
        turned_rate = -(axis_sagittal * rate[0] + axis_henke * rate[1])[:2]
        assert np.allclose(turned_rate, -omega[:2], atol=1e-12)
