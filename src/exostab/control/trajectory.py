"""The nominal trajectory of a gait as a function of time: desired joints, pelvis orientation
and swing-foot tilt.

A periodic gait stores one step per domain as Bezier polynomials of the phase τ ∈ [0, 1]. For
the symmetric one-domain form, the left-stance step is the right-stance step relabeled (legs
swapped; frontal hip, transverse hip and Henke sign-flipped; pelvis roll and yaw sign-flipped).
Past τ = 1 (late impact) the trajectory holds its final value with zero velocity; with
``reach`` (the ``swing_reach`` component) the swing leg's joints instead go on at their τ = 1
velocities, so a swing foot that has not struck keeps descending towards a floor lower than
planned, while the stance leg and the pelvis targets hold. The reach stops, the whole leg at
once and then held, where its first joint reaches its range (:attr:`GaitTrajectory.reach_time`):
on every gait tried that is the knee straightening, 43–81 ms past τ = 1, and a straight line in
joint space beyond it drove the knee's target past its stop and swung the hip back into its own,
the foot rising instead of descending.

The desired pelvis roll and pitch and the swing foot's tilt come from the joints by stance-leg
forward kinematics with the stance sole flat (:mod:`exostab.control.gait_references`), not from
the gait's base columns, which agree with them only for a consistent gait; the desired yaw is the
base column's (the pelvis loop does not act on it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.control.fixed_order import apply_rows
from exostab.control.gait_references import LegRotations, OrientationReference, orientation_reference
from exostab.control.leg_kinematics import LegKinematics
from exostab.errors import ConfigError
from exostab.gait.bezier import bernstein_to_monomial, bezier_derivative_coefficients
from exostab.gait.gait_file import Gait
from exostab.model.description import ExoDescription
from exostab.model.side import SIDES, Side
from exostab.model.symmetry import BASE_MIRROR_SIGNS, joint_relabeling


@dataclass(frozen=True)
class Setpoint:
    """Desired values at one instant: joints [rad], joint velocities [rad/s], pelvis (roll,
    pitch, yaw) [rad] and their rates [rad/s], and swing_up_in_swing_foot: (x, y) of the world's
    up direction in the swing foot frame [-] (0, 0 for a flat swing foot)."""

    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    pelvis_rpy: np.ndarray
    pelvis_rpy_rate: np.ndarray
    swing_up_in_swing_foot: np.ndarray


class Polynomial:
    """Bezier rows evaluated by precomputed power-basis coefficients (fast at 1 kHz)."""

    def __init__(self, coefficients: np.ndarray) -> None:
        degree = coefficients.shape[1] - 1
        # y(τ) = Σ_j c_j τ^j: Horner-free powers are cheaper than Bernstein terms at 1 kHz.
        self.monomial = coefficients @ bernstein_to_monomial(degree)
        self.degree = degree

    def __call__(self, tau: float) -> np.ndarray:
        # math.pow (libm), not tau ** np.arange(...): on AVX-512 machines numpy's power takes SIMD
        # loops that differ from libm in the last bit, and the compiled kernel calls libm.
        powers = np.array([math.pow(tau, j) for j in range(self.degree + 1)])
        return apply_rows(self.monomial, powers)

    @classmethod
    def stack(cls, *polynomials: Polynomial) -> Polynomial:
        """One polynomial whose rows are those of ``polynomials`` (lower degrees padded with zero
        monomial coefficients, which is exact), evaluated in one product."""
        degree = max(p.degree for p in polynomials)
        stacked = cls.__new__(cls)
        stacked.degree = degree
        stacked.monomial = np.vstack(
            [np.pad(p.monomial, ((0, 0), (0, degree - p.degree))) for p in polynomials]
        )
        return stacked


class GaitTrajectory:
    """Desired joint and pelvis trajectories of ``gait`` for either stance leg."""

    def __init__(self, gait: Gait, description: ExoDescription) -> None:
        if tuple(gait.joint_names) != tuple(description.joint_names):
            raise ConfigError("gait: joint names differ from the model's")
        self.step_duration = {domain.stance: domain.step_duration for domain in gait.domains}
        permutation, signs = joint_relabeling(description)
        self._joints: dict[str, tuple[Polynomial, Polynomial]] = {}
        self._pelvis: dict[str, tuple[Polynomial, Polynomial]] = {}
        self._swing_up: dict[str, Polynomial] = {}
        self.references: dict[str, OrientationReference] = {}
        self._legs = LegRotations(description)
        # Per stance leg, the swing leg's joints (the other leg's pelvis → foot chain).
        self.swing_joints = {
            side: np.array(LegKinematics(description, side.other).joint_indices, dtype=np.int64)
            for side in SIDES
        }
        for domain in gait.domains:
            self._add(domain.stance, domain.joint_coefficients, domain.base_coefficients)
        if gait.hybrid_form == "symmetric_one_domain":
            domain = gait.domains[0]
            other = Side(domain.stance).other
            self.step_duration[other] = domain.step_duration
            self._add(
                other,
                signs[:, None] * domain.joint_coefficients[permutation],
                BASE_MIRROR_SIGNS[:, None] * domain.base_coefficients,
            )
        # The swing reach's duration [s] per stance: until the first swing joint, going on at
        # its τ = 1 velocity, reaches its range (inf when none moves; 0 when one starts outside).
        lower = np.array([joint.range[0] for joint in description.joints])
        upper = np.array([joint.range[1] for joint in description.joints])
        self.reach_time: dict[str, float] = {}
        for stance, duration in self.step_duration.items():
            swing = self.swing_joints[stance]
            joints, joint_rates = self._joints[stance]
            positions, velocities = joints(1.0)[swing], joint_rates(1.0)[swing] * (1.0 / duration)
            bound = np.where(velocities > 0.0, upper[swing], lower[swing])
            moving = velocities != 0.0
            times = (bound[moving] - positions[moving]) / velocities[moving]
            self.reach_time[stance] = float(max(times.min(), 0.0)) if moving.any() else float("inf")

    def _add(self, stance: str, joints: np.ndarray, base: np.ndarray) -> None:
        self._joints[stance] = (Polynomial(joints), Polynomial(bezier_derivative_coefficients(joints)))
        reference = orientation_reference(self._legs, stance, self._joints[stance][0], Polynomial(base[3:5]))
        self.references[stance] = reference
        # (roll, pitch) from the joints' kinematics, yaw from the base row: one 3-row polynomial.
        self._pelvis[stance] = (
            Polynomial.stack(Polynomial(reference.pelvis), Polynomial(base[5:6])),
            Polynomial.stack(
                Polynomial(bezier_derivative_coefficients(reference.pelvis)),
                Polynomial(bezier_derivative_coefficients(base[5:6])),
            ),
        )
        self._swing_up[stance] = Polynomial(reference.swing_up)

    def lean(self, roll: float, pitch: float) -> None:
        """Add a constant (roll, pitch) [rad] to the desired pelvis orientation of both stances
        (a standing calibration's lean, world axes: the same for either stance leg). It goes into
        the polynomials' constant terms, so :meth:`polynomials` carries it too."""
        for pelvis, _ in self._pelvis.values():
            pelvis.monomial[0, 0] += roll
            pelvis.monomial[1, 0] += pitch

    def polynomials(self, stance: str) -> tuple[np.ndarray, ...]:
        """The monomial coefficients :meth:`setpoint` evaluates for ``stance``, for a compiled
        evaluation: joints (n, d + 1), joint rates per unit τ (n, d), pelvis rpy (3, ·), its
        rates per unit τ (3, ·), swing up x/y (2, ·)."""
        joints, joint_rates = self._joints[stance]
        pelvis, pelvis_rates = self._pelvis[stance]
        return (
            joints.monomial,
            joint_rates.monomial,
            pelvis.monomial,
            pelvis_rates.monomial,
            self._swing_up[stance].monomial,
        )

    def setpoint(self, stance: str, tau: float, reach: bool = False) -> Setpoint:
        """Desired values ``tau`` into a step on ``stance``; τ is clamped to [0, 1], except for
        the swing leg's joints with ``reach``: past τ = 1 they extrapolate linearly with their
        τ = 1 velocities (q(1) + q̇(1)·min((τ − 1)·T, t_r), T the step duration, t_r
        :attr:`reach_time`), their velocity targets q̇(1) until t_r and 0 from then on."""
        duration = self.step_duration[stance]
        held = tau >= 1.0
        phase = tau
        tau = min(max(tau, 0.0), 1.0)
        joints, joint_rates = self._joints[stance]
        pelvis, pelvis_rates = self._pelvis[stance]
        scale = 0.0 if held else 1.0 / duration
        joint_positions = joints(tau)
        rates = joint_rates(tau)
        joint_velocities = rates * scale
        if held and reach:
            swing = self.swing_joints[stance]
            velocities = rates[swing] * (1.0 / duration)
            elapsed = (phase - 1.0) * duration
            limit = self.reach_time[stance]
            joint_positions[swing] = joint_positions[swing] + velocities * min(elapsed, limit)
            joint_velocities[swing] = velocities if elapsed < limit else 0.0
        return Setpoint(
            joint_positions=joint_positions,
            joint_velocities=joint_velocities,
            pelvis_rpy=pelvis(tau),
            pelvis_rpy_rate=pelvis_rates(tau) * scale,
            swing_up_in_swing_foot=self._swing_up[stance](tau),
        )
