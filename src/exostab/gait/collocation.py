"""Full-order HZD gait optimisation by direct collocation (what FROST does, in CasADi + IPOPT).

:func:`build_gait_problem` builds the NLP (nothing is solved), :func:`solve_gait_problem` solves
it. Per domain (single support, stance sole flat), with points k = 0 … P−1 at phases τ_k (P = 2N+1
for Hermite–Simpson with N intervals: knots and interval midpoints; P = N+1 for trapezoidal):

decision variables
    x_k, ẋ_k, ẍ_k (18 each, coordinates of :mod:`exostab.gait.dynamics`), torques u_k (12,
    scaled by the torque limits), stance wrench λ_k (6, in the sole frame, scaled by m·g), the
    joint Bezier coefficients α (12 × (M+1)), the post-impact velocity ẋ⁺ and impact impulse Λ.
constraints (named blocks, see :attr:`GaitProblem.blocks`)
    ``dynamics``: M ẍ + h = B u + J_sᵀ λ; ``contact_acceleration``: J_s ẍ + J̇_s ẋ = 0 (the
    holonomic contact is imposed at acceleration level everywhere; its position and velocity
    level at τ = 0 follow from the previous swing target and impact through the reset map);
    ``collocation``: Hermite–Simpson (or trapezoidal) on the base part of (x, ẋ);
    ``outputs``: joint positions, velocities and accelerations = Bezier(α, τ_k) and its
    derivatives (virtual constraints; the joints are exact polynomials, only the base is
    collocated); ``friction``, ``cop``, ``yaw_moment``,
    ``swing_height``; ``swing_target`` (position,
    flat, yaw) at τ = 1; ``clearance`` at τ = ½; ``impact_velocity`` at τ = 1, ``liftoff_velocity``
    at τ = 0; ``impact``: M (ẋ⁺ − ẋ_end) = J_wᵀ Λ, J_w ẋ⁺ = 0, impulse pushing and in the cone;
    ``periodicity``: next domain's start = reset(end) (relabeling and a world shift of one step
    for the symmetric form).
bounds
    joint ranges (minus a margin), joint speed limits, torque limits, pelvis roll/pitch/yaw.
cost
    ∫ ‖u‖² dt (Simpson/trapezoid quadrature) by default, see :data:`~exostab.gait.settings.COSTS`,
    plus ``base_orientation_weight · ∫ ‖rpy‖² dt``.

World placement: the first domain's stance sole is at (0, ∓W/2, 0) (right stance: −), each step
advances by the step length L; feet are yawed by the model's natural toe-out at joint zero.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import casadi as cs
import numpy as np
from scipy.optimize import least_squares

from exostab.errors import ExostabError
from exostab.gait.bezier import bezier, bezier_derivative
from exostab.gait.contact import impact_map
from exostab.gait.dynamics import FloatingBaseDynamics, build_floating_base_dynamics
from exostab.gait.gait_file import Gait, GaitDomain
from exostab.gait.hybrid import Domain, HybridSystem, symmetric_one_domain, two_domain_cycle
from exostab.gait.settings import GaitConstraints, Transcription, backed_off
from exostab.model.description import ExoDescription, quat_to_matrix
from exostab.model.standing import standing_configuration
from exostab.model.symmetry import joint_relabeling

logger = logging.getLogger(__name__)

NX = 18
NJ = 12


# --------------------------------------------------------------------------- variables


class _Variables:
    """Registry of named decision-variable blocks with bounds and initial values."""

    def __init__(self) -> None:
        self.blocks: dict[str, tuple[slice, tuple[int, int]]] = {}
        self.symbols: list[cs.MX] = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.initial: list[np.ndarray] = []
        self.size = 0

    def add(
        self, name: str, shape: tuple[int, int], lower: Any = -np.inf, upper: Any = np.inf, initial: Any = 0.0
    ) -> cs.MX:
        symbol = cs.MX.sym(name, *shape)
        count = shape[0] * shape[1]
        self.blocks[name] = (slice(self.size, self.size + count), shape)
        self.size += count

        def flat(value: Any) -> np.ndarray:
            # Column-major, matching CasADi's vec().
            return np.broadcast_to(np.asarray(value, dtype=float), shape).ravel(order="F").copy()

        self.symbols.append(symbol)
        self.lower.append(flat(lower))
        self.upper.append(flat(upper))
        self.initial.append(flat(initial))
        return symbol

    def set_initial(self, name: str, value: np.ndarray) -> None:
        index = list(self.blocks).index(name)
        shape = self.blocks[name][1]
        self.initial[index] = np.broadcast_to(np.asarray(value, dtype=float), shape).ravel(order="F").copy()


class _Constraints:
    """Registry of named constraint blocks g with bounds."""

    def __init__(self) -> None:
        self.blocks: dict[str, list[slice]] = {}
        self.expressions: list[cs.MX] = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.size = 0

    def add(self, name: str, expression: cs.MX, lower: Any = 0.0, upper: Any = 0.0) -> None:
        expression = cs.vec(expression)
        count = expression.shape[0]
        self.blocks.setdefault(name, []).append(slice(self.size, self.size + count))
        self.size += count
        self.expressions.append(expression)
        self.lower.append(np.broadcast_to(np.asarray(lower, dtype=float), (count,)).copy())
        self.upper.append(np.broadcast_to(np.asarray(upper, dtype=float), (count,)).copy())


# --------------------------------------------------------------------------- problem


@dataclass
class GaitProblem:
    """A built (unsolved) gait NLP.

    nlp: CasADi ``{"x", "f", "g"}``; lbx/ubx/lbg/ubg/x0: bounds and initial guess;
    variable_blocks: name → (slice, shape) into the decision vector (column-major);
    blocks: name → slices into g; tau: (P,) phases of the points; parameters: values of the NLP
    parameters (step length [m], step width [m], step duration [s]); build_time in [s].
    """

    description: ExoDescription
    constraints: GaitConstraints
    transcription: Transcription
    system: HybridSystem
    dynamics: FloatingBaseDynamics
    nlp: dict[str, cs.MX]
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    x0: np.ndarray
    variable_blocks: dict[str, tuple[slice, tuple[int, int]]]
    blocks: dict[str, list[slice]]
    tau: np.ndarray
    torque_scale: np.ndarray
    force_scale: float
    parameters: np.ndarray
    build_time: float
    foot_yaw: dict[str, float] = field(default_factory=dict)

    def unpack(self, z: np.ndarray) -> dict[str, np.ndarray]:
        """Decision vector → named arrays (unscaled: torques in [N·m], wrenches in [N, N·m])."""
        values = {}
        for name, (span, shape) in self.variable_blocks.items():
            values[name] = np.asarray(z[span]).reshape(shape, order="F")
        for name in list(values):
            if name.endswith("/U"):
                values[name] = values[name] * self.torque_scale[:, None]
            elif name.endswith("/LAMBDA") or name.endswith("/IMPULSE"):
                values[name] = values[name] * self.force_scale
        return values

    def constraint_violation(self, g: np.ndarray) -> dict[str, float]:
        """Largest bound violation of each constraint block for constraint values ``g``."""
        violation = np.maximum(self.lbg - g, 0.0) + np.maximum(g - self.ubg, 0.0)
        return {
            name: float(max(violation[s].max(initial=0.0) for s in spans))
            for name, spans in self.blocks.items()
        }


def _natural_foot_yaw(description: ExoDescription) -> dict[str, float]:
    yaw = {}
    for foot in description.feet:
        rotation = description.transform_body_to_root_at_zero(foot.body)[:3, :3]
        yaw[foot.side] = float(np.arctan2(rotation[1, 0], rotation[0, 0]))
    return yaw


def _phases(transcription: Transcription) -> np.ndarray:
    points = (
        2 * transcription.intervals + 1
        if transcription.collocation == "hermite_simpson"
        else transcription.intervals + 1
    )
    return np.linspace(0.0, 1.0, points)


def _quadrature_weights(transcription: Transcription, duration: float) -> np.ndarray:
    tau = _phases(transcription)
    h = duration / transcription.intervals
    weights = np.zeros(tau.size)
    if transcription.collocation == "hermite_simpson":
        for i in range(transcription.intervals):
            weights[2 * i] += h / 6
            weights[2 * i + 1] += 4 * h / 6
            weights[2 * i + 2] += h / 6
    else:
        for i in range(transcription.intervals):
            weights[i] += h / 2
            weights[i + 1] += h / 2
    return weights


def _basis_matrices(degree: int, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M+1, P) matrices B, B', B'' with ``Bezier(α, τ_k) = (α @ B)[:, k]`` and likewise for the
    first and second derivatives with respect to τ."""
    identity = np.eye(degree + 1)
    return tuple(
        np.array(
            [bezier_derivative(identity, t, order=order) if order else bezier(identity, t) for t in tau]
        ).T
        for order in range(3)
    )


