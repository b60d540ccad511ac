"""Independent verification of a gait: MuJoCo kinematics and dynamics on the Bezier outputs.

Nothing here uses the optimiser's machinery (no CasADi, no adam, no symbolic dynamics of
:mod:`exostab.gait.dynamics`; even the rpy/quaternion conversions are re-derived here): the
gait is re-evaluated with MuJoCo's model of the same :class:`ExoDescription`, so an error in
the transcription, in the symbolic model or in a frame convention shows up as a failed item.

Method
------
1. **Domains.** A symmetric one-domain gait is checked on its one (e.g. right-stance) domain:
   its left step is the mirror image, so it has the same torques, wrenches and clearances (up
   to the model's small mass/sole asymmetry). A two-domain gait is checked on each domain.
2. **Dense resampling.** τ is sampled uniformly, ``samples`` points per step including τ = 0
   and 1. Joint positions come from the joint Bezier rows; velocities and accelerations from
   the Bezier derivatives divided by T and T² (T = step duration).
3. **Floating base from the contact constraint.** In flat-foot single support the stance sole
   is fixed, so the joints determine the base: the stance sole pose ``T_world_sole`` is taken
   at τ = 0 — from ``initial_x`` (forward kinematics) for the first domain, and from the end
   configuration of the previous domain (its swing sole at τ = 1) for the second domain of a
   two-domain gait. At each τ, ``T_world_base = T_world_sole · T_base_sole(q)⁻¹`` where
   ``T_base_sole(q)`` is the forward kinematics with the base at identity. This is exact (no
   integration, no fit).
4. **Base velocities and accelerations** by central finite differences in time of the
   reconstructed pose, with MuJoCo's ``mj_differentiatePos`` (so the angular part is in the
   base frame, as MuJoCo's ``qvel`` wants): with ``δ(s) = qpos(t + s) ⊖ qpos(t)`` — a smooth
   function with δ(0) = 0, δ'(0) = qvel, δ''(0) = qacc, also for the rotation — the fourth-order
   stencils ``qvel = (8 (δ₁ − δ₋₁) − (δ₂ − δ₋₂)) / 12h`` and
   ``qacc = (16 (δ₁ + δ₋₁) − (δ₂ + δ₋₂)) / 12h²`` (δₖ = δ(k h)). The step is h = 3·10⁻⁴ T
   (:attr:`CheckTolerances.finite_difference_step`), where truncation (O(h⁴)) and round-off
   (~ε / h² for the acceleration) balance: on a deliberately violent test gait (|q̈_base| up to
   240 m/s², rad/s²) the stance sole's velocity implied by the result, ``J q̇``, is < 10⁻¹⁰ m/s
   and its acceleration ``J q̈ + J̇ q̇`` (MuJoCo's ``mj_jacDot``) < 3·10⁻⁷ m/s², i.e. torques
   and wrenches are accurate to ~10⁻⁴ N·m / N (tests/test_gait_check.py checks this).
5. **Inverse dynamics** with MuJoCo: the mass matrix ``M`` (``mj_fullM``), the bias
   ``qfrc_bias`` (Coriolis, centrifugal, gravity; contacts do not enter it) and the stance
   sole's Jacobians ``J_p``, ``J_r`` (``mj_jacSite``, world linear and angular). The 18×18
   system ``M q̈ + bias − qfrc_passive = [0; u] + J_pᵀ f + J_rᵀ m`` is solved for the 12 joint
   torques u and the world ground-on-sole force f and moment m at the sole origin, which are
   then expressed in the sole frame. COP in the sole frame: ``(−m_y / f_z, m_x / f_z)``.
6. **Reset maps.** At τ = 1 the swing sole lands with a plastic flat-foot impact solved in
   MuJoCo coordinates, ``[M, −Jᵀ; J, 0] [q̇⁺; Λ] = [M q̇⁻; 0]`` (J: the 6×18 swing-sole
   Jacobian, Λ the impulse of the ground on the sole). The cycle-closing reset then relabels
   left/right (symmetric gaits, :func:`~exostab.model.symmetry.mirror_qpos`) and shifts the
   base in x, y so that the new stance sole lies on the initial one (the step advances the
   robot; the shift is reported); the result is compared with the reconstructed state at
   τ = 0 of the next domain.

Checks
------
Each check is a :class:`CheckItem`; ``margin > 0`` means satisfied (``margin = limit − value``
for upper bounds, ``value − limit`` for lower bounds; for ranges, the nearer bound is shown).
The items, with the constraints of :class:`~exostab.gait.settings.GaitConstraints` and the
checker's own tolerances of :class:`CheckTolerances`:

- ``base_position``, ``base_orientation``: max distance between the gait's base Bezier rows
  and the reconstructed base, [m] and geodesic [rad]. Defaults 5 mm / 0.02 rad: the base rows
  are a degree-M polynomial fit of a non-polynomial trajectory, exact only at the optimiser's
  collocation nodes; a few mm between nodes is expected, a violated contact constraint (the
  stance foot sliding or tilting) is much larger.
- ``stance_sole_height``, ``stance_sole_tilt``: the stance sole at τ = 0 is on the ground
  (|z| ≤ 1 mm) and flat (≤ 0.01 rad).
- ``torque``: max |u_i| / limit_i ≤ 1. ``cop_x``, ``cop_y``: max |COP − ankle| along x and y
  ≤ half of ``cop_length`` / ``cop_width`` (rectangle centred at ``position_ankle_in_sole``).
  ``friction``: max |F_t| / F_z ≤ μ. ``normal_force``: min F_z ≥ ``min_normal_force``.
  ``yaw_moment``: max |M_z| / F_z ≤ ``yaw_moment_ratio`` [m].
- ``cop_envelope`` (whole gait): the nominal COP's largest excursion as a fraction of the sole's
  half extents about the sole centre (≤ 1: on the sole). The controller's COP filter must not
  clip it (:func:`nominal_cop_envelope`, :func:`exostab.control.controller.cop_alpha_for_gait`).
- ``swing_clearance``: the max swing-sole (origin) height within
  [``clearance_min``, ``clearance_max``]. ``swing_penetration``: the lowest point of the swing
  sole box ≥ −1 mm for τ in (0.05, 0.95).
- ``impact_height`` (|z| ≤ 1 mm), ``impact_tilt`` (sole roll/pitch ≤ 0.01 rad),
  ``impact_vertical_speed``, ``impact_horizontal_speed``: the swing sole at τ = 1;
  ``liftoff_vertical_speed``, ``liftoff_horizontal_speed``: the swing sole at τ = 0.
- ``step_length``, ``step_width``: swing-to-stance sole origins at impact, along world x and
  (left − right) along world y, versus the gait's targets (5 mm).
- ``joint_range``: min distance to the model's joint limits ≥ 0 [rad] (the hard limits; the
  optimiser's ``joint_range_margin`` is its own safety). ``joint_velocity``: max |q̇_i| /
  limit_i ≤ 1. ``pelvis_roll``, ``pelvis_pitch``, ``pelvis_yaw``: max |angle| of the
  reconstructed base.
- ``impact_impulse``: the vertical impulse (sole frame) of each impact > 0 (the ground pushes).
- ``reset_qpos``, ``reset_qvel`` between domains and ``periodicity_qpos``,
  ``periodicity_qvel`` at the end of the cycle: max |Δ| over base position [m], base
  orientation (geodesic, [rad]) and joints [rad]; over qvel [m/s, rad/s]. Defaults 10⁻³ and
  10⁻²: the optimiser enforces periodicity to its tolerance (~10⁻⁶) at the same states, so the
  error measures disagreement between its dynamics and MuJoCo's and the model's mirror
  asymmetry (sole centres 33 µm off-centre in both feet, 0.1 % in some inertias: ≲ 10⁻⁴ m and
  ≲ 10⁻³ rad/s); 1 mm / 0.01 rad/s is far below anything the controller or a plot would notice.
- ``initial_state_qpos``, ``initial_state_qvel``: the file's ``initial_state`` against the
  reconstruction at τ = 0 (same tolerances).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from exostab.errors import ConfigError
from exostab.gait.bezier import bezier, bezier_derivative
from exostab.gait.cop_envelope import CopEnvelope, cop_envelope
from exostab.gait.dynamics import qpos_from_coordinates, qvel_from_coordinates
from exostab.gait.gait_file import Gait, GaitDomain
from exostab.gait.settings import GaitConstraints, constraints_from_dict
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.mjcf import build_mujoco_model
from exostab.model.rotations import (
    quat_wxyz_from_rotation,
    rotation_angle,
    rotation_from_rpy,
    rpy_from_rotation,
)
from exostab.model.symmetry import mirror_qpos, mirror_qvel

OTHER_SIDE = {"left": "right", "right": "left"}
JOINTS = 12
NV = 18


@dataclass(frozen=True)
class CheckTolerances:
    """The checker's own tolerances (the physical limits are in :class:`GaitConstraints`).

    base_position [m], base_orientation [rad]: base Bezier rows versus the reconstruction
    (5e-3 rad = 0.29°: well below the 1.3° that reading FROST's X-Y-Z angles as Z-Y-X costs, and
    above the 4e-4 rad that a consistent gait's degree-7 base rows miss by);
    state_position [m or rad], state_velocity [m/s or rad/s]: reset/periodicity and initial
    state; ground_height [m]: stance sole at τ = 0 and swing sole at τ = 1 on z = 0;
    sole_tilt [rad]: those soles flat; penetration [m]: the swing sole's lowest point may dip
    this far below the ground within ``penetration_window`` (τ range); step_geometry [m]: step
    length and width at impact versus the gait's targets; finite_difference_step: h / T of the
    base finite differences (see the module docstring); impact_impulse [N·s]: the landing sole's
    vertical impulse must exceed it (a round-off impulse, ~1e-12, is no landing).
    """

    base_position: float = 5e-3
    base_orientation: float = 5e-3
    state_position: float = 1e-3
    state_velocity: float = 1e-2
    ground_height: float = 1e-3
    sole_tilt: float = 0.01
    penetration: float = 1e-3
    penetration_window: tuple[float, float] = (0.05, 0.95)
    step_geometry: float = 5e-3
    finite_difference_step: float = 3e-4
    impact_impulse: float = 1e-6


@dataclass(frozen=True)
class CheckItem:
    """One verified quantity: value and limit in ``unit``; margin > 0 means satisfied.

    domain: the domain it was measured on ('' for whole-gait items); detail: where the worst
    case is (joint, τ) or the raw numbers behind the value.
    """

    name: str
    value: float
    limit: float
    margin: float
    passed: bool
    unit: str
    domain: str = ""
    detail: str = ""


@dataclass(frozen=True, eq=False)
class DomainSamples:
    """Dense samples of one domain (N = samples).

    tau (N,); qpos (N, 19), qvel (N, 18), qacc (N, 18): MuJoCo state of the reconstruction;
    base_rpy (N, 3) [rad]; joint_positions, joint_velocities, joint_accelerations (N, 12) in
    [rad], [rad/s], [rad/s²]; torques (N, 12) [N·m]; wrench_in_sole (N, 6): ground-on-stance-
    sole force [N] and moment about the sole origin [N·m], sole frame; cop_in_sole (N, 2) [m];
    swing_height (N,): swing sole origin z [m]; swing_lowest (N,): lowest point of the swing
    sole box [m].
    """

    name: str
    stance: str
    step_duration: float
    tau: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    base_rpy: np.ndarray
    joint_positions: np.ndarray
    joint_velocities: np.ndarray
    joint_accelerations: np.ndarray
    torques: np.ndarray
    wrench_in_sole: np.ndarray
    cop_in_sole: np.ndarray
    swing_height: np.ndarray
    swing_lowest: np.ndarray

    @property
    def swing(self) -> str:
        """The swing side."""
        return OTHER_SIDE[self.stance]


@dataclass(frozen=True, eq=False)
class GaitCheckReport:
    """Result of :func:`check_gait`: the items, the dense samples and what plots need.

    step_shift (2,): the x, y shift [m] applied to the base in the cycle-closing reset (minus
    the world advance of one cycle); joint_ranges (12, 2) [rad], torque_limits,
    velocity_limits (12,); cop_centre (2,) and sole_half_extent (2,) in the sole frame [m].
    """

    items: tuple[CheckItem, ...]
    domains: tuple[DomainSamples, ...]
    constraints: GaitConstraints
    tolerances: CheckTolerances
    joint_names: tuple[str, ...]
    joint_ranges: np.ndarray
    torque_limits: np.ndarray
    velocity_limits: np.ndarray
    cop_centre: np.ndarray
    sole_half_extent: np.ndarray
    step_shift: np.ndarray
    hybrid_form: str
    model_matches: bool = True

    @property
    def passed(self) -> bool:
        """Every item satisfied."""
        return all(item.passed for item in self.items)

    def item(self, name: str, domain: str | None = None) -> CheckItem:
        """The first item called ``name`` (on ``domain`` if given); KeyError if none."""
        for item in self.items:
            if item.name == name and (domain is None or item.domain == domain):
                return item
        raise KeyError(name)

    def _stack(self, attribute: str) -> np.ndarray:
        return np.concatenate([getattr(samples, attribute) for samples in self.domains])

    @property
    def tau(self) -> np.ndarray:
        """Cycle phase (N_total,): domain index + τ."""
        return np.concatenate([index + samples.tau for index, samples in enumerate(self.domains)])

    @property
    def joint_positions(self) -> np.ndarray:
        """(N_total, 12) [rad]."""
        return self._stack("joint_positions")

    @property
    def joint_velocities(self) -> np.ndarray:
        """(N_total, 12) [rad/s]."""
        return self._stack("joint_velocities")

    @property
    def torques(self) -> np.ndarray:
        """(N_total, 12) [N·m]."""
        return self._stack("torques")

    @property
    def wrench_in_sole(self) -> np.ndarray:
        """(N_total, 6) ground-on-stance-sole wrench in the stance sole frame [N, N·m]."""
        return self._stack("wrench_in_sole")

    @property
    def cop_in_sole(self) -> np.ndarray:
        """(N_total, 2) COP in the stance sole frame [m]."""
        return self._stack("cop_in_sole")

    @property
    def swing_height(self) -> np.ndarray:
        """(N_total,) swing sole origin height [m]."""
        return self._stack("swing_height")


def nominal_cop_envelope(gait: Gait, description: ExoDescription, samples: int = 101) -> CopEnvelope:
    """The COP envelope of ``gait`` on ``description`` (each domain sampled with its stance
    sole flat at the origin; the COP in the sole frame does not depend on where)."""
    machine = _Machine(description)
    sampled = [
        _sample_domain(machine, domain, np.eye(4), samples, CheckTolerances().finite_difference_step)
        for domain in gait.domains
    ]
    return cop_envelope(sampled, description.foot(gait.domains[0].stance).sole_half_extent_in_foot[:2])


# --------------------------------------------------------------------------- rotations


def _transform(rotation: np.ndarray, position: np.ndarray) -> np.ndarray:
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = position
    return transform


def _inverse(transform: np.ndarray) -> np.ndarray:
    rotation = transform[:3, :3]
    return _transform(rotation.T, -rotation.T @ transform[:3, 3])


# --------------------------------------------------------------------------- MuJoCo helpers


@dataclass(frozen=True, eq=False)
class ImpactResult:
    """Plastic flat-foot impact: qvel (18,) after it; impulse_in_world (6,) ground-on-sole
    linear [N·s] and angular [N·m·s] impulse at the sole origin, world axes; impulse_in_sole
    (6,) the same in the sole frame."""

    qvel: np.ndarray
    impulse_in_world: np.ndarray
    impulse_in_sole: np.ndarray


def site_jacobian(model: mujoco.MjModel, data: mujoco.MjData, site: int) -> np.ndarray:
    """6×nv Jacobian of a site, rows = world linear velocity of its origin, then world angular
    velocity (kinematics of ``data`` must be current)."""
    jacobian = np.zeros((6, model.nv))
    mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], site)
    return jacobian


def mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """Dense nv×nv mass matrix [kg, kg·m, kg·m²] (``mj_forward`` or ``mj_fwdPosition`` done)."""
    mass = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass)
    return mass


def plastic_impact(
    model: mujoco.MjModel, data: mujoco.MjData, qpos: np.ndarray, qvel: np.ndarray, site: int
) -> ImpactResult:
    """Rigid, perfectly plastic impact of the sole ``site`` (it comes to rest, the other sole is
    free): solves ``[M, −Jᵀ; J, 0] [q̇⁺; Λ] = [M q̇⁻; 0]``. ``data`` is scratch space."""
    data.qpos[:] = qpos
    data.qvel[:] = 0.0
    mujoco.mj_fwdPosition(model, data)
    mass = mass_matrix(model, data)
    jacobian = site_jacobian(model, data, site)
    nv, nc = model.nv, jacobian.shape[0]
    kkt = np.zeros((nv + nc, nv + nc))
    kkt[:nv, :nv] = mass
    kkt[:nv, nv:] = -jacobian.T
    kkt[nv:, :nv] = jacobian
    solution = np.linalg.solve(kkt, np.concatenate([mass @ qvel, np.zeros(nc)]))
    rotation_sole_to_world = data.site_xmat[site].reshape(3, 3)
    impulse = solution[nv:]
    in_sole = np.concatenate([rotation_sole_to_world.T @ impulse[:3], rotation_sole_to_world.T @ impulse[3:]])
    return ImpactResult(qvel=solution[:nv], impulse_in_world=impulse, impulse_in_sole=in_sole)


class _Machine:
    """MuJoCo model + scratch data + the sole sites and boxes of one description."""

    def __init__(self, description: ExoDescription) -> None:
        self.description = description
        self.model = build_mujoco_model(description)
        # Contacts never enter the bias forces; switching them off only saves collision work.
        self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        self.data = mujoco.MjData(self.model)
        self.site = {side: self.model.site(f"{side}_sole").id for side in ("left", "right")}
        self.box = {side: self.model.geom(f"{side}_sole_box").id for side in ("left", "right")}
        signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
        self.box_corners = {side: signs * self.model.geom_size[self.box[side]] for side in self.box}

    def kinematics(self, qpos: np.ndarray) -> None:
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)

    def transform_site_to_world(self, side: str) -> np.ndarray:
        site = self.site[side]
        return _transform(self.data.site_xmat[site].reshape(3, 3).copy(), self.data.site_xpos[site].copy())

    def lowest_box_point(self, side: str) -> float:
        box = self.box[side]
        rotation = self.data.geom_xmat[box].reshape(3, 3)
        return float(np.min((self.box_corners[side] @ rotation.T)[:, 2] + self.data.geom_xpos[box][2]))

    def base_from_stance(
        self, joints: np.ndarray, stance: str, transform_sole_to_world: np.ndarray
    ) -> np.ndarray:
        """qpos whose ``stance`` sole has the pose ``transform_sole_to_world``."""
        local = np.concatenate([np.zeros(3), [1.0, 0.0, 0.0, 0.0], joints])
        self.kinematics(local)
        transform_sole_to_base = self.transform_site_to_world(stance)
        transform_base_to_world = transform_sole_to_world @ _inverse(transform_sole_to_base)
        return np.concatenate(
            [transform_base_to_world[:3, 3], quat_wxyz_from_rotation(transform_base_to_world[:3, :3]), joints]
        )

    def differentiate(self, qpos_from: np.ndarray, qpos_to: np.ndarray) -> np.ndarray:
        velocity = np.zeros(self.model.nv)
        mujoco.mj_differentiatePos(self.model, velocity, 1.0, qpos_from, qpos_to)
        return velocity


# --------------------------------------------------------------------------- sampling


def _sample_domain(
    machine: _Machine,
    domain: GaitDomain,
    transform_stance_to_world: np.ndarray,
    samples: int,
    step_fraction: float,
) -> DomainSamples:
    model, data = machine.model, machine.data
    stance, swing = domain.stance, OTHER_SIDE[domain.stance]
    duration = domain.step_duration
    coefficients = domain.joint_coefficients
    tau = np.linspace(0.0, 1.0, samples)
    h = step_fraction * duration
    stance_site = machine.site[stance]

    arrays = {
        name: np.zeros((samples, width))
        for name, width in (
            ("qpos", model.nq),
            ("qvel", NV),
            ("qacc", NV),
            ("rpy", 3),
            ("q", JOINTS),
            ("qd", JOINTS),
            ("qdd", JOINTS),
            ("u", JOINTS),
            ("wrench", 6),
            ("cop", 2),
        )
    }
    swing_height = np.zeros(samples)
    swing_lowest = np.zeros(samples)
    selection = np.zeros((NV, JOINTS))
    selection[6:] = np.eye(JOINTS)
    for i, phase in enumerate(tau):
        joints = bezier(coefficients, phase)
        joint_velocities = bezier_derivative(coefficients, phase, 1) / duration
        joint_accelerations = bezier_derivative(coefficients, phase, 2) / duration**2
        qpos = machine.base_from_stance(joints, stance, transform_stance_to_world)
        # The Bezier polynomials extend smoothly past [0, 1], so the central stencil works at the ends.
        deltas = {
            offset: machine.differentiate(
                qpos,
                machine.base_from_stance(
                    bezier(coefficients, phase + offset * step_fraction), stance, transform_stance_to_world
                ),
            )[:6]
            for offset in (-2, -1, 1, 2)
        }
        # Fourth-order central stencils on δ(s) = qpos(t + s) ⊖ qpos(t), a smooth function with
        # δ(0) = 0, δ'(0) = qvel and δ''(0) = qacc (also for the rotation part).
        base_velocity = (8 * (deltas[1] - deltas[-1]) - (deltas[2] - deltas[-2])) / (12 * h)
        base_acceleration = (16 * (deltas[1] + deltas[-1]) - (deltas[2] + deltas[-2])) / (12 * h**2)
        qvel = np.concatenate([base_velocity, joint_velocities])
        qacc = np.concatenate([base_acceleration, joint_accelerations])

        data.qpos[:] = qpos
        data.qvel[:] = qvel
        mujoco.mj_forward(model, data)
        mass = mass_matrix(model, data)
        jacobian = site_jacobian(model, data, stance_site)
        system = np.hstack([selection, jacobian.T])
        solution = np.linalg.solve(system, mass @ qacc + data.qfrc_bias - data.qfrc_passive)
        rotation_sole_to_world = data.site_xmat[stance_site].reshape(3, 3)
        force = rotation_sole_to_world.T @ solution[JOINTS : JOINTS + 3]
        moment = rotation_sole_to_world.T @ solution[JOINTS + 3 :]
        with np.errstate(divide="ignore", invalid="ignore"):
            cop = np.array([-moment[1], moment[0]]) / force[2]

        arrays["qpos"][i] = qpos
        arrays["qvel"][i] = qvel
        arrays["qacc"][i] = qacc
        arrays["rpy"][i] = rpy_from_rotation(quat_to_matrix(qpos[3:7]))
        arrays["q"][i] = joints
        arrays["qd"][i] = joint_velocities
        arrays["qdd"][i] = joint_accelerations
        arrays["u"][i] = solution[:JOINTS]
        arrays["wrench"][i] = np.concatenate([force, moment])
        arrays["cop"][i] = cop
        swing_height[i] = data.site_xpos[machine.site[swing]][2]
        swing_lowest[i] = machine.lowest_box_point(swing)

    return DomainSamples(
        name=domain.name,
        stance=stance,
        step_duration=duration,
        tau=tau,
        qpos=arrays["qpos"],
        qvel=arrays["qvel"],
        qacc=arrays["qacc"],
        base_rpy=arrays["rpy"],
        joint_positions=arrays["q"],
        joint_velocities=arrays["qd"],
        joint_accelerations=arrays["qdd"],
        torques=arrays["u"],
        wrench_in_sole=arrays["wrench"],
        cop_in_sole=arrays["cop"],
        swing_height=swing_height,
        swing_lowest=swing_lowest,
    )


# --------------------------------------------------------------------------- items


def _upper(name: str, value: float, limit: float, unit: str, domain: str = "", detail: str = "") -> CheckItem:
    margin = limit - value
    return CheckItem(name, float(value), float(limit), float(margin), bool(margin >= 0), unit, domain, detail)


def _lower(
    name: str, value: float, limit: float, unit: str, domain: str = "", detail: str = "", strict: bool = False
) -> CheckItem:
    margin = value - limit
    passed = margin > 0 if strict else margin >= 0
    return CheckItem(name, float(value), float(limit), float(margin), bool(passed), unit, domain, detail)


def _range(
    name: str, value: float, bounds: tuple[float, float], unit: str, domain: str = "", detail: str = ""
) -> CheckItem:
    low, high = bounds
    margin = min(value - low, high - value)
    limit = low if value - low < high - value else high
    detail = detail or f"range [{low:.4g}, {high:.4g}]"
    return CheckItem(name, float(value), float(limit), float(margin), bool(margin >= 0), unit, domain, detail)


def _worst(values: np.ndarray, tau: np.ndarray, names: Sequence[str] | None = None) -> tuple[float, str]:
    """Max of ``values`` (N,) or (N, k), treating NaN as infinitely bad, and where it is."""
    values = np.where(np.isnan(values), np.inf, values)
    index = np.unravel_index(int(np.argmax(values)), values.shape)
    where = f"τ={tau[index[0]]:.3f}"
    if names is not None and len(index) > 1:
        where = f"{names[index[1]]} at {where}"
    return float(values[index]), where


def _state_difference(qpos_a: np.ndarray, qpos_b: np.ndarray) -> tuple[float, str]:
    """Max |Δ| over base position [m], base orientation (geodesic) [rad] and joints [rad]."""
    parts = {
        "base position": float(np.max(np.abs(qpos_a[:3] - qpos_b[:3]))),
        "base orientation": rotation_angle(quat_to_matrix(qpos_a[3:7]), quat_to_matrix(qpos_b[3:7])),
        "joints": float(np.max(np.abs(qpos_a[7:] - qpos_b[7:]))),
    }
    worst = max(parts, key=parts.get)
    return parts[worst], ", ".join(
        f"{key} {value:.2e}" for key, value in parts.items()
    ) + f" (worst: {worst})"


def _velocity_difference(qvel_a: np.ndarray, qvel_b: np.ndarray, names: Sequence[str]) -> tuple[float, str]:
    labels = ["vx", "vy", "vz", "wx", "wy", "wz", *names]
    difference = np.abs(qvel_a - qvel_b)
    index = int(np.argmax(difference))
    return float(difference[index]), f"worst: {labels[index]}"


def _sole_velocity(machine: _Machine, qpos: np.ndarray, qvel: np.ndarray, side: str) -> np.ndarray:
    machine.data.qpos[:] = qpos
    mujoco.mj_fwdPosition(machine.model, machine.data)
    return site_jacobian(machine.model, machine.data, machine.site[side])[:3] @ qvel


def _domain_items(
    machine: _Machine,
    gait: Gait,
    domain: GaitDomain,
    samples: DomainSamples,
    constraints: GaitConstraints,
    tolerances: CheckTolerances,
) -> list[CheckItem]:
    description = machine.description
    names = description.joint_names
    tau, name = samples.tau, domain.name
    stance, swing = domain.stance, OTHER_SIDE[domain.stance]
    items: list[CheckItem] = []

    # Contact constraint: the optimiser's base rows against the base the stance foot implies.
    base_rows = np.array([bezier(domain.base_coefficients, phase) for phase in tau])
    position_error = np.linalg.norm(base_rows[:, :3] - samples.qpos[:, :3], axis=1)
    orientation_error = np.array(
        [
            rotation_angle(rotation_from_rpy(rpy), quat_to_matrix(qpos[3:7]))
            for rpy, qpos in zip(base_rows[:, 3:], samples.qpos, strict=True)
        ]
    )
    value, where = _worst(position_error, tau)
    items.append(_upper("base_position", value, tolerances.base_position, "m", name, where))
    value, where = _worst(orientation_error, tau)
    items.append(_upper("base_orientation", value, tolerances.base_orientation, "rad", name, where))

    machine.kinematics(samples.qpos[0])
    transform_stance_to_world = machine.transform_site_to_world(stance)
    rpy_stance = rpy_from_rotation(transform_stance_to_world[:3, :3])
    items.append(
        _upper(
            "stance_sole_height",
            abs(transform_stance_to_world[2, 3]),
            tolerances.ground_height,
            "m",
            name,
            f"z={transform_stance_to_world[2, 3]:.3e} at τ=0",
        )
    )
    items.append(
        _upper(
            "stance_sole_tilt",
            float(np.max(np.abs(rpy_stance[:2]))),
            tolerances.sole_tilt,
            "rad",
            name,
            f"roll={rpy_stance[0]:.2e}, pitch={rpy_stance[1]:.2e}",
        )
    )

    torque_limits = np.array([joint.torque_limit for joint in description.joints])
    value, where = _worst(np.abs(samples.torques) / torque_limits, tau, names)
    items.append(_upper("torque", value, 1.0, "-", name, f"|u|/limit, {where}"))

    force, moment = samples.wrench_in_sole[:, :3], samples.wrench_in_sole[:, 3:]
    normal = force[:, 2]
    loaded = normal > 0
    centre = description.foot(stance).position_ankle_in_sole[:2]
    offset = np.abs(samples.cop_in_sole - centre)
    offset[~loaded] = np.inf
    value, where = _worst(offset[:, 0], tau)
    items.append(_upper("cop_x", value, constraints.cop_length / 2, "m", name, f"|COP_x − ankle|, {where}"))
    value, where = _worst(offset[:, 1], tau)
    items.append(_upper("cop_y", value, constraints.cop_width / 2, "m", name, f"|COP_y − ankle|, {where}"))
    with np.errstate(divide="ignore", invalid="ignore"):
        friction = np.where(loaded, np.hypot(force[:, 0], force[:, 1]) / normal, np.inf)
        yaw = np.where(loaded, np.abs(moment[:, 2]) / normal, np.inf)
    value, where = _worst(friction, tau)
    items.append(
        _upper("friction", value, constraints.friction_coefficient, "-", name, f"|F_t|/F_z, {where}")
    )
    value, where = _worst(-normal, tau)
    items.append(_lower("normal_force", -value, constraints.min_normal_force, "N", name, f"min F_z, {where}"))
    value, where = _worst(yaw, tau)
    items.append(_upper("yaw_moment", value, constraints.yaw_moment_ratio, "m", name, f"|M_z|/F_z, {where}"))

    value, where = _worst(samples.swing_height, tau)
    items.append(
        _range(
            "swing_clearance",
            value,
            (constraints.clearance_min, constraints.clearance_max),
            "m",
            name,
            f"max swing sole height, {where}",
        )
    )
    low, high = tolerances.penetration_window
    window = (tau > low) & (tau < high)
    if np.any(window):
        value, where = _worst(-samples.swing_lowest[window], tau[window])
        items.append(
            _lower(
                "swing_penetration",
                -value,
                -tolerances.penetration,
                "m",
                name,
                f"lowest point of the swing sole box for τ in ({low}, {high}), {where}",
            )
        )

    # Swing sole at impact (τ = 1) and at liftoff (τ = 0).
    machine.kinematics(samples.qpos[-1])
    transform_swing_to_world = machine.transform_site_to_world(swing)
    transform_stance_end = machine.transform_site_to_world(stance)
    rpy_swing = rpy_from_rotation(transform_swing_to_world[:3, :3])
    items.append(
        _upper(
            "impact_height",
            abs(transform_swing_to_world[2, 3]),
            tolerances.ground_height,
            "m",
            name,
            f"z={transform_swing_to_world[2, 3]:.3e} at τ=1",
        )
    )
    items.append(
        _upper(
            "impact_tilt",
            float(np.max(np.abs(rpy_swing[:2]))),
            tolerances.sole_tilt,
            "rad",
            name,
            f"roll={rpy_swing[0]:.2e}, pitch={rpy_swing[1]:.2e}",
        )
    )
    velocity_impact = _sole_velocity(machine, samples.qpos[-1], samples.qvel[-1], swing)
    velocity_liftoff = _sole_velocity(machine, samples.qpos[0], samples.qvel[0], swing)
    items.append(
        _range("impact_vertical_speed", velocity_impact[2], constraints.impact_vertical_speed, "m/s", name)
    )
    items.append(
        _upper(
            "impact_horizontal_speed",
            float(np.hypot(*velocity_impact[:2])),
            constraints.impact_horizontal_speed_max,
            "m/s",
            name,
        )
    )
    items.append(
        _range("liftoff_vertical_speed", velocity_liftoff[2], constraints.liftoff_vertical_speed, "m/s", name)
    )
    items.append(
        _upper(
            "liftoff_horizontal_speed",
            float(np.hypot(*velocity_liftoff[:2])),
            constraints.liftoff_horizontal_speed_max,
            "m/s",
            name,
        )
    )

    step = transform_swing_to_world[:3, 3] - transform_stance_end[:3, 3]
    width = step[1] if swing == "left" else -step[1]
    items.append(
        _upper(
            "step_length",
            abs(step[0] - gait.step_length),
            tolerances.step_geometry,
            "m",
            name,
            f"|Δx − target|: Δx={step[0]:.4f}, target {gait.step_length:.4f}",
        )
    )
    items.append(
        _upper(
            "step_width",
            abs(width - gait.step_width),
            tolerances.step_geometry,
            "m",
            name,
            f"|Δy − target|: y_left − y_right={width:.4f}, target {gait.step_width:.4f}",
        )
    )

    ranges = np.array([joint.range for joint in description.joints])
    distance = np.minimum(samples.joint_positions - ranges[:, 0], ranges[:, 1] - samples.joint_positions)
    value, where = _worst(-distance, tau, names)
    items.append(_lower("joint_range", -value, 0.0, "rad", name, f"min distance to a limit, {where}"))
    velocity_limits = np.array([joint.velocity_limit for joint in description.joints])
    value, where = _worst(np.abs(samples.joint_velocities) / velocity_limits, tau, names)
    items.append(_upper("joint_velocity", value, 1.0, "-", name, f"|q̇|/limit, {where}"))
    for index, (label, limit) in enumerate(
        (
            ("pelvis_roll", constraints.pelvis_roll_max),
            ("pelvis_pitch", constraints.pelvis_pitch_max),
            ("pelvis_yaw", constraints.pelvis_yaw_max),
        )
    ):
        value, where = _worst(np.abs(samples.base_rpy[:, index]), tau)
        items.append(_upper(label, value, limit, "rad", name, where))
    return items


def _resolve_constraints(gait: Gait, constraints: GaitConstraints | None) -> GaitConstraints:
    if constraints is not None:
        return constraints
    if gait.constraints:
        return constraints_from_dict(gait.constraints)
    return GaitConstraints()


def check_gait(
    gait: Gait,
    description: ExoDescription,
    constraints: GaitConstraints | None = None,
    samples: int = 200,
    *,
    tolerances: CheckTolerances | None = None,
) -> GaitCheckReport:
    """Verify ``gait`` on ``description`` with MuJoCo (method and items: module docstring).

    constraints: the limits to check (default: the gait file's ``constraints`` table, which
    must then be valid :class:`GaitConstraints` fields, else the defaults); samples: τ points
    per step (≥ 3, τ = 0 and 1 included). Raises :class:`ConfigError` for a gait whose joints
    or domains do not fit the model.
    """
    if samples < 3:
        raise ConfigError(f"check: samples: expected at least 3, got {samples}")
    if tuple(gait.joint_names) != tuple(description.joint_names):
        raise ConfigError("check: the gait's joints are not the model's (names or order differ)")
    constraints = _resolve_constraints(gait, constraints)
    tolerances = tolerances or CheckTolerances()
    domains = gait.domains
    symmetric = gait.hybrid_form == "symmetric_one_domain"
    for index in range(len(domains) - 1):
        if domains[index + 1].stance != OTHER_SIDE[domains[index].stance]:
            raise ConfigError(
                f"check: domain {domains[index + 1].name!r} must have the other stance foot "
                f"than {domains[index].name!r}"
            )
    if not symmetric and len(domains) > 1 and domains[0].stance == domains[-1].stance:
        raise ConfigError("check: the last domain must hand over to the first one's stance foot")

    machine = _Machine(description)
    names = description.joint_names
    qpos_initial = qpos_from_coordinates(gait.initial_x)
    machine.kinematics(qpos_initial)
    transform_initial_stance = machine.transform_site_to_world(domains[0].stance)

    items: list[CheckItem] = []
    sampled: list[DomainSamples] = []
    transform_stance = transform_initial_stance
    for domain in domains:
        samples_domain = _sample_domain(
            machine, domain, transform_stance, samples, tolerances.finite_difference_step
        )
        sampled.append(samples_domain)
        items += _domain_items(machine, gait, domain, samples_domain, constraints, tolerances)
        machine.kinematics(samples_domain.qpos[-1])
        transform_stance = machine.transform_site_to_world(OTHER_SIDE[domain.stance])

    difference, detail = _state_difference(qpos_initial, sampled[0].qpos[0])
    items.append(_upper("initial_state_qpos", difference, tolerances.state_position, "m|rad", "", detail))
    difference, detail = _velocity_difference(
        qvel_from_coordinates(gait.initial_x, gait.initial_xd), sampled[0].qvel[0], names
    )
    items.append(_upper("initial_state_qvel", difference, tolerances.state_velocity, "m/s|rad/s", "", detail))

    step_shift = np.zeros(2)
    for index, (domain, samples_domain) in enumerate(zip(domains, sampled, strict=True)):
        closing = index == len(domains) - 1
        swing = OTHER_SIDE[domain.stance]
        impact = plastic_impact(
            machine.model, machine.data, samples_domain.qpos[-1], samples_domain.qvel[-1], machine.site[swing]
        )
        items.append(
            _lower(
                "impact_impulse",
                impact.impulse_in_sole[2],
                tolerances.impact_impulse,
                "N·s",
                domain.name,
                "vertical impulse of the ground on the landing sole (sole frame)",
                strict=True,
            )
        )
        qpos_after, qvel_after = samples_domain.qpos[-1].copy(), impact.qvel
        label = "reset"
        if closing:
            label = "periodicity"
            if symmetric:
                qpos_after = mirror_qpos(qpos_after, description)
                qvel_after = mirror_qvel(qvel_after, description)
            machine.kinematics(qpos_after)
            new_stance = machine.transform_site_to_world(domains[0].stance)
            step_shift = transform_initial_stance[:2, 3] - new_stance[:2, 3]
            qpos_after[:2] += step_shift
        target = sampled[(index + 1) % len(domains)]
        difference, detail = _state_difference(qpos_after, target.qpos[0])
        if closing:
            detail += f"; base shifted by ({step_shift[0]:.4f}, {step_shift[1]:.4f}) m"
        items.append(
            _upper(f"{label}_qpos", difference, tolerances.state_position, "m|rad", domain.name, detail)
        )
        difference, detail = _velocity_difference(qvel_after, target.qvel[0], names)
        items.append(
            _upper(f"{label}_qvel", difference, tolerances.state_velocity, "m/s|rad/s", domain.name, detail)
        )

    foot = description.foot(domains[0].stance)
    envelope = cop_envelope(sampled, foot.sole_half_extent_in_foot[:2])
    items.append(
        _upper(
            "cop_envelope",
            envelope.max_fraction,
            1.0,
            "-",
            "",
            "nominal COP as a fraction of the sole's half extents about its centre: "
            f"x {envelope.fraction[0]:.3f} (x in [{envelope.x_range[0] * 1e3:.1f}, "
            f"{envelope.x_range[1] * 1e3:.1f}] mm), y {envelope.fraction[1]:.3f}; "
            "the COP filter's window must contain it",
        )
    )
    return GaitCheckReport(
        items=tuple(items),
        domains=tuple(sampled),
        constraints=constraints,
        tolerances=tolerances,
        joint_names=tuple(names),
        joint_ranges=np.array([joint.range for joint in description.joints]),
        torque_limits=np.array([joint.torque_limit for joint in description.joints]),
        velocity_limits=np.array([joint.velocity_limit for joint in description.joints]),
        cop_centre=foot.position_ankle_in_sole[:2].copy(),
        sole_half_extent=foot.sole_half_extent_in_foot[:2].copy(),
        step_shift=step_shift,
        hybrid_form=gait.hybrid_form,
        model_matches=gait.model_hash == description.content_hash(),
    )


# --------------------------------------------------------------------------- output


def format_report(report: GaitCheckReport) -> str:
    """A plain-text table of the items (name, domain, value, limit, margin, unit, ok)."""
    header = ("item", "domain", "value", "limit", "margin", "unit", "ok")
    rows = [
        (
            item.name,
            item.domain,
            f"{item.value:.4g}",
            f"{item.limit:.4g}",
            f"{item.margin:.3g}",
            item.unit,
            "ok" if item.passed else "FAIL",
        )
        for item in report.items
    ]
    widths = [max(len(row[column]) for row in (header, *rows)) for column in range(len(header))]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(header, widths, strict=True)).rstrip()]
    lines.append("  ".join("-" * width for width in widths))
    for row, item in zip(rows, report.items, strict=True):
        line = "  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
        if not item.passed and item.detail:
            line += f"   ({item.detail})"
        lines.append(line)
    failed = sum(not item.passed for item in report.items)
    verdict = "PASSED" if report.passed else f"FAILED ({failed} of {len(report.items)} items)"
    lines.append("")
    lines.append(
        f"{verdict}; cycle-closing reset shifted the base by "
        f"({report.step_shift[0]:.4f}, {report.step_shift[1]:.4f}) m"
    )
    if not report.model_matches:
        lines.append("note: the gait was made for a different model (content hash differs)")
    return "\n".join(lines)


def plot_gait_check(report: GaitCheckReport, out_dir: str | Path) -> list[Path]:
    """Write PNG figures of the check to ``out_dir``: joints, torques, COP, swing height,
    ground reaction forces. Returns the paths. Uses matplotlib's Agg canvas (no display)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    from exostab.atomic_io import save_figure_atomic

    out_dir = Path(out_dir)
    tau = report.tau
    names = report.joint_names
    paths: list[Path] = []

    def save(figure: Figure, filename: str) -> None:
        paths.append(save_figure_atomic(figure, out_dir / filename, dpi=110))

    figure = Figure(figsize=(11, 12), layout="constrained")
    # One column per leg (model order: left leg first), hip to ankle downwards.
    axes = figure.subplots(6, 2, sharex=True).T.ravel()
    for index, axis in enumerate(axes):
        axis.plot(tau, np.degrees(report.joint_positions[:, index]), color="C0")
        for bound in report.joint_ranges[index]:
            axis.axhline(np.degrees(bound), color="k", linestyle="--", linewidth=0.8)
        axis.set_title(names[index], fontsize=9)
        axis.set_ylabel("deg")
    for axis in axes[5::6]:
        axis.set_xlabel("phase τ")
    figure.suptitle("Joint trajectories (dashed: joint limits)")
    save(figure, "gait_check_joints.png")

    figure = Figure(figsize=(11, 12), layout="constrained")
    axes = figure.subplots(6, 2, sharex=True).T.ravel()
    for index, axis in enumerate(axes):
        axis.plot(tau, report.torques[:, index], color="C1")
        limit = report.torque_limits[index]
        axis.axhline(limit, color="r", linestyle="--", linewidth=0.8)
        axis.axhline(-limit, color="r", linestyle="--", linewidth=0.8)
        axis.set_title(names[index], fontsize=9)
        axis.set_ylabel("N·m")
    for axis in axes[5::6]:
        axis.set_xlabel("phase τ")
    figure.suptitle("Joint torques from MuJoCo inverse dynamics (dashed: limits)")
    save(figure, "gait_check_torques.png")

    figure = Figure(figsize=(5, 8), layout="constrained")
    axis = figure.subplots()
    half = report.sole_half_extent
    axis.add_patch(
        Rectangle((-half[1], -half[0]), 2 * half[1], 2 * half[0], fill=False, color="k", label="sole outline")
    )
    width, length = report.constraints.cop_width, report.constraints.cop_length
    centre = report.cop_centre
    axis.add_patch(
        Rectangle(
            (centre[1] - width / 2, centre[0] - length / 2),
            width,
            length,
            fill=True,
            alpha=0.2,
            color="g",
            label="allowed COP area",
        )
    )
    for samples in report.domains:
        axis.plot(
            samples.cop_in_sole[:, 1],
            samples.cop_in_sole[:, 0],
            marker=".",
            markersize=2,
            label=f"COP ({samples.name})",
        )
    axis.plot(centre[1], centre[0], "k+", label="ankle")
    axis.set_xlabel("y in the stance sole frame [m]")
    axis.set_ylabel("x in the stance sole frame [m] (toe up)")
    axis.set_aspect("equal")
    margin = 0.02
    axis.set_xlim(-half[1] - margin, half[1] + margin)
    axis.set_ylim(-half[0] - margin, half[0] + margin)
    axis.legend(fontsize=8, loc="lower right")
    axis.set_title("Centre of pressure")
    save(figure, "gait_check_cop.png")

    figure = Figure(figsize=(8, 4.5), layout="constrained")
    axis = figure.subplots()
    axis.axhspan(
        report.constraints.clearance_min,
        report.constraints.clearance_max,
        color="g",
        alpha=0.15,
        label="clearance band (max height)",
    )
    axis.axhline(0.0, color="k", linewidth=0.8)
    axis.plot(tau, report.swing_height, label="swing sole origin")
    axis.plot(tau, report._stack("swing_lowest"), linestyle="--", label="lowest point of the sole box")
    axis.set_xlabel("phase τ")
    axis.set_ylabel("height [m]")
    axis.legend(fontsize=8)
    axis.set_title("Swing foot height")
    save(figure, "gait_check_swing_height.png")

    figure = Figure(figsize=(8, 7), layout="constrained")
    top, bottom = figure.subplots(2, 1, sharex=True)
    wrench = report.wrench_in_sole
    for column, label in enumerate(("Fx", "Fy", "Fz")):
        top.plot(tau, wrench[:, column], label=label)
    top.axhline(
        report.constraints.min_normal_force,
        color="r",
        linestyle="--",
        linewidth=0.8,
        label="min normal force",
    )
    top.set_ylabel("N (stance sole frame)")
    top.legend(fontsize=8)
    top.set_title("Ground reaction force on the stance foot")
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.hypot(wrench[:, 0], wrench[:, 1]) / wrench[:, 2]
    bottom.plot(tau, np.where(wrench[:, 2] > 0, ratio, np.nan), label="|F_t| / F_z")
    bottom.axhline(report.constraints.friction_coefficient, color="r", linestyle="--", label="μ")
    bottom.set_xlabel("phase τ")
    bottom.set_ylabel("-")
    bottom.legend(fontsize=8)
    save(figure, "gait_check_ground_reaction.png")
    return paths


__all__ = [
    "CheckItem",
    "CheckTolerances",
    "DomainSamples",
    "GaitCheckReport",
    "ImpactResult",
    "check_gait",
    "format_report",
    "plastic_impact",
    "plot_gait_check",
]
