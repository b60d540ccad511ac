"""Import and export of FROST gaits in the AMBER lab's Bezier YAML layout and conventions.

A FROST gait file describes one right-stance step of a symmetric gait (the left step is its
left/right relabeling, see :func:`exostab.gait.hybrid.relabel_coordinates`):

.. code-block:: text

    coeff_jt: [96 numbers]    # 12 × 8 joint Bezier coefficients [rad], flat in Fortran
                              # (column-major) order: rows = joints in model order (left leg
                              # first), columns = Bezier order k = 0..7
    coeff_b: [48 numbers]     # 6 × 8 base Bezier coefficients, same order; rows base x, y, z
                              # [m], roll, pitch, yaw [rad] (lab conventions, see below)
    step_dur: 0.6             # step duration [s]
    ffPos: [7 numbers]        # floating base at τ = 0: position [m] (world), quaternion (w, x, y, z)
    ffVel: [6 numbers]        # floating base velocity at τ = 0 (see below)
    startingPos: [12 numbers] # joint positions at τ = 0 [rad]
    startingVel: [12 numbers] # joint velocities at τ = 0 [rad/s]

Any Bezier degree is accepted as long as ``coeff_jt`` holds ``12·k`` numbers and ``coeff_b``
``6·k`` numbers with the same ``k = degree + 1``. Other keys in the file are ignored.

The lab's conventions and exostab's differ in two ways; the import and the export convert
(table in ``docs/gait.md``, section FROST):

- **Base angles.** ``coeff_b``'s angle rows are intrinsic X-Y-Z Euler angles,
  ``R = Rx(roll) Ry(pitch) Rz(yaw)`` (:func:`rotation_from_frost_angles`); that reading
  reproduces the quaternion in ``ffPos``. exostab's base rows are ``rpy`` with
  ``R = Rz(yaw) Ry(pitch) Rx(roll)``. A Bezier curve in one convention is not a Bezier curve in
  the other, so the angle rows are refitted at the same degree (:func:`frost_base_to_exostab`,
  :func:`exostab_base_to_frost`): sampled at :data:`FIT_SAMPLES` phases, converted through the
  rotation matrix, unwrapped, and fitted by least squares with the values and rates at τ = 0
  and τ = 1 exact. The fit error (:class:`BaseFit`) is second order in the angles (products of
  two degree-M curves are of degree 2M), so at the file's degree it stays far above 10⁻⁶ rad:
  on the shipped default gait (pelvis roll up to 0.3 rad) it is 3.4·10⁻⁴ rad (0.019°) and
  6·10⁻³ rad/s, against the 1.3° that reading one convention as the other costs and the
  4·10⁻⁴ rad by which the gait's own base rows (a fit) miss its base. The degree is kept (the
  layout's 12 × 8 is degree 7; the joint rows are exact); the import records the residuals in
  the gait's ``provenance``. The export is defined as the exact inverse of the import (the
  FROST curve whose import is the exostab curve), so export → import → export and import →
  export → import reproduce every coefficient to round-off.
- **Base height.** The lab's foot frame is the centre of the sole box and its scene's floor top
  is at ``z =`` :data:`LAB_FLOOR_TOP_Z`; exostab's sole frame is the centre of the box's bottom
  face and its floor is ``z = 0``. The base z rows and ``ffPos`` z differ by
  :func:`base_height_offset`.

``ffPos``'s quaternion needs no conversion (it is convention-free); exostab stores its rpy.
Assumption: ``ffVel`` follows the MuJoCo free-joint convention, linear velocity of the base
origin in the world frame [m/s], then angular velocity in the base frame [rad/s], because the
AMBER lab simulates these gaits in MuJoCo. The layout itself does not say so. The angular
velocity is converted to exostab's rpy rates on import and back on export.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import yaml

from exostab.atomic_io import write_text_atomic
from exostab.errors import ConfigError
from exostab.gait.bezier import bernstein_matrix, bezier, bezier_derivative_coefficients
from exostab.gait.dynamics import qpos_from_coordinates, qvel_from_coordinates
from exostab.gait.gait_file import BASE_ROWS, MAX_STEP_DURATION, Gait, GaitDomain, parse_gait
from exostab.model.description import BUILTIN_MODELS, ExoDescription, load_description
from exostab.model.mjcf import build_mujoco_model
from exostab.model.rotations import (
    body_rate_matrix,
    rotation_from_rpy,
    rpy_from_quat_wxyz,
    rpy_from_rotation,
)
from exostab.user_files import parse_yaml, read_text

FORMAT_NAME = "FROST Bezier YAML (AMBER lab)"
KEYS = ("coeff_jt", "coeff_b", "step_dur", "ffPos", "ffVel", "startingPos", "startingVel")
MAX_DEGREE = 20
"""Highest Bezier degree accepted; the same bound as the exostab gait file's."""

