"""Import and export of FROST gaits in the AMBER lab's Bezier YAML layout.

A FROST gait file describes one right-stance step of a symmetric gait (the left step is its
left/right relabeling, see :func:`exostab.gait.hybrid.relabel_coordinates`):

.. code-block:: text

    coeff_jt: [96 numbers]    # 12 × 8 joint Bezier coefficients [rad], flat in Fortran
                              # (column-major) order: rows = joints in model order (left leg
                              # first), columns = Bezier order k = 0..7
    coeff_b: [48 numbers]     # 6 × 8 base Bezier coefficients, same order; rows base x, y, z
                              # [m], roll, pitch, yaw [rad]
    step_dur: 0.6             # step duration [s]
    ffPos: [7 numbers]        # floating base at τ = 0: position [m] (world), quaternion (w, x, y, z)
    ffVel: [6 numbers]        # floating base velocity at τ = 0 (see below)
    startingPos: [12 numbers] # joint positions at τ = 0 [rad]
    startingVel: [12 numbers] # joint velocities at τ = 0 [rad/s]

Any Bezier degree is accepted as long as ``coeff_jt`` holds ``12·k`` numbers and ``coeff_b``
``6·k`` numbers with the same ``k = degree + 1``. Other keys in the file are ignored.

Assumption: ``ffVel`` follows the MuJoCo free-joint convention, linear velocity of the base
origin in the world frame [m/s], then angular velocity in the base frame [rad/s], because the
AMBER lab simulates these gaits in MuJoCo. The layout itself does not say so.

In exostab the base orientation is ``rpy`` with ``R = Rz(yaw) Ry(pitch) Rx(roll)``; the
quaternion and the body angular velocity are converted on import and back on export.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import yaml

from exostab.atomic_io import write_text_atomic
from exostab.errors import ConfigError
from exostab.gait.bezier import bezier
from exostab.gait.dynamics import qpos_from_coordinates, qvel_from_coordinates
from exostab.gait.gait_file import BASE_ROWS, Gait, GaitDomain
from exostab.model.description import ExoDescription
from exostab.model.mjcf import build_mujoco_model
from exostab.model.rotations import body_rate_matrix, rpy_from_quat_wxyz

FORMAT_NAME = "FROST Bezier YAML (AMBER lab)"
KEYS = ("coeff_jt", "coeff_b", "step_dur", "ffPos", "ffVel", "startingPos", "startingVel")
MAX_DEGREE = 20
"""Highest Bezier degree accepted; the same bound as the exostab gait file's."""

_MIN_COS_PITCH = 1e-9
"""Below this |cos(pitch)| the roll/pitch/yaw rates of a body angular velocity are undefined
(gimbal lock), so the import refuses the file instead of returning huge rates."""


# --------------------------------------------------------------------------- orientation