def _stance_position(domain_index: int, stance: str, constraints: GaitConstraints) -> np.ndarray:
    side = -1.0 if stance == "right" else 1.0
    return np.array([domain_index * constraints.step_length, side * constraints.step_width / 2, 0.0])


def _pose_residual(dynamics: FloatingBaseDynamics, side: str, x: Any, position: np.ndarray, yaw: float):
    """Sole at ``position`` [m], flat, heading ``yaw`` [rad]: 6 residuals (CasADi or NumPy)."""
    p = dynamics.sole_position[side](x)
    r = dynamics.sole_rotation[side](x)
    return cs.vertcat(p - position, r[2, 0], r[2, 1], r[1, 0] * np.cos(yaw) - r[0, 0] * np.sin(yaw))


def _point_function(
    dynamics: FloatingBaseDynamics,
    domain: Domain,
    constraints: GaitConstraints,
    force_scale: float,
    torque_scale: np.ndarray,
) -> cs.Function:
    """Per-point constraints: dynamics (18), contact acceleration (6), friction (2), COP (4),
    yaw moment (2), swing height (1), swing sole velocity (3, world)."""
    x, xd, xdd = cs.SX.sym("x", NX), cs.SX.sym("xd", NX), cs.SX.sym("xdd", NX)
    u_scaled, lam_scaled = cs.SX.sym("u", NJ), cs.SX.sym("lam", 6)
    u, lam = u_scaled * torque_scale, lam_scaled * force_scale
    stance, swing = domain.stance, domain.swing
    jacobian = dynamics.contact_jacobian[stance](x)
    dynamics_residual = (
        dynamics.mass_matrix(x) @ xdd + dynamics.bias(x, xd) - dynamics.actuation @ u - jacobian.T @ lam
    ) / force_scale
    contact_acceleration = jacobian @ xdd + dynamics.contact_drift[stance](x, xd)
    force, moment = lam[:3], lam[3:]
    mu = constraints.friction_coefficient
    friction = cs.vertcat(force[2], (force[0] ** 2 + force[1] ** 2 - mu**2 * force[2] ** 2) / force_scale)
    foot = dynamics.description.foot(stance)
    centre = foot.position_ankle_in_sole
    half_length, half_width = constraints.cop_length / 2, constraints.cop_width / 2
    # COP = (−My/Fz, Mx/Fz) inside the rectangle, multiplied through by Fz > 0.
    cop = cs.vertcat(
        -moment[1] - (centre[0] + half_length) * force[2],
        moment[1] + (centre[0] - half_length) * force[2],
        moment[0] - (centre[1] + half_width) * force[2],
        -moment[0] + (centre[1] - half_width) * force[2],
    )
    yaw_moment = cs.vertcat(
        moment[2] - constraints.yaw_moment_ratio * force[2],
        -moment[2] - constraints.yaw_moment_ratio * force[2],
    )
    swing_position = dynamics.sole_position[swing](x)
    swing_velocity = cs.jtimes(swing_position, x, xd)
    outputs = cs.vertcat(
        dynamics_residual,
        contact_acceleration,
        friction,
        cop / force_scale,
        yaw_moment / force_scale,
        swing_position[2],
        swing_velocity,
    )
    return cs.Function(f"point_{domain.name}", [x, xd, xdd, u_scaled, lam_scaled], [outputs], {"cse": True})