STANCE_SIDE = "right"
"""The stance foot of the step a FROST file describes."""

LAB_FLOOR_TOP_Z = -0.005
"""Height of the floor's top face in the lab's scene [m]: the reference ``loadedExo_box.xml``
builds the floor from boxes of half height 0.05 m centred at z = −0.055 m."""

FIT_SAMPLES = 201
"""Phases (uniform in τ ∈ [0, 1], ends included) at which the angle rows are converted and
refitted. Far more than the ≤ 21 coefficients of a row; the residuals of the fit are evaluated
at the same phases."""

_ANGLES = slice(3, 6)
"""The angle rows (roll, pitch, yaw) of a base coefficient matrix (rows :data:`BASE_ROWS`)."""

_Z = BASE_ROWS.index("z")

_MIN_COS_PITCH = 1e-9
"""Below this |cos(pitch)| angle rates of a body angular velocity are undefined (gimbal lock),
so the conversion refuses the file instead of returning huge rates."""

_INVERSE_TOLERANCE = 1e-13
"""Largest coefficient error [rad] of the export's inverse solve (on the default gait two
iterations get below it, to 2·10⁻¹⁵)."""

_INVERSE_ITERATIONS = 20


# --------------------------------------------------------------------------- orientation


def rotation_from_frost_angles(angles: np.ndarray) -> np.ndarray:
    """``R = Rx(roll) Ry(pitch) Rz(yaw)`` (base to world) of FROST's intrinsic X-Y-Z angles
    ``(roll, pitch, yaw)`` in [rad]."""
    # Rx(a) Ry(b) Rz(c) = (Rz(−c) Ry(−b) Rx(−a))ᵀ: exostab's Z-Y-X map of the negated angles.
    return rotation_from_rpy(-np.asarray(angles, dtype=float)).T


def frost_angles_from_rotation(rotation: np.ndarray) -> np.ndarray:
    """FROST's intrinsic X-Y-Z angles (roll, pitch, yaw) in [rad] of a rotation (base to
    world); pitch in [−π/2, π/2], roll and yaw in [−π, π)."""
    return -rpy_from_rotation(np.asarray(rotation, dtype=float).T)


def frost_angle_rate_matrix(angles: np.ndarray) -> np.ndarray:
    """E with ``ω_base = E(angles) · d(angles)/dt`` for FROST's X-Y-Z angles (angular velocity
    in the base frame, [rad/s]); singular at pitch = ±π/2."""
    pitch, yaw = float(angles[1]), float(angles[2])
    cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    # ω_base = Rz(yaw)ᵀ Ry(pitch)ᵀ e_x · roll' + Rz(yaw)ᵀ e_y · pitch' + e_z · yaw'.
    return np.array([[cp * cy, sy, 0.0], [-cp * sy, cy, 0.0], [sp, 0.0, 1.0]])


@dataclass(frozen=True)
class EulerConvention:
    """One way of writing a base rotation as three angles (roll, pitch, yaw) in [rad]."""

    name: str
    rotation: Callable[[np.ndarray], np.ndarray]
    """angles → rotation matrix (base to world)"""
    angles: Callable[[np.ndarray], np.ndarray]
    """rotation matrix → angles (principal branch)"""
    rate_matrix: Callable[[np.ndarray], np.ndarray]
    """angles → E with ω_base = E · d(angles)/dt"""