def rpy_rates_from_body_rates(rpy: np.ndarray, omega_base: np.ndarray) -> np.ndarray:
    """d(rpy)/dt in [rad/s] from the angular velocity in the base frame [rad/s], solving
    ``ω_base = E(rpy) · d(rpy)/dt`` (E as in :func:`~exostab.gait.dynamics.qvel_from_coordinates`).

    Raises :class:`ConfigError` at gimbal lock (pitch = ±π/2), where E is singular.
    """
    pitch = float(rpy[1])
    if abs(np.cos(pitch)) < _MIN_COS_PITCH:
        raise ConfigError(f"ffPos: base pitch {pitch:.6f} rad is at gimbal lock (±π/2), rpy rates undefined")
    rate = body_rate_matrix(rpy)
    return np.linalg.solve(rate, np.asarray(omega_base, dtype=float))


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
    try:
        # safe_load only: a gait file must never be able to construct Python objects.
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        mark = getattr(error, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise ConfigError(f"{source}: not a valid FROST YAML file ({problem}{where})") from None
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
    the left foot lands)."""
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
    :class:`Gait` for ``description``; raises :class:`ConfigError` naming the bad key."""
    document = _parse_document(text, source)
    n_joints = len(description.joint_names)
    joint_coefficients = _coefficients(document, "coeff_jt", n_joints, None)
    base_coefficients = _coefficients(document, "coeff_b", len(BASE_ROWS), joint_coefficients.shape[1])
    step_duration = _number(document["step_dur"], "step_dur")
    if step_duration <= 0:
        raise ConfigError(f"step_dur: expected a positive duration in s, got {step_duration!r}")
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
    rpy = rpy_from_quat_wxyz(base_pose[3:])
    rpy_rates = rpy_rates_from_body_rates(rpy, base_velocity[3:])

    step_length, step_width = estimate_step(description, joint_coefficients, base_coefficients)
    if step_width <= 0:
        raise ConfigError(
            f"coeff_jt: at τ = 1 the left sole is {step_width:.4f} m left of the right sole, "
            "expected > 0 (legs crossed or wrong joint order?)"
        )
    return Gait(
        model_name=description.name,
        model_hash=description.content_hash(),
        joint_names=tuple(description.joint_names),
        hybrid_form="symmetric_one_domain",
        domains=(
            GaitDomain(
                name="right_stance",
                stance="right",
                step_duration=step_duration,
                joint_coefficients=joint_coefficients,
                base_coefficients=base_coefficients,
            ),
        ),
        initial_x=np.concatenate([base_pose[:3], rpy, joint_positions]),
        initial_xd=np.concatenate([base_velocity[:3], rpy_rates, joint_velocities]),
        step_length=step_length,
        step_width=step_width,
        provenance={"imported_from": source, "format": FORMAT_NAME},
    )


def load_frost_yaml(path: str | Path, description: ExoDescription) -> Gait:
    """Read a FROST Bezier YAML gait (right stance, see the module docstring) for
    ``description``; step length and width [m] are estimated from the kinematics at τ = 1."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"FROST gait: no such file {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(f"{path}: not a UTF-8 text file ({error.reason})") from None
    return parse_frost_yaml(text, description, str(path))


# --------------------------------------------------------------------------- export


def _flat(values: np.ndarray) -> list[float]:
    return [float(v) for v in np.ravel(values, order="F")]


def frost_document(gait: Gait) -> dict[str, Any]:
    """The FROST YAML mapping of ``gait``'s first (right-stance) domain and initial state."""
    if gait.hybrid_form != "symmetric_one_domain":
        # The layout holds one right-stance step that readers mirror for the left step; a
        # two-domain gait would lose its left domain silently.
        raise ConfigError(
            f"hybrid.form: FROST export expects a symmetric_one_domain gait, got {gait.hybrid_form!r}"
        )
    if not gait.domains or gait.domains[0].stance != "right":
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
    qpos, qvel = qpos_from_coordinates(x), qvel_from_coordinates(x, xd)
    document = {
        "coeff_jt": _flat(domain.joint_coefficients),
        "coeff_b": _flat(domain.base_coefficients),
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
    return document


def frost_yaml_string(gait: Gait) -> str:
    """FROST Bezier YAML text of a symmetric one-domain ``gait`` (its right-stance step)."""
    document = frost_document(gait)
    degree = gait.domains[0].degree
    header = (
        f"# FROST Bezier gait exported by exostab: model {gait.model_name} "
        f"({gait.model_hash[:12]}), right stance\n"
        f"# coeff_jt: {len(gait.joint_names)} x {degree + 1}, coeff_b: 6 x {degree + 1} "
        "(x, y, z, roll, pitch, yaw), flat in Fortran order\n"
        "# ffPos: position (world) + quaternion w, x, y, z; ffVel: linear (world) + angular (base frame)\n"
    )
    # Python's float repr, used by the dumper, round-trips exactly.
    return header + yaml.safe_dump(document, sort_keys=False, default_flow_style=None, width=100)


def save_frost_yaml(gait: Gait, path: str | Path) -> Path:
    """Write ``gait`` as FROST Bezier YAML to ``path`` atomically; on a validation error
    nothing is written."""
    return write_text_atomic(path, frost_yaml_string(gait))