def build_gait_problem(
    description: ExoDescription,
    constraints: GaitConstraints | None = None,
    transcription: Transcription | None = None,
    warm_start: Gait | None = None,
    dynamics: FloatingBaseDynamics | None = None,
) -> GaitProblem:
    """Build the collocation NLP of a periodic walking gait (see the module docstring).

    warm_start: an existing gait (same model and hybrid form) whose node trajectories seed the
    initial guess; otherwise a kinematic guess is solved.
    """
    start = time.perf_counter()
    nominal = constraints or GaitConstraints()
    transcription = transcription or Transcription()
    # Tightened limits at the points, so the nominal ones hold between them too.
    constraints = backed_off(nominal, transcription.constraint_backoff)
    keep = 1.0 - transcription.constraint_backoff
    dynamics = dynamics or build_floating_base_dynamics(description)
    system = (
        symmetric_one_domain() if transcription.hybrid_form == "symmetric_one_domain" else two_domain_cycle()
    )
    tau = _phases(transcription)
    points = tau.size
    # Step length, width and duration are NLP parameters: a solver built once can re-solve for
    # new targets (see GaitSolver) without rebuilding or re-deriving anything.
    targets = cs.MX.sym("targets", 3)
    step_length, step_width, duration = targets[0], targets[1], targets[2]
    weights = cs.DM(_quadrature_weights(transcription, 1.0)) * duration
    foot_yaw = _natural_foot_yaw(description)
    torque_scale = np.array([joint.torque_limit for joint in description.joints])
    force_scale = description.total_mass * description.gravity
    joints = description.joints
    margin = constraints.joint_range_margin
    lower_x = np.concatenate(
        [
            [-np.inf] * 3,
            [-constraints.pelvis_roll_max, -constraints.pelvis_pitch_max, -constraints.pelvis_yaw_max],
            [j.range[0] + margin for j in joints],
        ]
    )
    upper_x = np.concatenate(
        [
            [np.inf] * 3,
            [constraints.pelvis_roll_max, constraints.pelvis_pitch_max, constraints.pelvis_yaw_max],
            [j.range[1] - margin for j in joints],
        ]
    )
    speed = np.concatenate([[np.inf] * 6, [keep * j.velocity_limit for j in joints]])

    variables = _Variables()
    g = _Constraints()
    domains = system.domains
    n_domains = len(domains)
    handles = []
    for d, domain in enumerate(domains):
        prefix = domain.name
        X = variables.add(f"{prefix}/X", (NX, points), lower_x[:, None], upper_x[:, None])
        XD = variables.add(f"{prefix}/XD", (NX, points), -speed[:, None], speed[:, None])
        XDD = variables.add(f"{prefix}/XDD", (NX, points))
        U = variables.add(f"{prefix}/U", (NJ, points), -keep, keep)
        LAM = variables.add(f"{prefix}/LAMBDA", (6, points))
        ALPHA = variables.add(
            f"{prefix}/ALPHA", (NJ, transcription.bezier_degree + 1), lower_x[6:, None], upper_x[6:, None]
        )
        XD_PLUS = variables.add(f"{prefix}/XD_PLUS", (NX, 1), -speed[:, None] * 2, speed[:, None] * 2)
        IMPULSE = variables.add(f"{prefix}/IMPULSE", (6, 1))
        handles.append((X, XD, XDD, U, LAM, ALPHA, XD_PLUS, IMPULSE))

        point = _point_function(dynamics, domain, constraints, force_scale, torque_scale).map(
            points, "unroll"
        )
        values = point(X, XD, XDD, U, LAM)
        g.add("dynamics", values[0:18, :])
        g.add("contact_acceleration", values[18:24, :])
        g.add("friction", values[24, :], constraints.min_normal_force, np.inf)
        g.add("friction", values[25, :], -np.inf, 0.0)
        g.add("cop", values[26:30, :], -np.inf, 0.0)
        g.add("yaw_moment", values[30:32, :], -np.inf, 0.0)
        interior = slice(1, points - 1)
        g.add("swing_height", values[32, interior], 0.0, constraints.clearance_max)
        g.add("clearance", values[32, points // 2], constraints.clearance_min, constraints.clearance_max)
        swing_velocity_end, swing_velocity_start = values[33:36, -1], values[33:36, 0]
        g.add("impact_velocity", swing_velocity_end[2], *constraints.impact_vertical_speed)
        g.add(
            "impact_velocity",
            swing_velocity_end[0] ** 2 + swing_velocity_end[1] ** 2,
            -np.inf,
            constraints.impact_horizontal_speed_max**2,
        )
        g.add("liftoff_velocity", swing_velocity_start[2], *constraints.liftoff_vertical_speed)
        g.add(
            "liftoff_velocity",
            swing_velocity_start[0] ** 2 + swing_velocity_start[1] ** 2,
            -np.inf,
            constraints.liftoff_horizontal_speed_max**2,
        )

        # Virtual constraints: the joints follow the Bezier polynomials of the phase. Written as
        # products with constant basis matrices: few MX nodes, so fast derivatives.
        basis = _basis_matrices(transcription.bezier_degree, tau)
        g.add("outputs", X[6:, :] - ALPHA @ basis[0])
        g.add("outputs", XD[6:, :] - ALPHA @ basis[1] / duration)
        g.add("outputs", XDD[6:, :] - ALPHA @ basis[2] / duration**2)

        # The joints are exact polynomials (outputs above, with their derivatives); only the
        # floating base is integrated by collocation, driven by the contact constraint.
        h = duration / transcription.intervals
        if transcription.collocation == "hermite_simpson":
            a = list(range(0, points - 1, 2))
            m = list(range(1, points, 2))
            b = list(range(2, points, 2))
            g.add("collocation", X[:6, b] - X[:6, a] - h / 6 * (XD[:6, a] + 4 * XD[:6, m] + XD[:6, b]))
            g.add("collocation", XD[:6, b] - XD[:6, a] - h / 6 * (XDD[:6, a] + 4 * XDD[:6, m] + XDD[:6, b]))
            g.add("collocation", X[:6, m] - (X[:6, a] + X[:6, b]) / 2 - h / 8 * (XD[:6, a] - XD[:6, b]))
            g.add("collocation", XD[:6, m] - (XD[:6, a] + XD[:6, b]) / 2 - h / 8 * (XDD[:6, a] - XDD[:6, b]))
        else:
            a, b = list(range(points - 1)), list(range(1, points))
            g.add("collocation", X[:6, b] - X[:6, a] - h / 2 * (XD[:6, a] + XD[:6, b]))
            g.add("collocation", XD[:6, b] - XD[:6, a] - h / 2 * (XDD[:6, a] + XDD[:6, b]))

        # The stance sole's pose and rest at τ = 0 are not imposed: they follow from the previous
        # domain's swing target and impact through the reset map, and imposing them again would
        # make the constraint Jacobian rank-deficient.
        side = -1.0 if domain.swing == "right" else 1.0
        swing_target = cs.vertcat((d + 1) * step_length, side * step_width / 2, 0.0)
        g.add(
            "swing_target",
            _pose_residual(dynamics, domain.swing, X[:, -1], swing_target, foot_yaw[domain.swing]),
        )

        # Plastic impact of the swing sole at the end of the domain.
        jacobian_swing = dynamics.contact_jacobian[domain.swing](X[:, -1])
        impulse = IMPULSE * force_scale
        g.add(
            "impact",
            (dynamics.mass_matrix(X[:, -1]) @ (XD_PLUS - XD[:, -1]) - jacobian_swing.T @ impulse)
            / force_scale,
        )
        g.add("impact", jacobian_swing @ XD_PLUS)
        mu = constraints.friction_coefficient
        g.add("impact", IMPULSE[2], 0.0, np.inf)
        g.add("impact", IMPULSE[0] ** 2 + IMPULSE[1] ** 2 - mu**2 * IMPULSE[2] ** 2, -np.inf, 0.0)

    # Periodicity through the reset maps.
    permutation, signs = joint_relabeling(description)
    mirror = np.zeros((NX, NX))
    base_signs = [1.0, -1.0, 1.0, -1.0, 1.0, -1.0]
    for i, s in enumerate(base_signs):
        mirror[i, i] = s
    for i in range(NJ):
        mirror[6 + i, 6 + permutation[i]] = signs[i]
    for d in range(n_domains):
        X_end, XD_plus = handles[d][0][:, -1], handles[d][6]
        following = (d + 1) % n_domains
        X_next, XD_next = handles[following][0][:, 0], handles[following][1][:, 0]
        shift = cs.MX.zeros(NX)
        if following == 0:  # closing the cycle: the world moves on by n_domains steps
            shift[0] = n_domains * step_length
        if system.relabel_after_last and d == n_domains - 1:
            g.add("periodicity", X_next - (mirror @ X_end - shift))
            g.add("periodicity", XD_next - mirror @ XD_plus)
        else:
            g.add("periodicity", X_next - (X_end - shift))
            g.add("periodicity", XD_next - XD_plus)

    # Cost.
    cost = 0
    for handle in handles:
        X, U, XDD = handle[0], handle[3], handle[2]
        if transcription.cost == "torque_squared":
            integrand = cs.sum1((U * torque_scale[:, None]) ** 2)
        elif transcription.cost == "normalized_torque_squared":
            integrand = cs.sum1(U**2)
        else:
            integrand = cs.sum1(XDD[6:, :] ** 2)
        integrand = integrand + transcription.base_orientation_weight * cs.sum1(X[3:6, :] ** 2)
        cost = cost + integrand @ weights

    problem = GaitProblem(
        description=description,
        constraints=nominal,
        transcription=transcription,
        system=system,
        dynamics=dynamics,
        nlp={
            "p": targets,
            "x": cs.vertcat(*[cs.vec(s) for s in variables.symbols]),
            "f": cost,
            "g": cs.vertcat(*g.expressions),
        },
        lbx=np.concatenate(variables.lower),
        ubx=np.concatenate(variables.upper),
        lbg=np.concatenate(g.lower),
        ubg=np.concatenate(g.upper),
        x0=np.concatenate(variables.initial),
        variable_blocks=variables.blocks,
        blocks=g.blocks,
        tau=tau,
        torque_scale=torque_scale,
        force_scale=force_scale,
        parameters=np.array([nominal.step_length, nominal.step_width, nominal.step_duration]),
        build_time=0.0,
        foot_yaw=foot_yaw,
    )
    guess = _initial_guess(problem, warm_start)
    for name, value in guess.items():
        variables.set_initial(name, value)
    problem.x0 = np.clip(np.concatenate(variables.initial), problem.lbx, problem.ubx)
    problem.build_time = time.perf_counter() - start
    logger.info(
        "gait NLP built: %d variables, %d constraints in %.1f s",
        problem.x0.size,
        problem.lbg.size,
        problem.build_time,
    )
    return problem


# --------------------------------------------------------------------------- initial guess


def _kinematic_guess(problem: GaitProblem, domain_index: int) -> np.ndarray:
    """(18, P) configurations tracking a simple walking pattern, by least squares on the
    kinematics: stance sole fixed, swing sole on an arc, pelvis upright, COM following a
    linear-inverted-pendulum profile between the feet."""
    description, constraints, dynamics = problem.description, problem.constraints, problem.dynamics
    domain = problem.system.domains[domain_index]
    stance_position = _stance_position(domain_index, domain.stance, constraints)
    start_swing = _stance_position(domain_index - 1, domain.swing, constraints)
    end_swing = _stance_position(domain_index + 1, domain.swing, constraints)
    foot = description.foot(domain.stance)
    ankle = foot.position_ankle_in_sole
    yaw = problem.foot_yaw
    rotation_stance = quat_to_matrix([np.cos(yaw[domain.stance] / 2), 0, 0, np.sin(yaw[domain.stance] / 2)])
    ankle_world = stance_position + rotation_stance @ ankle
    omega = np.sqrt(description.gravity / 0.8)
    half = omega * constraints.step_duration / 2

    x_sym = cs.SX.sym("x", NX)
    target_sym = cs.SX.sym("target", 3 + 2 + 1)  # swing position, COM xy, pelvis height
    residual = cs.vertcat(
        _pose_residual(dynamics, domain.stance, x_sym, stance_position, yaw[domain.stance]),
        _pose_residual(dynamics, domain.swing, x_sym, np.zeros(3), yaw[domain.swing])
        + cs.vertcat(-target_sym[:3], 0, 0, 0),
        x_sym[3:6],
        dynamics.com(x_sym)[:2] - target_sym[3:5],
        0.1 * (x_sym[2] - target_sym[5]),
    )
    residual_fun = cs.Function("guess", [x_sym, target_sym], [residual, cs.jacobian(residual, x_sym)])
    standing = standing_configuration(description).qpos
    x = np.concatenate([standing[:3], np.zeros(3), standing[7:]])
    x[0] = stance_position[0]
    configurations = []
    for tau in problem.tau:
        swing = start_swing + (end_swing - start_swing) * (1 - np.cos(np.pi * tau)) / 2
        swing[2] = 1.2 * constraints.clearance_min * np.sin(np.pi * tau)
        com_x = ankle_world[0] + constraints.step_length / 2 * np.sinh(
            omega * constraints.step_duration * (tau - 0.5)
        ) / np.sinh(half)
        lateral = -ankle_world[1] / np.cosh(half)
        com_y = ankle_world[1] + lateral * np.cosh(omega * constraints.step_duration * (tau - 0.5))
        target = np.concatenate([swing, [com_x, com_y], [standing[2] - 0.03]])

        def fun(z, target=target):
            return np.array(residual_fun(z, target)[0]).ravel()

        def jac(z, target=target):
            return np.array(residual_fun(z, target)[1])

        lower, upper = problem.lbx[:NX].copy(), problem.ubx[:NX].copy()
        x = least_squares(fun, np.clip(x, lower + 1e-6, upper - 1e-6), jac=jac, bounds=(lower, upper)).x
        configurations.append(x.copy())
    return np.array(configurations).T


def _initial_guess(problem: GaitProblem, warm_start: Gait | None) -> dict[str, np.ndarray]:
    """Initial values of every variable block: from ``warm_start``'s nodes when given, else
    from the kinematic guess with velocities by finite differences and torques/wrenches by
    static-contact inverse dynamics."""
    guess: dict[str, np.ndarray] = {}
    dynamics = problem.dynamics
    duration = problem.constraints.step_duration
    tau = problem.tau
    degree = problem.transcription.bezier_degree
    for d, domain in enumerate(problem.system.domains):
        prefix = domain.name
        warm = None
        if warm_start is not None:
            warm = _warm_nodes(warm_start, d, tau, problem.torque_scale, problem.force_scale)
        if warm is not None:
            guess.update({f"{prefix}/{name}": value for name, value in warm.items()})
            if warm_start.domains[d].degree == degree:
                guess[f"{prefix}/ALPHA"] = warm_start.domains[d].joint_coefficients
            else:
                guess[f"{prefix}/ALPHA"] = _fit_bezier(tau, warm["X"][6:, :], degree)
            continue
        X = _kinematic_guess(problem, d)
        XD = np.gradient(X, tau * duration, axis=1, edge_order=2)
        XDD = np.gradient(XD, tau * duration, axis=1, edge_order=2)
        U = np.zeros((NJ, tau.size))
        LAM = np.zeros((6, tau.size))
        for k in range(tau.size):
            mass = np.array(dynamics.mass_matrix(X[:, k]))
            bias = np.array(dynamics.bias(X[:, k], XD[:, k])).ravel()
            jacobian = np.array(dynamics.contact_jacobian[domain.stance](X[:, k]))
            solution = np.linalg.lstsq(
                np.hstack([dynamics.actuation, jacobian.T]), mass @ XDD[:, k] + bias, rcond=None
            )[0]
            U[:, k], LAM[:, k] = solution[:NJ], solution[NJ:]
        impact = impact_map(dynamics, X[:, -1], XD[:, -1], domain.swing)
        guess[f"{prefix}/X"] = X
        guess[f"{prefix}/XD"] = XD
        guess[f"{prefix}/XDD"] = XDD
        guess[f"{prefix}/U"] = U / problem.torque_scale[:, None]
        guess[f"{prefix}/LAMBDA"] = LAM / problem.force_scale
        guess[f"{prefix}/ALPHA"] = _fit_bezier(tau, X[6:, :], degree)
        guess[f"{prefix}/XD_PLUS"] = impact.xd_post[:, None]
        guess[f"{prefix}/IMPULSE"] = impact.impulse[:, None] / problem.force_scale
    return guess


WARM_START_NODES = ("tau", "domain", "x", "xd", "xdd", "torque", "wrench", "impact_impulse", "xd_post_impact")


def _warm_nodes(
    gait: Gait, domain_index: int, tau: np.ndarray, torque_scale: np.ndarray, force_scale: float
) -> dict[str, np.ndarray] | None:
    """Variable blocks of domain ``domain_index`` from a previous gait's nodes, resampled at
    ``tau`` (scaled like the decision variables); None if the gait lacks some node array."""
    if any(name not in gait.nodes for name in WARM_START_NODES):
        return None
    selected = gait.nodes["domain"] == domain_index
    if not np.any(selected):
        return None
    old_tau = gait.nodes["tau"][selected]

    def resample(name: str) -> np.ndarray:
        old = np.atleast_2d(gait.nodes[name][selected])
        return np.array([np.interp(tau, old_tau, old[:, i]) for i in range(old.shape[1])])

    return {
        "X": resample("x"),
        "XD": resample("xd"),
        "XDD": resample("xdd"),
        "U": resample("torque") / torque_scale[:, None],
        "LAMBDA": resample("wrench") / force_scale,
        "XD_PLUS": gait.nodes["xd_post_impact"][domain_index][:, None],
        "IMPULSE": gait.nodes["impact_impulse"][domain_index][:, None] / force_scale,
    }


# --------------------------------------------------------------------------- solving


@dataclass(frozen=True)
class GaitResult:
    """Outcome of :func:`solve_gait_problem`.

    status: IPOPT's return status; success: IPOPT converged; iterations; cost in the cost's
    units (∫‖u‖² dt in [N²·m²·s] by default); max_violation: largest constraint violation;
    violations: per block; build_time (problem + solver creation), solve_time in [s]; gait: the
    result as a :class:`Gait`; z, lam_x, lam_g: primal and dual solution (for warm starts).
    """

    status: str
    success: bool
    iterations: int
    cost: float
    max_violation: float
    violations: dict[str, float]
    build_time: float
    solve_time: float
    gait: Gait
    z: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    lam_x: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    lam_g: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))