EXOSTAB_RPY = EulerConvention(
    "exostab rpy, R = Rz Ry Rx", rotation_from_rpy, rpy_from_rotation, body_rate_matrix
)
FROST_XYZ = EulerConvention(
    "FROST intrinsic XYZ, R = Rx Ry Rz",
    rotation_from_frost_angles,
    frost_angles_from_rotation,
    frost_angle_rate_matrix,
)


def _angle_rates(
    convention: EulerConvention, angles: np.ndarray, omega_base: np.ndarray, where: str
) -> np.ndarray:
    pitch = float(angles[1])
    if abs(np.cos(pitch)) < _MIN_COS_PITCH:
        raise ConfigError(
            f"{where}: base pitch {pitch:.6f} rad is at gimbal lock (±π/2) in {convention.name}, "
            "angle rates undefined"
        )
    return np.linalg.solve(convention.rate_matrix(angles), omega_base)


def rpy_rates_from_body_rates(rpy: np.ndarray, omega_base: np.ndarray) -> np.ndarray:
    """d(rpy)/dt in [rad/s] from the angular velocity in the base frame [rad/s], solving
    ``ω_base = E(rpy) · d(rpy)/dt`` (E as in :func:`~exostab.gait.dynamics.qvel_from_coordinates`).

    Raises :class:`ConfigError` at gimbal lock (pitch = ±π/2), where E is singular.
    """
    return _angle_rates(
        EXOSTAB_RPY, np.asarray(rpy, dtype=float), np.asarray(omega_base, dtype=float), "ffPos"
    )


def convert_angles(
    angles: np.ndarray, rates: np.ndarray, source: EulerConvention, target: EulerConvention, where: str
) -> tuple[np.ndarray, np.ndarray]:
    """A continuous curve of base angles (N, 3) [rad] and their rates (N, 3) (any time unit)
    written in ``source``'s convention, rewritten in ``target``'s: the same rotations and the
    same angular velocities. The target angles are unwrapped along the curve, on the 2π branch
    nearest the source's first sample."""
    angles, rates = np.atleast_2d(angles), np.atleast_2d(rates)
    converted = np.array([target.angles(source.rotation(a)) for a in angles])
    converted = np.unwrap(converted, axis=0)
    converted += 2 * np.pi * np.round((angles[0] - converted[0]) / (2 * np.pi))
    converted_rates = np.array(
        [
            _angle_rates(target, c, source.rate_matrix(a) @ r, where)
            for a, r, c in zip(angles, rates, converted, strict=True)
        ]
    )
    return converted, converted_rates


# --------------------------------------------------------------------------- Bezier refit


@dataclass(frozen=True)
class BaseFit:
    """Base Bezier rows converted between conventions.

    coefficients: (6, degree + 1), rows :data:`BASE_ROWS` in the target convention.
    angle_residual: max |fitted − exact| angle [rad] over the :data:`FIT_SAMPLES` phases, the
    exact one being the source curve converted sample by sample. rate_residual: the same for
    d(angle)/dτ [rad per unit phase; divide by the step duration for rad/s]. Both are zero at
    τ = 0 and 1, where the fit matches values and rates exactly.
    """

    coefficients: np.ndarray
    angle_residual: float
    rate_residual: float


_PHASES = np.linspace(0.0, 1.0, FIT_SAMPLES)


def _samples(coefficients: np.ndarray, tau: np.ndarray = _PHASES) -> tuple[np.ndarray, np.ndarray]:
    """Values (N, rows) and d/dτ (N, rows) of Bezier ``coefficients`` (rows, degree + 1)."""
    degree = coefficients.shape[1] - 1
    values = bernstein_matrix(degree, tau) @ coefficients.T
    rates = bernstein_matrix(degree - 1, tau) @ bezier_derivative_coefficients(coefficients).T
    return values, rates


