"""The rigid-plate load-cell split is exact and consistent."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from exostab.model.load_cells import LoadCellArray

finite = st.floats(-500.0, 500.0, allow_nan=False)


def cells(description, side="left"):
    return LoadCellArray.from_foot(description.foot(side))


@settings(max_examples=200, deadline=None)
@given(force=st.tuples(finite, finite, st.floats(0.0, 2000.0)), torque=st.tuples(finite, finite, finite))
def test_split_reproduces_the_wrench(description, force, torque):
    array = cells(description)
    forces = array.corner_forces(np.array(force), np.array(torque))
    total_force, total_torque = array.wrench(forces)
    np.testing.assert_allclose(total_force, force, atol=1e-9)
    np.testing.assert_allclose(total_torque, torque, atol=1e-9)


def test_cop_from_cells_is_the_cop_in_the_cell_plane(description):
    array = cells(description)
    rng = np.random.default_rng(1)
    for _ in range(50):
        normal = rng.uniform(100.0, 800.0)
        cop = rng.uniform([-0.05, -0.02], [0.15, 0.02])
        shear = rng.uniform(-50.0, 50.0, 2)
        force = np.array([*shear, normal])
        # A point force at the ground COP (z = 0 in the sole frame).
        torque = np.cross([cop[0], cop[1], 0.0], force)
        estimated = array.center_of_pressure(array.corner_forces(force, torque))
        height = array.height_cells_above_sole
        np.testing.assert_allclose(estimated, cop + height * shear / normal, atol=1e-12)


def test_unloaded_foot_has_no_cop(description):
    array = cells(description)
    assert np.all(np.isnan(array.center_of_pressure(np.zeros((4, 3)))))


def test_centred_vertical_load_is_shared_by_left_and_right_cells(description):
    array = cells(description)
    # The cells are symmetric about y = const in the sole frame; load that line.
    force = np.array([0.0, 0.0, 400.0])
    line_y = array.position_cells_in_sole[:, 1].mean()
    forces = array.corner_forces(force, np.cross([0.0, line_y, 0.0], force))
    assert np.all(forces[:, 2] > 0.0)
    np.testing.assert_allclose(forces[0, 2], forces[1, 2], rtol=1e-9)  # front pair
    np.testing.assert_allclose(forces[2, 2], forces[3, 2], rtol=1e-9)  # rear pair