def _fit_bezier(tau: np.ndarray, values: np.ndarray, degree: int) -> np.ndarray:
    from math import comb

    basis = np.array(
        [[comb(degree, k) * t**k * (1 - t) ** (degree - k) for k in range(degree + 1)] for t in tau]
    )
    return np.linalg.lstsq(basis, values.T, rcond=None)[0].T


class GaitSolver:
    """IPOPT (MUMPS) for one built :class:`GaitProblem`, reusable: re-solve for new step
    targets (the NLP parameters) and warm-start from a previous result's primal and dual values
    without rebuilding the problem or re-deriving its Jacobians and Hessian.

    creation_time: seconds spent creating the CasADi solver (derivative generation).
    """

    def __init__(self, problem: GaitProblem) -> None:
        self.problem = problem
        self._solvers: dict[bool, Any] = {}
        self.creation_time = 0.0
        self._solver(warm=False)

    def _solver(self, warm: bool) -> Any:
        if warm not in self._solvers:
            transcription = self.problem.transcription
            options = {
                "ipopt.max_iter": transcription.max_iterations,
                "ipopt.tol": transcription.tolerance,
                "ipopt.constr_viol_tol": 1e-6,
                "ipopt.print_level": transcription.print_level,
                "ipopt.linear_solver": "mumps",
                "ipopt.hessian_approximation": transcription.hessian,
                "ipopt.mu_strategy": "adaptive",
                "print_time": False,
                "expand": transcription.expand,
            }
            if transcription.print_level == 0:
                options["ipopt.sb"] = "yes"
            if warm:
                # Start close to the previous optimum: small barrier, multipliers reused.
                options.update(
                    {
                        "ipopt.warm_start_init_point": "yes",
                        "ipopt.mu_init": 1e-6,
                        "ipopt.warm_start_bound_push": 1e-8,
                        "ipopt.warm_start_mult_bound_push": 1e-8,
                        "ipopt.mu_strategy": "monotone",
                    }
                )
            start = time.perf_counter()
            self._solvers[warm] = cs.nlpsol("gait", "ipopt", self.problem.nlp, options)
            self.creation_time += time.perf_counter() - start
        return self._solvers[warm]

    def solve(
        self,
        step_length: float | None = None,
        step_width: float | None = None,
        step_duration: float | None = None,
        warm: GaitResult | None = None,
        provenance: dict[str, Any] | None = None,
    ) -> GaitResult:
        """Solve for the given targets ([m], [m], [s]; None keeps the problem's), from the
        problem's initial guess or, with ``warm``, from that result's primal and dual solution."""
        problem = self.problem
        parameters = problem.parameters.copy()
        for index, value in enumerate((step_length, step_width, step_duration)):
            if value is not None:
                parameters[index] = value
        solver = self._solver(warm=warm is not None)
        arguments = {
            "x0": problem.x0,
            "p": parameters,
            "lbx": problem.lbx,
            "ubx": problem.ubx,
            "lbg": problem.lbg,
            "ubg": problem.ubg,
        }
        if warm is not None:
            arguments.update({"x0": warm.z, "lam_x0": warm.lam_x, "lam_g0": warm.lam_g})
        start = time.perf_counter()
        solution = solver(**arguments)
        solve_time = time.perf_counter() - start
        stats = solver.stats()
        z = np.array(solution["x"]).ravel()
        g = np.array(solution["g"]).ravel()
        violations = problem.constraint_violation(g)
        violations["variable_bounds"] = float(
            np.max(np.maximum(problem.lbx - z, 0) + np.maximum(z - problem.ubx, 0))
        )
        max_violation = max(violations.values())
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False))
        iterations = int(stats.get("iter_count", -1))
        cost = float(solution["f"])
        build_time = problem.build_time + self.creation_time
        solver_record = {
            "name": "ipopt (mumps)",
            "status": status,
            "success": success,
            "iterations": iterations,
            "cost": cost,
            "cost_kind": problem.transcription.cost,
            "max_violation": max_violation,
            "build_time_s": build_time,
            "solve_time_s": solve_time,
            "warm_started": warm is not None,
        }
        targets = dataclasses.replace(
            problem.constraints,
            step_length=float(parameters[0]),
            step_width=float(parameters[1]),
            step_duration=float(parameters[2]),
        )
        gait = _gait_from_solution(problem, problem.unpack(z), solver_record, provenance or {}, targets)
        return GaitResult(
            status=status,
            success=success,
            iterations=iterations,
            cost=cost,
            max_violation=max_violation,
            violations=violations,
            build_time=build_time,
            solve_time=solve_time,
            gait=gait,
            z=z,
            lam_x=np.array(solution["lam_x"]).ravel(),
            lam_g=np.array(solution["lam_g"]).ravel(),
        )


