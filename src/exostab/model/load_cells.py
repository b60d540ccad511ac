"""The four 3-axis load cells under each sole, as a rigid sole plate on four equal cells.

ATALANTE's sole is a stiff plate resting on four 3-axis load cells near its corners. A rigid
plate on identical cells (vertical stiffness k_z, shear stiffness k_s, the same for all four)
moves as a rigid body, so each cell's vertical force is an affine function of its position and
its shear force a rigid in-plane displacement field. That fixes the otherwise indeterminate
split of the sole wrench into 4 × 3 cell forces: it is the minimum-norm split, computed
separately for the vertical part (Fz, Mx, My) and the in-plane part (Fx, Fy, Mz).

The split is exact: the cell forces sum to the measured force and reproduce the measured moment
about the cell plane. Hence the COP computed from the cells, ``Σ fz_i p_i / Σ fz_i``, is the COP
in the cell plane, a few millimetres above the ground; the difference to the ground COP is
``z_cells · F_horizontal / Fz``.

Frames: everything here is in the sole frame (origin at the centre of the sole's bottom face,
axes of the foot body: x toward the toe, y to the left, z up); forces in [N], moments in [N·m].
"""

from __future__ import annotations

import numpy as np

from exostab.model.description import Foot


class LoadCellArray:
    """The four load cells of one foot.

    names: cell names, in the description's order; position_cells_in_sole: (4, 3) in [m].
    """

    def __init__(self, names: tuple[str, ...], position_cells_in_sole: np.ndarray) -> None:
        positions = np.asarray(position_cells_in_sole, dtype=float)
        if positions.shape != (4, 3):
            raise ValueError(f"position_cells_in_sole: expected shape (4, 3), got {positions.shape}")
        self.names = tuple(names)
        self.position_cells_in_sole = positions
        self.height_cells_above_sole = float(positions[:, 2].mean())
        x, y = positions[:, 0], positions[:, 1]
        # Rows: Σ fz, Σ y fz (= Mx), -Σ x fz (= My) about the cell-plane point above the origin.
        vertical = np.vstack([np.ones(4), y, -x])
        self._vertical_split = np.linalg.pinv(vertical)
        # Unknowns (fx_1..4, fy_1..4); rows: Σ fx, Σ fy, Σ (x fy - y fx) (= Mz).
        planar = np.zeros((3, 8))
        planar[0, :4] = 1.0
        planar[1, 4:] = 1.0
        planar[2, :4] = -y
        planar[2, 4:] = x
        self._planar_split = np.linalg.pinv(planar)

    @classmethod
    def from_foot(cls, foot: Foot) -> LoadCellArray:
        """The load cells of ``foot``, positions converted from the foot to the sole frame."""
        origin = foot.position_sole_in_foot
        return cls(
            tuple(cell.name for cell in foot.load_cells),
            np.array([np.asarray(cell.pos) - origin for cell in foot.load_cells]),
        )

    def corner_forces(self, force_in_sole: np.ndarray, torque_in_sole: np.ndarray) -> np.ndarray:
        """(4, 3) cell forces in [N] from the ground-on-sole wrench at the sole-frame origin.

        force_in_sole: (3,) in [N]; torque_in_sole: (3,) about the sole origin, in [N·m].
        """
        force = np.asarray(force_in_sole, dtype=float)
        torque = np.asarray(torque_in_sole, dtype=float)
        # Moment about the point of the cell plane above the sole origin.
        torque_at_cells = torque - np.cross([0.0, 0.0, self.height_cells_above_sole], force)
        forces = np.empty((4, 3))
        forces[:, 2] = self._vertical_split @ np.array([force[2], torque_at_cells[0], torque_at_cells[1]])
        planar = self._planar_split @ np.array([force[0], force[1], torque_at_cells[2]])
        forces[:, 0], forces[:, 1] = planar[:4], planar[4:]
        return forces

    def wrench(self, corner_forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Inverse of :meth:`corner_forces`: (force, torque about the sole origin) of the cells."""
        corner_forces = np.asarray(corner_forces, dtype=float)
        force = corner_forces.sum(axis=0)
        torque = np.cross(self.position_cells_in_sole, corner_forces).sum(axis=0)
        return force, torque

    def center_of_pressure(self, corner_forces: np.ndarray, min_normal_force: float = 1.0) -> np.ndarray:
        """COP (x, y) in the sole frame in [m] from the cells' vertical forces; NaN when the
        total normal force is below ``min_normal_force`` [N] (foot unloaded)."""
        normal = np.asarray(corner_forces, dtype=float)[:, 2]
        total = normal.sum()
        if total < min_normal_force:
            return np.full(2, np.nan)
        return normal @ self.position_cells_in_sole[:, :2] / total
