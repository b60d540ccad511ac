"""The stance ankle (paper Sec. III-B and III-C), in one place for every controller that has a
foot on the ground: the walking controller and the single-support pose hold.

Per tick, for one leg's (sagittal, Henke) ankle joints:

- ``pelvis_loop``: PD on the pelvis roll/pitch error measured by the pelvis IMU, mapped to the
  ankle joints through the stance ankle axes (:func:`~exostab.control.pelvis_loop.pelvis_loop_correction`),
  instead of the joint PD the caller computed;
- ``cop_filter``: the torques are saturated so the COP implied by the measured corner forces
  stays inside the sole shrunk by α (:class:`~exostab.control.cop_filter.CopFilter`).

(:mod:`exostab.control.kernel` has the compiled copy of this, tested against it.)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from exostab.control.ankle_kinematics import AnkleGeometry, AnkleKinematics
from exostab.control.cop_filter import CopFilter, CopFilterResult
from exostab.control.pelvis_loop import pelvis_loop_correction
from exostab.control.sensors import SensorReading
from exostab.model.description import ExoDescription


class StanceAnkle:
    """The stance-ankle law of one leg.

    kp, kd: the joint gains of the whole model (n,); pelvis_kp_scale, pelvis_kd_scale: the pelvis
    loop's gains relative to them; cop_alpha: the COP filter's sole shrink factor.
    """

    def __init__(
        self,
        description: ExoDescription,
        side: str,
        kp: np.ndarray,
        kd: np.ndarray,
        pelvis_loop: bool,
        cop_filter: bool,
        cop_alpha: float,
        pelvis_kp_scale: float,
        pelvis_kd_scale: float,
    ) -> None:
        self.side = side
        self.geometry = AnkleGeometry.from_description(description, side)
        self.kinematics = AnkleKinematics(self.geometry)
        self.index = [self.geometry.index_sagittal, self.geometry.index_henke]
        self.kp = np.asarray(kp, dtype=float)[self.index]
        self.kd = np.asarray(kd, dtype=float)[self.index]
        self.pelvis_loop, self.cop_filter = pelvis_loop, cop_filter
        self.pelvis_kp_scale, self.pelvis_kd_scale = pelvis_kp_scale, pelvis_kd_scale
        self.cop = CopFilter.from_description(description, side, cop_alpha)

    def torques(
        self,
        reading: SensorReading,
        joint_pd: Callable[[], np.ndarray],
        shank_rotation: Callable[[], np.ndarray],
        pelvis_state: Callable[[], tuple[np.ndarray, np.ndarray]],
        setpoint_rpy: np.ndarray,
        setpoint_rate: np.ndarray,
        feedforward: np.ndarray | None = None,
    ) -> tuple[np.ndarray, CopFilterResult | None]:
        """(sagittal, Henke) torques [N·m] and the COP filter's result (None when it is off).

        joint_pd(): the caller's joint-level torques, used without the pelvis loop;
        shank_rotation(): shank-to-world rotation; pelvis_state(): pelvis (roll, pitch, yaw)
        [rad] and angular velocity in the world [rad/s] (callables: computed only when needed,
        and memoised by the caller); setpoint_rpy [rad], setpoint_rate [rad/s]: the pelvis
        loop's setpoint in the pelvis heading frame.
        """
        q = reading.joint_positions[self.index]
        if self.pelvis_loop:
            rpy, omega_world = pelvis_state()
            axis_sagittal, axis_henke = self.kinematics.axes_in_world(shank_rotation(), q[0])
            correction, correction_rate = pelvis_loop_correction(
                rpy, omega_world, setpoint_rpy, setpoint_rate, axis_sagittal, axis_henke
            )
            torques = (
                self.pelvis_kp_scale * self.kp * correction + self.pelvis_kd_scale * self.kd * correction_rate
            )
        else:
            torques = joint_pd()
        if feedforward is not None:
            torques = torques + feedforward
        if not self.cop_filter:
            return torques, None
        force = reading.load_cells[self.side].sum(axis=0)
        result = self.cop.filter(float(torques[0]), float(torques[1]), force, float(q[1]))
        return np.array([result.torque_sagittal, result.torque_henke]), result
