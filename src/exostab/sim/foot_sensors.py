"""Foot force sensing in simulation: MuJoCo's sole force/torque sensors → the four 3-axis load
cells of each foot (rigid-plate model of :mod:`exostab.model.load_cells`)."""

from __future__ import annotations

import mujoco
import numpy as np

from exostab.model.description import ExoDescription
from exostab.model.load_cells import LoadCellArray


class FootForceReader:
    """Reads the ground reaction on each sole from a MuJoCo model built by
    :func:`exostab.model.mjcf.build_mujoco_model`.

    MuJoCo's force/torque sensors report what the sole body exerts on its parent; the ground
    reaction on the sole is its negative (sole massless and welded).
    """

    def __init__(self, model: mujoco.MjModel, description: ExoDescription) -> None:
        self.sides = tuple(foot.side for foot in description.feet)
        self.arrays = {foot.side: LoadCellArray.from_foot(foot) for foot in description.feet}
        self._force_slices = {}
        self._torque_slices = {}
        for side in self.sides:
            for kind, slices in (("force", self._force_slices), ("torque", self._torque_slices)):
                sensor = model.sensor(f"{side}_sole_{kind}")
                slices[side] = slice(int(sensor.adr[0]), int(sensor.adr[0]) + 3)

    def sole_wrench(self, data: mujoco.MjData, side: str) -> tuple[np.ndarray, np.ndarray]:
        """Ground-on-sole force [N] and torque about the sole origin [N·m], in the sole frame."""
        return (
            -data.sensordata[self._force_slices[side]].copy(),
            -data.sensordata[self._torque_slices[side]].copy(),
        )

    def corner_forces(self, data: mujoco.MjData, side: str) -> np.ndarray:
        """(4, 3) load-cell forces in [N] in the sole frame, in the description's cell order."""
        return self.arrays[side].corner_forces(*self.sole_wrench(data, side))
