"""The model description: one source of truth for the simulator and the optimizer.

An :class:`ExoDescription` is a tree of rigid bodies (pelvis with a free joint, then the two
legs), the IMUs, and the two feet (sole box and load cells). The MJCF, the URDF, and through the
URDF the Pinocchio and adam/CasADi models are all generated from it (see :mod:`.mjcf`,
:mod:`.urdf`, :mod:`.backends`), so the optimizer and the simulator cannot drift apart.

Descriptions are read from TOML (see ``data/atalante_loaded.toml`` for the layout). Units are SI
throughout; quaternions are (w, x, y, z). Conventions are documented in ``docs/conventions.md``.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from exostab.config_tables import canonical_hash
from exostab.errors import ConfigError, ModelError
from exostab.user_files import load_toml, parse_toml

BUILTIN_MODELS = ("atalante_loaded", "atalante_empty")
"""Names accepted by :func:`load_description` besides file paths."""

DEFAULT_VELOCITY_LIMIT = 6.0
"""Joint speed limit in [rad/s] used when a description gives none. ATALANTE's limits are not
public; 6 rad/s is above the peak knee speed of slow human walking and is an assumption."""

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def quat_to_matrix(quat_wxyz: Quat | np.ndarray) -> np.ndarray:
    """Rotation matrix of a (w, x, y, z) quaternion; the quaternion is normalised first."""
    # Plain floats: this runs several times per controller tick.
    w, x, y, z = map(float, quat_wxyz)
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class Inertial:
    """Mass properties of one body, in the body frame.

    mass: in [kg]; com: centre of mass in [m]; inertia_diag: principal moments about the COM in
    [kg·m²]; inertia_quat: orientation (w, x, y, z) of the principal axes in the body frame.
    """

    mass: float
    com: Vec3
    inertia_diag: Vec3
    inertia_quat: Quat = (1.0, 0.0, 0.0, 0.0)

    @property
    def inertia_matrix(self) -> np.ndarray:
        """3×3 inertia tensor about the COM, expressed in the body frame, in [kg·m²]."""
        rotation = quat_to_matrix(self.inertia_quat)
        return rotation @ np.diag(self.inertia_diag) @ rotation.T


@dataclass(frozen=True)
class Joint:
    """An actuated revolute joint at the origin of its child body.

    axis: unit rotation axis in the child body frame; range: (lower, upper) in [rad];
    torque_limit: actuator saturation in [N·m]; kp: default PD stiffness in [N·m/rad];
    kd: default PD damping in [N·m·s/rad]; velocity_limit: in [rad/s] (not in the reference
    model: an assumed value, see ``DEFAULT_VELOCITY_LIMIT``).
    """

    name: str
    axis: Vec3
    range: tuple[float, float]
    torque_limit: float
    kp: float
    kd: float
    velocity_limit: float = DEFAULT_VELOCITY_LIMIT


@dataclass(frozen=True)
class Body:
    """A rigid body: its frame relative to the parent's at joint zero, and its mass properties.

    pos: in [m]; quat: (w, x, y, z). ``joint`` is None for the floating root (``floating``) and
    for bodies welded to their parent.
    """

    name: str
    parent: str
    pos: Vec3
    quat: Quat
    inertial: Inertial
    joint: Joint | None = None
    floating: bool = False


@dataclass(frozen=True)
class Imu:
    """An IMU site: orientation, gyro and accelerometer. pos in [m] and quat (w, x, y, z) in
    the frame of ``body``."""

    name: str
    body: str
    pos: Vec3
    quat: Quat = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class LoadCell:
    """A 3-axis load cell under the sole plate; pos in [m] in the foot body frame."""

    name: str
    pos: Vec3


@dataclass(frozen=True)
class Foot:
    """A foot: the sole contact box and the four corner load cells.

    sole_pos, sole_quat, sole_half_size: the contact box in the frame of ``body`` ([m], (w, x,
    y, z), half extents in [m] along the box's own axes).
    """

    side: str
    body: str
    sole_pos: Vec3
    sole_quat: Quat
    sole_half_size: Vec3
    load_cells: tuple[LoadCell, ...]

    @property
    def sole_half_extent_in_foot(self) -> np.ndarray:
        """Half extents of the sole box along the foot body's x, y, z axes, in [m]."""
        rotation = quat_to_matrix(self.sole_quat)
        return np.abs(rotation) @ np.asarray(self.sole_half_size)

    @property
    def position_sole_in_foot(self) -> np.ndarray:
        """Origin of the sole frame: centre of the box's bottom face, in the foot frame, [m].

        The sole frame has the foot body's orientation; at joint zero with the foot flat, its
        z = 0 is the ground plane. It is the frame of the contact constraint and of the COP.
        """
        position = np.asarray(self.sole_pos, dtype=float).copy()
        position[2] -= self.sole_half_extent_in_foot[2]
        return position

    @property
    def position_ankle_in_sole(self) -> np.ndarray:
        """The ankle (foot body origin, under which the COP area is centred) in the sole
        frame, in [m]."""
        return -self.position_sole_in_foot

    @property
    def sole_frame_name(self) -> str:
        """Name of the sole frame (site in MuJoCo, fixed link in the URDF)."""
        return f"{self.side}_sole"


@dataclass(frozen=True)
class ExoDescription:
    """The whole exoskeleton + user: bodies (parent first), IMUs, feet, gravity in [m/s²]."""

    name: str
    title: str
    gravity: float
    bodies: tuple[Body, ...]
    imus: tuple[Imu, ...]
    feet: tuple[Foot, ...]

    def __post_init__(self) -> None:
        names = [body.name for body in self.bodies]
        if len(set(names)) != len(names):
            raise ModelError(f"model {self.name!r}: duplicate body names")
        seen = {"world"}
        for body in self.bodies:
            if body.parent not in seen:
                raise ModelError(
                    f"model {self.name!r}: body {body.name!r} has parent {body.parent!r}, "
                    "which is not listed before it"
                )
            seen.add(body.name)
        if sum(body.floating for body in self.bodies) != 1 or not self.bodies[0].floating:
            raise ModelError(f"model {self.name!r}: the first body, and only it, must be floating")
        for item in (*self.imus, *self.feet):
            if item.body not in seen:
                raise ModelError(f"model {self.name!r}: unknown body {item.body!r}")

    @property
    def root(self) -> Body:
        """The floating base (pelvis) body."""
        return self.bodies[0]

    @property
    def joints(self) -> tuple[Joint, ...]:
        """The actuated joints in model order (left leg first)."""
        return tuple(body.joint for body in self.bodies if body.joint is not None)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the actuated joints in model order."""
        return tuple(joint.name for joint in self.joints)

    @property
    def total_mass(self) -> float:
        """Total mass in [kg]."""
        return float(sum(body.inertial.mass for body in self.bodies))

    def body(self, name: str) -> Body:
        """The body called ``name``."""
        for body in self.bodies:
            if body.name == name:
                return body
        raise ModelError(f"model {self.name!r} has no body {name!r}")

    def foot(self, side: str) -> Foot:
        """The foot on ``side`` ('left' or 'right')."""
        for foot in self.feet:
            if foot.side == side:
                return foot
        raise ModelError(f"model {self.name!r} has no {side!r} foot")

    def transform_body_to_root_at_zero(self, name: str) -> np.ndarray:
        """4×4 pose of body ``name`` in the root (pelvis) frame with every joint at zero."""
        transform = np.eye(4)
        while name != self.root.name:
            body = self.body(name)
            local = np.eye(4)
            local[:3, :3] = quat_to_matrix(body.quat)
            local[:3, 3] = body.pos
            transform = local @ transform
            name = body.parent
        return transform

    def standing_height(self) -> float:
        """Pelvis height in [m] that puts both soles on the ground (z = 0) at joint zero."""
        heights = []
        for foot in self.feet:
            pose = self.transform_body_to_root_at_zero(foot.body)
            heights.append(-(pose[:3, :3] @ foot.position_sole_in_foot + pose[:3, 3])[2])
        return float(np.mean(heights))

    def replace_inertials(self, inertials: dict[str, Inertial], name: str, title: str) -> ExoDescription:
        """A copy with the mass properties of some bodies replaced (same kinematics)."""
        bodies = tuple(
            dataclasses.replace(body, inertial=inertials.get(body.name, body.inertial))
            for body in self.bodies
        )
        return dataclasses.replace(self, bodies=bodies, name=name, title=title)

    def with_body_mass_scaled(
        self,
        body: str,
        scale: float,
        com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0),
        *,
        name: str,
        title: str,
    ) -> ExoDescription:
        """A copy whose ``body`` has its mass and rotational inertia multiplied by ``scale`` and
        its COM moved by ``com_offset`` [m] (in the body frame): a heavier or lighter user
        segment of the same shape (the reality gap's mass effect, a gait re-solved for a
        heavier torso)."""
        inertial = self.body(body).inertial
        return self.replace_inertials(
            {
                body: Inertial(
                    mass=inertial.mass * scale,
                    com=tuple(float(c + d) for c, d in zip(inertial.com, com_offset, strict=True)),
                    inertia_diag=tuple(float(i * scale) for i in inertial.inertia_diag),
                    inertia_quat=inertial.inertia_quat,
                )
            },
            name=name,
            title=title,
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain-data form (lists, floats, strings), e.g. for hashing or JSON."""
        return dataclasses.asdict(self)

    def content_hash(self) -> str:
        """SHA-256 of the canonical JSON form: identifies the exact model a gait was made for.

        Floats enter rounded to 12 significant digits: the parsed quaternions and axes are
        normalised by floating-point arithmetic whose last bit depends on the NumPy build (the
        same TOML hashed differently under two NumPy releases), far below any physical meaning.
        """
        return canonical_hash(self.to_dict())


# --------------------------------------------------------------------------- TOML loading

MAX_BODY_MASS = 1000.0
"""Heaviest body a model file may give [kg] (ATALANTE + user is ≈ 130 kg in all)."""
MIN_BODY_MASS = 1e-3
"""Lightest body [kg] (ATALANTE's lightest is ≈ 1.7 kg; MuJoCo refuses masses near 1e-15)."""
MAX_INERTIA = 1000.0
"""Largest principal moment of inertia [kg·m²] (the loaded torso's is ≈ 8)."""
MIN_INERTIA = 1e-9
"""Smallest principal moment [kg·m²] (ATALANTE's smallest is ≈ 5e-3; a 1 g, 3 mm bead's is
≈ 1e-9)."""
MIN_SOLE_HALF_SIZE = 1e-4
"""Smallest sole half extent [m] (0.1 mm)."""
MAX_LENGTH = 10.0
"""Largest |coordinate| of a position (body frames, COMs, IMUs, soles, load cells) [m]."""
MAX_SOLE_HALF_SIZE = 1.0
"""Largest sole half extent [m] (ATALANTE's sole box is ≈ 0.14 × 0.06 × 0.005)."""
MAX_TORQUE = 1.0e4
"""Largest torque limit [N·m] (ATALANTE's largest is 350)."""
MAX_KP = 1.0e7
"""Largest PD stiffness [N·m/rad] (ATALANTE's largest is 41 000)."""
MAX_KD = 1.0e5
"""Largest PD damping [N·m·s/rad] (ATALANTE's largest is 500)."""
MAX_JOINT_SPEED = 100.0
"""Largest joint velocity limit [rad/s]."""
MAX_GRAVITY = 100.0
"""Largest gravity [m/s²] (Earth's is 9.81)."""
INERTIA_TRIANGLE_TOLERANCE = 1e-9
"""Relative slack of the triangle inequality on principal moments (a thin rod or a flat plate
meets it with equality; MuJoCo allows the same round-off)."""

LEG_JOINTS = (
    "FrontalHipJoint",
    "TransverseHipJoint",
    "SagittalHipJoint",
    "SagittalKneeJoint",
    "SagittalAnkleJoint",
    "HenkeAnkleJoint",
)
"""The actuated joints of each leg, after the ``Left``/``Right`` prefix: the controller, the
gait files and the leg mirroring address joints by these names."""

REQUIRED_IMUS = {
    "pelvis_imu": None,
    "left_tibia_imu": "LeftSagittalKneeLink",
    "right_tibia_imu": "RightSagittalKneeLink",
}
"""IMUs the ankle controller reads, with the body each must be on (None: the floating root).
The controller's ``USED_IMUS`` must be among these (tests/test_bad_inputs.py checks it)."""


def _field(table: dict[str, Any], key: str, where: str) -> Any:
    if key not in table:
        raise ConfigError(f"{where}.{key}: missing (required)")
    return table[key]


def _shown(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _finite(value: Any) -> bool:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:  # an integer beyond the float range
        return False


def _number(
    table: dict[str, Any],
    key: str,
    where: str,
    *,
    positive: bool = False,
    default: float | None = None,
    bound: float | None = None,
    minimum: float | None = None,
    unit: str = "",
) -> float:
    if key not in table and default is not None:
        return default
    value = _field(table, key, where)
    if not _finite(value):
        raise ConfigError(f"{where}.{key}: expected a finite number, got {_shown(value)}")
    if positive and value <= 0:
        raise ConfigError(f"{where}.{key}: expected a positive number{unit}, got {_shown(value)}")
    if bound is not None and abs(value) > bound:
        raise ConfigError(f"{where}.{key}: expected at most {bound:g}{unit}, got {_shown(value)}")
    if minimum is not None and value < minimum:
        raise ConfigError(f"{where}.{key}: expected at least {minimum:g}{unit}, got {_shown(value)}")
    return float(value)


def _vector(
    table: dict[str, Any],
    key: str,
    where: str,
    size: int,
    default: tuple[float, ...] | None = None,
    *,
    positive: bool = False,
    bound: float | None = MAX_LENGTH,
    minimum: float | None = None,
) -> tuple[float, ...]:
    if key not in table and default is not None:
        return default
    value = _field(table, key, where)
    if not isinstance(value, list) or len(value) != size or not all(_finite(v) for v in value):
        raise ConfigError(f"{where}.{key}: expected a list of {size} finite numbers, got {_shown(value)}")
    if positive and min(value) <= 0:
        raise ConfigError(f"{where}.{key}: expected positive numbers, got {_shown(value)}")
    if bound is not None and max(abs(v) for v in value) > bound:
        raise ConfigError(f"{where}.{key}: expected numbers within ±{bound:g}, got {_shown(value)}")
    if minimum is not None and min(value) < minimum:
        raise ConfigError(f"{where}.{key}: expected numbers of at least {minimum:g}, got {_shown(value)}")
    return tuple(float(v) for v in value)


_KEYS = {
    "document": ("model", "body", "imu", "foot"),
    "model": ("name", "title", "gravity"),
    "body": (
        "name",
        "parent",
        "pos",
        "quat",
        "mass",
        "com",
        "inertia_diag",
        "inertia_quat",
        "joint",
        "floating",
    ),
    "joint": ("name", "axis", "range", "torque_limit", "kp", "kd", "velocity_limit"),
    "imu": ("name", "body", "pos", "quat"),
    "foot": ("side", "body", "sole_pos", "sole_quat", "sole_half_size", "load_cells"),
    "load_cell": ("name", "pos"),
}
"""The keys each table of a model file may hold (a misspelt key is an error, not a default)."""


def _table(value: Any, where: str, kind: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise ConfigError(f"{where}: expected a table, got {_shown(value)}")
    for key in value:
        if key not in _KEYS[kind]:
            raise ConfigError(f"{where}.{key}: unknown key (expected one of {', '.join(_KEYS[kind])})")
    return value


def _tables(data: dict[str, Any], key: str, where: str, required: bool = True) -> list[dict[str, Any]]:
    """``data[key]``: an array of tables (``[[key]]``)."""
    if key not in data and not required:
        return []
    value = _field(data, key, where)
    if not isinstance(value, list):
        raise ConfigError(f"{key}: expected an array of [[{key}]] tables, got {_shown(value)}")
    return [_table(item, f"{key}[{index}]", key) for index, item in enumerate(value)]


def _inertia(table: dict[str, Any], where: str) -> tuple[float, float, float]:
    """Principal moments [kg·m²]: positive, bounded, and a triangle (each at most the sum of
    the other two, as for every real mass distribution)."""
    moments = _vector(table, "inertia_diag", where, 3, positive=True, bound=MAX_INERTIA, minimum=MIN_INERTIA)
    for index in range(3):
        others = sum(moments) - moments[index]
        if moments[index] > others * (1 + INERTIA_TRIANGLE_TOLERANCE):
            raise ConfigError(
                f"{where}.inertia_diag: expected each moment at most the sum of the other two "
                f"(triangle inequality), got {list(moments)}"
            )
    return moments


def _unit(vector: tuple[float, ...], where: str) -> tuple[float, ...]:
    norm = float(np.linalg.norm(vector))
    if norm < 1e-9:
        raise ConfigError(f"{where}: expected a non-zero vector, got {list(vector)}")
    return tuple(float(v) / norm for v in vector)


def _string(table: dict[str, Any], key: str, where: str) -> str:
    value = _field(table, key, where)
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}.{key}: expected a non-empty string, got {value!r}")
    return value


def _parse_body(table: dict[str, Any], where: str) -> Body:
    inertial = Inertial(
        mass=_number(
            table, "mass", where, positive=True, bound=MAX_BODY_MASS, minimum=MIN_BODY_MASS, unit=" kg"
        ),
        com=_vector(table, "com", where, 3),
        inertia_diag=_inertia(table, where),
        inertia_quat=_unit(
            _vector(table, "inertia_quat", where, 4, (1.0, 0.0, 0.0, 0.0)), f"{where}.inertia_quat"
        ),
    )
    joint = None
    if "joint" in table:
        jwhere = f"{where}.joint"
        jt = _table(table["joint"], jwhere, "joint")
        lower, upper = _vector(jt, "range", jwhere, 2, bound=2 * math.pi)
        if not lower < upper:
            raise ConfigError(f"{jwhere}.range: expected lower < upper, got {[lower, upper]}")
        joint = Joint(
            name=_string(jt, "name", jwhere),
            axis=_unit(_vector(jt, "axis", jwhere, 3), f"{jwhere}.axis"),
            range=(lower, upper),
            torque_limit=_number(jt, "torque_limit", jwhere, positive=True, bound=MAX_TORQUE, unit=" N·m"),
            kp=_number(jt, "kp", jwhere, positive=True, bound=MAX_KP, unit=" N·m/rad"),
            kd=_number(jt, "kd", jwhere, positive=True, bound=MAX_KD, unit=" N·m·s/rad"),
            velocity_limit=_number(
                jt,
                "velocity_limit",
                jwhere,
                positive=True,
                default=DEFAULT_VELOCITY_LIMIT,
                bound=MAX_JOINT_SPEED,
                unit=" rad/s",
            ),
        )
    floating = table.get("floating", False)
    if not isinstance(floating, bool):
        raise ConfigError(f"{where}.floating: expected true or false, got {floating!r}")
    return Body(
        name=_string(table, "name", where),
        parent=_string(table, "parent", where),
        pos=_vector(table, "pos", where, 3),
        quat=_unit(_vector(table, "quat", where, 4, (1.0, 0.0, 0.0, 0.0)), f"{where}.quat"),
        inertial=inertial,
        joint=joint,
        floating=floating,
    )


def parse_description(data: dict[str, Any], source: str = "<description>") -> ExoDescription:
    """Build an :class:`ExoDescription` from parsed TOML; raises :class:`ConfigError` naming
    the offending field."""
    _table(data, source, "document")
    header = _table(_field(data, "model", source), "model", "model")
    bodies = tuple(_parse_body(t, f"body[{i}]") for i, t in enumerate(_tables(data, "body", source)))
    imus = tuple(
        Imu(
            name=_string(t, "name", f"imu[{i}]"),
            body=_string(t, "body", f"imu[{i}]"),
            pos=_vector(t, "pos", f"imu[{i}]", 3),
            quat=_unit(_vector(t, "quat", f"imu[{i}]", 4, (1.0, 0.0, 0.0, 0.0)), f"imu[{i}].quat"),
        )
        for i, t in enumerate(_tables(data, "imu", source, required=False))
    )
    feet = []
    for i, t in enumerate(_tables(data, "foot", source)):
        where = f"foot[{i}]"
        side = _string(t, "side", where)
        if side not in ("left", "right"):
            raise ConfigError(f"{where}.side: expected 'left' or 'right', got {side!r}")
        cells = _field(t, "load_cells", where)
        if not isinstance(cells, list) or len(cells) != 4:
            raise ConfigError(f"{where}.load_cells: expected 4 load cells, got {cells!r}")
        feet.append(
            Foot(
                side=side,
                body=_string(t, "body", where),
                sole_pos=_vector(t, "sole_pos", where, 3),
                sole_quat=_unit(_vector(t, "sole_quat", where, 4), f"{where}.sole_quat"),
                sole_half_size=_vector(
                    t,
                    "sole_half_size",
                    where,
                    3,
                    positive=True,
                    bound=MAX_SOLE_HALF_SIZE,
                    minimum=MIN_SOLE_HALF_SIZE,
                ),
                load_cells=tuple(
                    LoadCell(
                        _string(
                            _table(c, f"{where}.load_cells[{k}]", "load_cell"),
                            "name",
                            f"{where}.load_cells[{k}]",
                        ),
                        _vector(c, "pos", f"{where}.load_cells[{k}]", 3),
                    )
                    for k, c in enumerate(cells)
                ),
            )
        )
    if sorted(f.side for f in feet) != ["left", "right"]:
        raise ConfigError(f"{source}: foot: expected one left and one right foot")
    title = header.get("title", "")
    if not isinstance(title, str):
        raise ConfigError(f"model.title: expected a string, got {_shown(title)}")
    try:
        description = ExoDescription(
            name=_string(header, "name", "model"),
            title=title,
            gravity=_number(header, "gravity", "model", positive=True, default=9.81, bound=MAX_GRAVITY),
            bodies=bodies,
            imus=imus,
            feet=tuple(feet),
        )
    except ModelError as error:
        raise ConfigError(f"{source}: {error}") from None
    check_exoskeleton_layout(description)
    return description


def check_exoskeleton_layout(description: ExoDescription) -> None:
    """What the controller and the gait files need of a model: the :data:`LEG_JOINTS` of both
    legs, each once, and the :data:`REQUIRED_IMUS` on their bodies; a one-line
    :class:`ConfigError` naming the first thing missing."""
    names = list(description.joint_names)
    expected = [f"{prefix}{joint}" for prefix in ("Left", "Right") for joint in LEG_JOINTS]
    for name in names:
        if names.count(name) > 1:
            raise ConfigError(f"body.joint.name: duplicate joint {name!r}")
    for name in expected:
        if name not in names:
            raise ConfigError(
                f"body.joint.name: missing joint {name!r} (expected the 12 joints {', '.join(expected)})"
            )
    extra = [name for name in names if name not in expected]
    if extra:
        raise ConfigError(f"body.joint.name: unknown joint {extra[0]!r} (expected {', '.join(expected)})")
    imus = {imu.name: imu for imu in description.imus}
    for name, body in REQUIRED_IMUS.items():
        body = body or description.root.name
        if name not in imus:
            raise ConfigError(f"imu: missing {name!r} (the controller reads it; expected on body {body!r})")
        if imus[name].body != body:
            raise ConfigError(f"imu {name!r}: expected on body {body!r}, got {imus[name].body!r}")


@functools.cache
def _builtin_description(name: str) -> ExoDescription:
    """A built-in description, parsed once per process (descriptions are immutable)."""
    text = resources.files("exostab.model").joinpath("data", f"{name}.toml").read_text()
    return parse_description(parse_toml(text, name), name)


def load_description(source: str | Path = "atalante_loaded") -> ExoDescription:
    """Load a description by built-in name (see :data:`BUILTIN_MODELS`) or from a TOML file."""
    if isinstance(source, str) and source in BUILTIN_MODELS:
        return _builtin_description(source)
    path = Path(source)
    if not path.exists():
        raise ConfigError(
            f"model: expected one of {', '.join(BUILTIN_MODELS)} or a TOML file, got {str(source)!r}"
        )
    return parse_description(load_toml(path, "model"), str(path))