def _fit_angles(values: np.ndarray, end_values: np.ndarray, end_rates: np.ndarray, degree: int) -> np.ndarray:
    """Least-squares Bezier coefficients (3, degree + 1) of ``values`` (N, 3) at :data:`_PHASES`
    whose values ``end_values`` (2, 3) and d/dτ ``end_rates`` (2, 3) at τ = 0 and 1 are exact.

    A Bezier curve's end values are its first and last coefficients and its end slopes
    ``degree · (a₁ − a₀)`` and ``degree · (a_M − a_{M−1})``, so these four coefficients are
    fixed (only the end values below degree 3) and the others are fitted.
    """
    coefficients = np.zeros((3, degree + 1))
    coefficients[:, 0], coefficients[:, -1] = end_values
    fixed = [0, degree]
    if degree >= 3:
        coefficients[:, 1] = end_values[0] + end_rates[0] / degree
        coefficients[:, -2] = end_values[1] - end_rates[1] / degree
        fixed = [0, 1, degree - 1, degree]
    free = [k for k in range(degree + 1) if k not in fixed]
    if free:
        basis = bernstein_matrix(degree, _PHASES)
        target = values - basis[:, fixed] @ coefficients[:, fixed].T
        coefficients[:, free] = np.linalg.lstsq(basis[:, free], target, rcond=None)[0].T
    return coefficients


def _refit_angles(
    angle_coefficients: np.ndarray, source: EulerConvention, target: EulerConvention, where: str
) -> tuple[np.ndarray, float, float]:
    """The angle rows (3, degree + 1) in ``source``'s convention refitted in ``target``'s, with
    the angle and rate residuals (see :class:`BaseFit`)."""
    degree = angle_coefficients.shape[1] - 1
    values, rates = _samples(angle_coefficients)
    exact, exact_rates = convert_angles(values, rates, source, target, where)
    fitted = _fit_angles(exact, exact[[0, -1]], exact_rates[[0, -1]], degree)
    fitted_values, fitted_rates = _samples(fitted)
    return (
        fitted,
        float(np.max(np.abs(fitted_values - exact))),
        float(np.max(np.abs(fitted_rates - exact_rates))),
    )


def _check_base(base_coefficients: np.ndarray, where: str) -> np.ndarray:
    base = np.asarray(base_coefficients, dtype=float)
    if base.ndim != 2 or base.shape[0] != len(BASE_ROWS) or not 2 <= base.shape[1] <= MAX_DEGREE + 1:
        raise ConfigError(f"{where}: expected base coefficients ({len(BASE_ROWS)}, k), got {base.shape}")
    if not np.all(np.isfinite(base)):
        raise ConfigError(f"{where}: expected finite base coefficients")
    return base


def frost_base_to_exostab(base_coefficients: np.ndarray, description: ExoDescription) -> BaseFit:
    """FROST ``coeff_b`` rows (6, k) → exostab base rows: the angle rows refitted from X-Y-Z
    to Z-Y-X angles, z raised by :func:`base_height_offset`, x and y unchanged."""
    base = _check_base(base_coefficients, "coeff_b")
    angles, angle_residual, rate_residual = _refit_angles(base[_ANGLES], FROST_XYZ, EXOSTAB_RPY, "coeff_b")
    converted = base.copy()
    converted[_ANGLES] = angles
    # Bernstein polynomials sum to one: adding a constant to every coefficient adds it to the curve.
    converted[_Z] += base_height_offset(description)
    return BaseFit(converted, angle_residual, rate_residual)