def solve_gait_problem(problem: GaitProblem, provenance: dict[str, Any] | None = None) -> GaitResult:
    """Solve ``problem`` once with IPOPT (MUMPS) from its initial guess; IPOPT's iteration log
    goes to stdout when the transcription's print_level > 0."""
    return GaitSolver(problem).solve(provenance=provenance)


def _gait_from_solution(
    problem: GaitProblem,
    values: dict[str, np.ndarray],
    solver: dict[str, Any],
    provenance: dict[str, Any],
    targets: GaitConstraints,
) -> Gait:
    description, transcription = problem.description, problem.transcription
    domains, node_tau, node_domain, node_x, node_xd, node_u, node_lam = [], [], [], [], [], [], []
    node_xdd = []
    impulses, post_impact = [], []
    for d, domain in enumerate(problem.system.domains):
        X = values[f"{domain.name}/X"]
        domains.append(
            GaitDomain(
                name=domain.name,
                stance=domain.stance,
                step_duration=targets.step_duration,
                joint_coefficients=values[f"{domain.name}/ALPHA"],
                base_coefficients=_fit_bezier(problem.tau, X[:6, :], transcription.bezier_degree),
            )
        )
        node_tau.append(problem.tau)
        node_domain.append(np.full(problem.tau.size, d))
        node_x.append(X.T)
        node_xd.append(values[f"{domain.name}/XD"].T)
        node_xdd.append(values[f"{domain.name}/XDD"].T)
        node_u.append(values[f"{domain.name}/U"].T)
        node_lam.append(values[f"{domain.name}/LAMBDA"].T)
        impulses.append(values[f"{domain.name}/IMPULSE"].ravel())
        post_impact.append(values[f"{domain.name}/XD_PLUS"].ravel())
    first = problem.system.domains[0].name
    return Gait(
        model_name=description.name,
        model_hash=description.content_hash(),
        joint_names=description.joint_names,
        hybrid_form=transcription.hybrid_form,
        domains=tuple(domains),
        initial_x=values[f"{first}/X"][:, 0].copy(),
        initial_xd=values[f"{first}/XD"][:, 0].copy(),
        step_length=targets.step_length,
        step_width=targets.step_width,
        constraints={k: list(v) if isinstance(v, tuple) else v for k, v in asdict(targets).items()},
        solver={**solver, "transcription": asdict(transcription)},
        provenance=provenance,
        nodes={
            "tau": np.concatenate(node_tau),
            "domain": np.concatenate(node_domain),
            "x": np.concatenate(node_x),
            "xd": np.concatenate(node_xd),
            "xdd": np.concatenate(node_xdd),
            "torque": np.concatenate(node_u),
            "wrench": np.concatenate(node_lam),
            "impact_impulse": np.array(impulses),
            "xd_post_impact": np.array(post_impact),
        },
    )


def optimize_gait(
    description: ExoDescription,
    constraints: GaitConstraints | None = None,
    transcription: Transcription | None = None,
    warm_start: Gait | None = None,
    provenance: dict[str, Any] | None = None,
) -> GaitResult:
    """Build and solve in one call; raises :class:`ExostabError` if the hybrid forms differ."""
    transcription = transcription or Transcription()
    if warm_start is not None and warm_start.hybrid_form != transcription.hybrid_form:
        raise ExostabError(
            f"warm start: gait has hybrid form {warm_start.hybrid_form}, the problem "
            f"{transcription.hybrid_form}"
        )
    problem = build_gait_problem(description, constraints, transcription, warm_start)
    return solve_gait_problem(problem, provenance)


__all__ = [
    "GaitProblem",
    "GaitResult",
    "GaitSolver",
    "build_gait_problem",
    "optimize_gait",
    "solve_gait_problem",
]