def exostab_base_to_frost(base_coefficients: np.ndarray, description: ExoDescription) -> BaseFit:
    """exostab base rows (6, k) → FROST ``coeff_b`` rows, the inverse of
    :func:`frost_base_to_exostab`: the angle rows are the X-Y-Z curve whose import gives back
    ``base_coefficients``' Z-Y-X rows (to :data:`_INVERSE_TOLERANCE`), found by Newton's method
    started from the direct refit; z is lowered by :func:`base_height_offset`. The residuals
    are those of the result against the exact conversion of the exostab curve."""
    base = _check_base(base_coefficients, "domains[0].base")
    goal = base[_ANGLES]
    shape = goal.shape
    start = _refit_angles(goal, EXOSTAB_RPY, FROST_XYZ, "domains[0].base")[0]

    def error(frost_angles: np.ndarray) -> np.ndarray:
        imported = _refit_angles(frost_angles.reshape(shape), FROST_XYZ, EXOSTAB_RPY, "domains[0].base")[0]
        return (imported - goal).ravel()

    # The import is the identity plus terms of the order of the angles, so the Jacobian at the
    # start (central differences) serves every iteration (chord method).
    unknowns, step = start.ravel(), 1e-6
    jacobian = np.column_stack(
        [
            (error(unknowns + step * e) - error(unknowns - step * e)) / (2 * step)
            for e in np.eye(unknowns.size)
        ]
    )
    residual = error(unknowns)
    for _ in range(_INVERSE_ITERATIONS):
        if np.max(np.abs(residual)) <= _INVERSE_TOLERANCE:
            break
        unknowns = unknowns - np.linalg.solve(jacobian, residual)
        residual = error(unknowns)
    else:
        raise ConfigError(
            f"domains[0].base: the FROST angle rows did not converge (import misses by "
            f"{np.max(np.abs(residual)):.1e} rad); are the base angles near gimbal lock?"
        )
    angles = unknowns.reshape(shape)
    values, rates = _samples(goal)
    exact, exact_rates = convert_angles(values, rates, EXOSTAB_RPY, FROST_XYZ, "domains[0].base")
    fitted_values, fitted_rates = _samples(angles)
    converted = base.copy()
    converted[_ANGLES] = angles
    converted[_Z] -= base_height_offset(description)
    return BaseFit(
        converted,
        float(np.max(np.abs(fitted_values - exact))),
        float(np.max(np.abs(fitted_rates - exact_rates))),
    )


# --------------------------------------------------------------------------- heights


def sole_half_thickness(description: ExoDescription, side: str = STANCE_SIDE) -> float:
    """Height [m] of the sole box's centre above its bottom face, along the foot's z (the
    box's half extent along it), for the foot on ``side``."""
    return float(description.foot(side).sole_half_extent_in_foot[2])


def lab_sole_centre_height(description: ExoDescription, side: str = STANCE_SIDE) -> float:
    """World z [m] of the lab's foot frame (the sole box's centre) for a flat foot resting on
    the lab's floor: ``LAB_FLOOR_TOP_Z`` + half thickness (−4.6·10⁻⁵ m for ATALANTE)."""
    return LAB_FLOOR_TOP_Z + sole_half_thickness(description, side)


def base_height_offset(description: ExoDescription) -> float:
    """``z_exostab − z_FROST`` [m] of the base (and of every body) for the same posture.

    A flat stance foot rests on the floor in both worlds: exostab's sole frame (the bottom face)
    is at z = 0, so the box centre is one half thickness above it; the lab's box centre is at
    :func:`lab_sole_centre_height`. The offset is the difference of the two centre heights. The
    half thickness cancels: it is −``LAB_FLOOR_TOP_Z`` = 5 mm, the shift between the floors.
    """
    exostab_sole_centre_height = 0.0 + sole_half_thickness(description, STANCE_SIDE)
    return exostab_sole_centre_height - lab_sole_centre_height(description, STANCE_SIDE)


# --------------------------------------------------------------------------- validation


def _number(value: Any, where: str) -> float:
    # bool is an int subclass in Python; YAML "yes"/"true" must not pass as 1.0.
    if not isinstance(value, bool) and isinstance(value, int | float):
        try:
            number = float(value)
        except OverflowError:  # an integer beyond the float range
            number = float("inf")
        if np.isfinite(number):
            return number
    raise ConfigError(f"{where}: expected a finite number, got {str(value)[:60]!r}")


def _numbers(document: dict[str, Any], key: str, expected: str, size: int | None = None) -> np.ndarray:
    """The list ``document[key]`` as floats; ``expected`` describes the length in messages."""
    value = document[key]
    if not isinstance(value, list):
        raise ConfigError(f"{key}: expected a list of {expected} numbers, got {type(value).__name__}")
    if size is not None and len(value) != size:
        raise ConfigError(f"{key}: expected {expected} numbers, got {len(value)}")
    return np.array([_number(item, f"{key}[{index}]") for index, item in enumerate(value)])


def _coefficients(document: dict[str, Any], key: str, rows: int, width: int | None) -> np.ndarray:
    """``document[key]`` reshaped to ``(rows, width)`` in Fortran order; ``width`` None: any
    degree in 1..MAX_DEGREE."""
    if width is None:
        flat = _numbers(document, key, f"{rows}·k (k = degree + 1)")
        if len(flat) % rows or not 2 <= len(flat) // rows <= MAX_DEGREE + 1:
            raise ConfigError(
                f"{key}: expected {rows}·k numbers (k = degree + 1, degree 1..{MAX_DEGREE}), got {len(flat)}"
            )
        width = len(flat) // rows
    else:
        flat = _numbers(document, key, f"{rows}·{width} = {rows * width}")
        if len(flat) != rows * width:
            raise ConfigError(
                f"{key}: expected {rows}·{width} = {rows * width} numbers (the degree of coeff_jt), "
                f"got {len(flat)}"
            )
    return np.reshape(flat, (rows, width), order="F")


def _parse_document(text: str, source: str) -> dict[str, Any]:
    # safe_load only (parse_yaml): a gait file must never be able to construct Python objects.
    document = parse_yaml(text, source)
    if not isinstance(document, dict):
        raise ConfigError(
            f"{source}: expected a YAML mapping with keys {', '.join(KEYS)}, got {type(document).__name__}"
        )
    for key in KEYS:
        if key not in document:
            raise ConfigError(f"{key}: missing (required in a FROST gait file)")
    return document


# --------------------------------------------------------------------------- kinematics


def estimate_step(
    description: ExoDescription, joint_coefficients: np.ndarray, base_coefficients: np.ndarray
) -> tuple[float, float]:
    """(step_length, step_width) in [m]: world x and y offset from the ``right_sole`` to the
    ``left_sole`` site with the Bezier outputs at τ = 1 (end of the right-stance step, when
    the left foot lands); ``base_coefficients`` in exostab's convention."""
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    x_end = np.concatenate([bezier(base_coefficients, 1.0), bezier(joint_coefficients, 1.0)])
    data.qpos[:] = qpos_from_coordinates(x_end)
    mujoco.mj_kinematics(model, data)
    offset = data.site("left_sole").xpos - data.site("right_sole").xpos
    return float(offset[0]), float(offset[1])


# --------------------------------------------------------------------------- import


def parse_frost_yaml(text: str, description: ExoDescription, source: str = "<frost yaml>") -> Gait:
    """Validate FROST YAML text (see the module docstring) and build a one-domain symmetric
    :class:`Gait` for ``description`` in exostab's conventions; raises :class:`ConfigError`
    naming the bad key. The gait's ``provenance`` records the angle refit's residuals
    (``base_angle_fit_residual`` [rad], ``base_angle_rate_fit_residual`` [rad/s])."""
    document = _parse_document(text, source)
    n_joints = len(description.joint_names)
    joint_coefficients = _coefficients(document, "coeff_jt", n_joints, None)
    frost_base = _coefficients(document, "coeff_b", len(BASE_ROWS), joint_coefficients.shape[1])
    step_duration = _number(document["step_dur"], "step_dur")
    if not 0 < step_duration <= MAX_STEP_DURATION:
        raise ConfigError(
            f"step_dur: expected a positive duration of at most {MAX_STEP_DURATION:g} s, "
            f"got {step_duration!r}"
        )
    base_pose = _numbers(document, "ffPos", "7 (position x, y, z, quaternion w, x, y, z)", 7)
    base_velocity = _numbers(document, "ffVel", "6 (linear world, angular base frame)", 6)
    joint_positions = _numbers(document, "startingPos", f"{n_joints}", n_joints)
    joint_velocities = _numbers(document, "startingVel", f"{n_joints}", n_joints)

    norm = float(np.linalg.norm(base_pose[3:]))
    # A slightly denormalised quaternion is round-off from the exporter; a far-off norm means
    # the numbers are not a quaternion (e.g. Euler angles or x, y, z, w with a missing entry).
    if abs(norm - 1.0) > 1e-3:
        raise ConfigError(
            f"ffPos: expected a unit quaternion (w, x, y, z) in ffPos[3:7], got norm {norm:.6g}"
        )
    fit = frost_base_to_exostab(frost_base, description)
    base_coefficients = fit.coefficients
    rpy = rpy_from_quat_wxyz(base_pose[3:])
    # The quaternion fixes rpy up to 2π: take the branch of the base rows at τ = 0.
    rpy += 2 * np.pi * np.round((base_coefficients[_ANGLES, 0] - rpy) / (2 * np.pi))
    rpy_rates = rpy_rates_from_body_rates(rpy, base_velocity[3:])
    position = base_pose[:3] + np.array([0.0, 0.0, base_height_offset(description)])

    step_length, step_width = estimate_step(description, joint_coefficients, base_coefficients)
    if step_width <= 0:
        raise ConfigError(
            f"coeff_jt: at τ = 1 the left sole is {step_width:.4f} m left of the right sole, "
            "expected > 0 (legs crossed or wrong joint order?)"
        )
    gait = Gait(
        model_name=description.name,
        model_hash=description.content_hash(),
        joint_names=tuple(description.joint_names),
        hybrid_form="symmetric_one_domain",
        domains=(
            GaitDomain(
                name=f"{STANCE_SIDE}_stance",
                stance=STANCE_SIDE,
                step_duration=step_duration,
                joint_coefficients=joint_coefficients,
                base_coefficients=base_coefficients,
            ),
        ),
        initial_x=np.concatenate([position, rpy, joint_positions]),
        initial_xd=np.concatenate([base_velocity[:3], rpy_rates, joint_velocities]),
        step_length=step_length,
        step_width=step_width,
        provenance={
            "imported_from": source,
            "format": FORMAT_NAME,
            "base_angle_fit_residual": fit.angle_residual,
            "base_angle_rate_fit_residual": fit.rate_residual / step_duration,
            # As every gait file: the model's hash; no exostab settings made it (FROST did).
            "model_hash": description.content_hash(),
            "config_hash": None,
        },
    )
    try:
        # The gait-file checks (bounds of every coefficient and state): one definition of valid.
        return parse_gait(gait.to_json_dict(), description.joint_names, "gait")
    except ConfigError as error:
        raise ConfigError(f"{source}: the imported gait is out of bounds: {error}") from None


def load_frost_yaml(path: str | Path, description: ExoDescription) -> Gait:
    """Read a FROST Bezier YAML gait (right stance, see the module docstring) for
    ``description``; step length and width [m] are estimated from the kinematics at τ = 1."""
    return parse_frost_yaml(read_text(path, "FROST gait"), description, str(path))


# --------------------------------------------------------------------------- export


def _flat(values: np.ndarray) -> list[float]:
    return [float(v) for v in np.ravel(values, order="F")]


def _description_of(gait: Gait, description: ExoDescription | None) -> ExoDescription:
    """``description``, or else the built-in model the gait names, or else the default model
    (every ATALANTE model has the same feet, which is all the export uses)."""
    if description is not None:
        return description
    return load_description(gait.model_name if gait.model_name in BUILTIN_MODELS else BUILTIN_MODELS[0])


def _export(gait: Gait, description: ExoDescription | None) -> tuple[dict[str, Any], BaseFit]:
    if gait.hybrid_form != "symmetric_one_domain":
        # The layout holds one right-stance step that readers mirror for the left step; a
        # two-domain gait would lose its left domain silently.
        raise ConfigError(
            f"hybrid.form: FROST export expects a symmetric_one_domain gait, got {gait.hybrid_form!r}"
        )
    if not gait.domains or gait.domains[0].stance != STANCE_SIDE:
        stance = gait.domains[0].stance if gait.domains else "none"
        raise ConfigError(
            f"domains[0].stance: FROST export expects a right-stance first domain, got {stance!r}"
        )
    domain = gait.domains[0]
    n_joints = len(gait.joint_names)
    width = domain.joint_coefficients.shape[1]
    if domain.joint_coefficients.shape != (n_joints, width) or domain.base_coefficients.shape != (6, width):
        raise ConfigError(
            f"domains[0]: expected coefficients ({n_joints}, k) and (6, k), got "
            f"{domain.joint_coefficients.shape} and {domain.base_coefficients.shape}"
        )
    x, xd = np.asarray(gait.initial_x, dtype=float), np.asarray(gait.initial_xd, dtype=float)
    if x.shape != (6 + n_joints,) or xd.shape != (6 + n_joints,):
        raise ConfigError(
            f"initial_state: expected x and xd of {6 + n_joints} numbers, got {x.shape} and {xd.shape}"
        )
    description = _description_of(gait, description)
    fit = exostab_base_to_frost(domain.base_coefficients, description)
    qpos, qvel = qpos_from_coordinates(x), qvel_from_coordinates(x, xd)
    qpos[2] -= base_height_offset(description)
    document = {
        "coeff_jt": _flat(domain.joint_coefficients),
        "coeff_b": _flat(fit.coefficients),
        "step_dur": float(domain.step_duration),
        "ffPos": [float(v) for v in qpos[:7]],
        "ffVel": [float(v) for v in qvel[:6]],
        "startingPos": [float(v) for v in x[6:]],
        "startingVel": [float(v) for v in xd[6:]],
    }
    for key, value in document.items():
        for index, number in enumerate(np.atleast_1d(value)):
            if not np.isfinite(number):
                raise ConfigError(f"{key}[{index}]: expected a finite number, got {number!r}")
    return document, fit


def frost_document(gait: Gait, description: ExoDescription | None = None) -> dict[str, Any]:
    """The FROST YAML mapping of ``gait``'s first (right-stance) domain and initial state, in
    the lab's conventions (module docstring). ``description``: the model whose sole gives the
    height convention; default: the built-in model the gait names, else ``atalante_loaded``
    (every ATALANTE model has the same feet)."""
    return _export(gait, description)[0]


def frost_yaml_string(gait: Gait, description: ExoDescription | None = None) -> str:
    """FROST Bezier YAML text of a symmetric one-domain ``gait`` (its right-stance step)."""
    document, fit = _export(gait, description)
    domain = gait.domains[0]
    degree = domain.degree
    header = (
        f"# FROST Bezier gait exported by exostab: model {gait.model_name} "
        f"({gait.model_hash[:12]}), right stance\n"
        f"# coeff_jt: {len(gait.joint_names)} x {degree + 1}, coeff_b: 6 x {degree + 1} "
        "(x, y, z, roll, pitch, yaw), flat in Fortran order\n"
        "# coeff_b angles: intrinsic XYZ, R = Rx(roll) Ry(pitch) Rz(yaw); refitted from exostab's "
        f"Z-Y-X rows, max error {fit.angle_residual:.1e} rad, "
        f"{fit.rate_residual / domain.step_duration:.1e} rad/s\n"
        f"# z: the lab's foot frame (sole box centre) on a floor whose top is at z = {LAB_FLOOR_TOP_Z}\n"
        "# ffPos: position (world) + quaternion w, x, y, z; ffVel: linear (world) + angular (base frame)\n"
    )
    # Python's float repr, used by the dumper, round-trips exactly.
    return header + yaml.safe_dump(document, sort_keys=False, default_flow_style=None, width=100)


def save_frost_yaml(gait: Gait, path: str | Path, description: ExoDescription | None = None) -> Path:
    """Write ``gait`` as FROST Bezier YAML to ``path`` atomically; on a validation error
    nothing is written."""
    return write_text_atomic(path, frost_yaml_string(gait, description))
