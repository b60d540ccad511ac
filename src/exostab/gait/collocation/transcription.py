"""The transcription: phases, quadrature, Bezier basis matrices, the per-point constraint
function and :func:`build_gait_problem`, which assembles the NLP (nothing is solved)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Any

import casadi as cs
import numpy as np

from exostab.gait.bezier import bezier, bezier_derivative
from exostab.gait.collocation.geometry import natural_foot_yaw, pose_residual
from exostab.gait.collocation.initial_guess import initial_guess
from exostab.gait.collocation.problem import NJ, NX, GaitProblem, PointBlock
from exostab.gait.collocation.registries import ConstraintRegistry, VariableRegistry
from exostab.gait.dynamics import FloatingBaseDynamics, build_floating_base_dynamics
from exostab.gait.gait_file import Gait
from exostab.gait.hybrid import Domain, symmetric_one_domain, two_domain_cycle
from exostab.gait.settings import GaitConstraints, Transcription, backed_off, cop_centre_in_sole
from exostab.model.description import ExoDescription
from exostab.model.symmetry import coordinate_mirror

logger = logging.getLogger(__name__)


def phases(transcription: Transcription) -> np.ndarray:
    points = (
        2 * transcription.intervals + 1
        if transcription.collocation == "hermite_simpson"
        else transcription.intervals + 1
    )
    return np.linspace(0.0, 1.0, points)


def quadrature_weights(transcription: Transcription, duration: float) -> np.ndarray:
    tau = phases(transcription)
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


def basis_matrices(degree: int, tau: np.ndarray) -> tuple[np.ndarray, ...]:
    """(M+1, P) matrices of the Bezier basis and its first three τ-derivatives at ``tau``:
    ``Bezier(α, τ_k) = (α @ B[0])[:, k]``, and ``(α @ B[n])[:, k]`` is the n-th derivative."""
    identity = np.eye(degree + 1)
    return tuple(
        np.array(
            [bezier_derivative(identity, t, order=order) if order else bezier(identity, t) for t in tau]
        ).T
        for order in range(4)
    )


POINT_OUTPUTS: tuple[tuple[str, int], ...] = (
    ("dynamics", NX),  # (M ẍ + h − B u − J_sᵀ λ) / (m g)
    ("contact_acceleration", 6),  # J_s ẍ + J̇_s ẋ [m/s², rad/s²], sole frame
    ("normal_force", 1),  # F_z [N]
    ("friction_cone", 1),  # (F_x² + F_y² − μ² F_z²) / (m g) [N]
    ("cop", 4),  # the COP rectangle's four sides, multiplied through by F_z, / (m g) [m]
    ("yaw_moment", 2),  # ±M_z − ratio · F_z, / (m g) [m]
    ("swing_height", 1),  # swing sole origin z [m], world
    ("swing_corners", 4),  # z of the swing sole's four bottom corners [m], world
    ("swing_velocity", 3),  # swing sole origin velocity [m/s], world
)
"""Rows of the per-point function's output, in order: name and size."""


def _layout(sizes: tuple[tuple[str, int], ...]) -> dict[str, slice]:
    layout, start = {}, 0
    for name, size in sizes:
        layout[name] = slice(start, start + size)
        start += size
    return layout


POINT_LAYOUT: dict[str, slice] = _layout(POINT_OUTPUTS)
"""Name → rows of the per-point function's output (see :data:`POINT_OUTPUTS`)."""

POINT_SIZE = sum(size for _, size in POINT_OUTPUTS)
"""Rows of the per-point function's output (40)."""

POINT_MAP = "serial"
"""How the per-point function is mapped over the points: one ``serial`` map node (its
derivatives are maps of the point function's derivatives) rather than one call per point
(``unroll``): the same numbers (bit for bit on the default problem), 1.5× faster to create the
solver and 1.6× faster per iteration."""


@dataclass(frozen=True)
class DomainVariables:
    """The decision variables of one domain, as CasADi symbols (P points, M = Bezier degree).

    x, xd, xdd (18, P): coordinates and their rates; torque (12, P): joint torques scaled by
    the torque limits; wrench (6, P): stance-sole wrench in the sole frame scaled by m·g;
    alpha (12, M+1): joint Bezier coefficients [rad]; xd_post_impact (18, 1): velocity after the
    impact at τ = 1; impulse (6, 1): impact impulse on the landing sole, sole frame, scaled by m·g.
    """

    x: cs.MX
    xd: cs.MX
    xdd: cs.MX
    torque: cs.MX
    wrench: cs.MX
    alpha: cs.MX
    xd_post_impact: cs.MX
    impulse: cs.MX


def point_function(
    dynamics: FloatingBaseDynamics,
    domain: Domain,
    constraints: GaitConstraints,
    force_scale: float,
    torque_scale: np.ndarray,
) -> cs.Function:
    """Per-point constraints of ``domain`` at one point, rows as in :data:`POINT_OUTPUTS`."""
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
    friction_cone = (force[0] ** 2 + force[1] ** 2 - mu**2 * force[2] ** 2) / force_scale
    foot = dynamics.description.foot(stance)
    centre = cop_centre_in_sole(constraints, foot)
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
    half = dynamics.description.foot(swing).sole_half_extent_in_foot
    corners_in_sole = np.array([[sx * half[0], sy * half[1], 0.0] for sx in (-1, 1) for sy in (-1, 1)]).T
    swing_corners = (swing_position + dynamics.sole_rotation[swing](x) @ corners_in_sole)[2, :].T
    rows = {
        "dynamics": dynamics_residual,
        "contact_acceleration": contact_acceleration,
        "normal_force": force[2],
        "friction_cone": friction_cone,
        "cop": cop / force_scale,
        "yaw_moment": yaw_moment / force_scale,
        "swing_height": swing_position[2],
        "swing_corners": swing_corners,
        "swing_velocity": swing_velocity,
    }
    for name, size in POINT_OUTPUTS:
        assert rows[name].shape == (size, 1), name
    outputs = cs.vertcat(*(rows[name] for name, _ in POINT_OUTPUTS))
    return cs.Function(f"point_{domain.name}", [x, xd, xdd, u_scaled, lam_scaled], [outputs], {"cse": True})


def swing_velocity_function(dynamics: FloatingBaseDynamics, swing: str) -> cs.Function:
    """(x, ẋ) → velocity [m/s] of the ``swing`` sole origin in the world (as in the point outputs)."""
    x, xd = cs.SX.sym("x", NX), cs.SX.sym("xd", NX)
    return cs.Function(
        f"swing_velocity_{swing}", [x, xd], [cs.jtimes(dynamics.sole_position[swing](x), x, xd)]
    )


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
    tau = phases(transcription)
    points = tau.size
    # The Bezier basis and its τ-derivatives at the points: for the virtual constraints and
    # the jerk cost (constant matrices: few MX nodes, so fast derivatives).
    basis = basis_matrices(transcription.bezier_degree, tau)
    # Step length, width and duration are NLP parameters: a solver built once can re-solve for
    # new targets (see GaitSolver) without rebuilding or re-deriving anything.
    targets = cs.MX.sym("targets", 3)
    step_length, step_width, duration = targets[0], targets[1], targets[2]
    weights = cs.DM(quadrature_weights(transcription, 1.0)) * duration
    foot_yaw = natural_foot_yaw(description)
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

    variables = VariableRegistry()
    g = ConstraintRegistry()
    domains = system.domains
    n_domains = len(domains)
    handles: list[DomainVariables] = []
    point_blocks: list[tuple[cs.Function, tuple[cs.MX, ...], np.ndarray]] = []
    for d, domain in enumerate(domains):
        prefix = domain.name
        v = DomainVariables(
            x=variables.add(f"{prefix}/X", (NX, points), lower_x[:, None], upper_x[:, None]),
            xd=variables.add(f"{prefix}/XD", (NX, points), -speed[:, None], speed[:, None]),
            xdd=variables.add(f"{prefix}/XDD", (NX, points)),
            torque=variables.add(f"{prefix}/U", (NJ, points), -keep, keep),
            wrench=variables.add(f"{prefix}/LAMBDA", (6, points)),
            alpha=variables.add(
                f"{prefix}/ALPHA", (NJ, transcription.bezier_degree + 1), lower_x[6:, None], upper_x[6:, None]
            ),
            xd_post_impact=variables.add(
                f"{prefix}/XD_PLUS", (NX, 1), -speed[:, None] * 2, speed[:, None] * 2
            ),
            impulse=variables.add(f"{prefix}/IMPULSE", (6, 1)),
        )
        handles.append(v)
        X, XD, XDD, ALPHA = v.x, v.xd, v.xdd, v.alpha

        point_function_d = point_function(dynamics, domain, constraints, force_scale, torque_scale)
        point = point_function_d.map(points, POINT_MAP)
        values = point(X, XD, XDD, v.torque, v.wrench)

        def rows(name: str, columns: slice | int = slice(None), values: cs.MX = values) -> cs.MX:
            return values[POINT_LAYOUT[name], columns]

        def source(name: str, columns: slice | int = slice(None), d: int = d) -> tuple[int, np.ndarray]:
            # Flat indices into vec(values) of values[name rows, columns], in vec order.
            row_index = np.arange(POINT_SIZE)[POINT_LAYOUT[name]]
            column_index = np.atleast_1d(np.arange(points)[columns])
            return d, (column_index[:, None] * POINT_SIZE + row_index[None, :]).ravel()

        def add_rows(block: str, name: str, columns: slice | int = slice(None), *bounds: Any) -> None:
            g.add(block, rows(name, columns), *bounds, point_source=source(name, columns))

        add_rows("dynamics", "dynamics")
        add_rows("contact_acceleration", "contact_acceleration")
        add_rows("friction", "normal_force", slice(None), constraints.min_normal_force, np.inf)
        add_rows("friction", "friction_cone", slice(None), -np.inf, 0.0)
        add_rows("cop", "cop", slice(None), -np.inf, 0.0)
        add_rows("yaw_moment", "yaw_moment", slice(None), -np.inf, 0.0)
        interior = slice(1, points - 1)
        add_rows("swing_height", "swing_height", interior, 0.0, constraints.clearance_max)
        # The whole sole, not only its centre, clears the ground in swing, by a parabola of the
        # phase (zero at lift-off and strike): a toe or heel grazing a floor a few mm uneven is
        # what a soft strike is otherwise bought with.
        corner_floor = constraints.swing_sole_clearance * 4 * tau * (1 - tau)
        add_rows("swing_height", "swing_corners", interior, np.repeat(corner_floor[interior], 4), np.inf)
        add_rows(
            "clearance", "swing_height", points // 2, constraints.clearance_min, constraints.clearance_max
        )
        # The swing sole's velocity at τ = 1 and 0: the same expression as the point outputs',
        # evaluated directly for the derivatives (these rows are nonlinear in the outputs).
        swing_velocity = swing_velocity_function(dynamics, domain.swing)
        direct_end, direct_start = swing_velocity(X[:, -1], XD[:, -1]), swing_velocity(X[:, 0], XD[:, 0])
        for label, velocity, direct, vertical, horizontal in (
            (
                "impact_velocity",
                rows("swing_velocity", -1),
                direct_end,
                constraints.impact_vertical_speed,
                constraints.impact_horizontal_speed_max,
            ),
            (
                "liftoff_velocity",
                rows("swing_velocity", 0),
                direct_start,
                constraints.liftoff_vertical_speed,
                constraints.liftoff_horizontal_speed_max,
            ),
        ):
            g.add(label, velocity[2], *vertical, derivative_expression=direct[2])
            g.add(
                label,
                velocity[0] ** 2 + velocity[1] ** 2,
                -np.inf,
                horizontal**2,
                derivative_expression=direct[0] ** 2 + direct[1] ** 2,
            )
        inputs = (X, XD, XDD, v.torque, v.wrench)
        columns = np.concatenate(
            [variables.columns(f"{prefix}/{block}") for block in ("X", "XD", "XDD", "U", "LAMBDA")],
            axis=1,
        )
        point_blocks.append((point_function_d, inputs, columns))

        # Virtual constraints: the joints follow the Bezier polynomials of the phase. Written as
        # products with constant basis matrices: few MX nodes, so fast derivatives.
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
            pose_residual(dynamics, domain.swing, X[:, -1], swing_target, foot_yaw[domain.swing]),
        )

        # Plastic impact of the swing sole at the end of the domain.
        jacobian_swing = dynamics.contact_jacobian[domain.swing](X[:, -1])
        IMPULSE, XD_PLUS = v.impulse, v.xd_post_impact
        impulse = IMPULSE * force_scale
        g.add(
            "impact",
            (dynamics.mass_matrix(X[:, -1]) @ (XD_PLUS - XD[:, -1]) - jacobian_swing.T @ impulse)
            / force_scale,
        )
        g.add("impact", jacobian_swing @ XD_PLUS)
        # The landing foot's angular speed just before the impact (a smooth, flat strike).
        angular_velocity = jacobian_swing[3:, :] @ XD[:, -1]
        g.add(
            "impact_velocity",
            cs.sumsqr(angular_velocity),
            -np.inf,
            constraints.impact_angular_speed_max**2,
        )
        mu = constraints.friction_coefficient
        g.add("impact", IMPULSE[2], 0.0, np.inf)
        g.add("impact", IMPULSE[0] ** 2 + IMPULSE[1] ** 2 - mu**2 * IMPULSE[2] ** 2, -np.inf, 0.0)

    # Periodicity through the reset maps.
    mirror = coordinate_mirror(description)
    for d in range(n_domains):
        X_end, XD_plus = handles[d].x[:, -1], handles[d].xd_post_impact
        following = (d + 1) % n_domains
        X_next, XD_next = handles[following].x[:, 0], handles[following].xd[:, 0]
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
        X, U, XDD = handle.x, handle.torque, handle.xdd
        if transcription.cost == "torque_squared":
            integrand = cs.sum1((U * torque_scale[:, None]) ** 2)
        elif transcription.cost == "normalized_torque_squared":
            integrand = cs.sum1(U**2)
        else:
            integrand = cs.sum1(XDD[6:, :] ** 2)
        integrand = integrand + transcription.base_orientation_weight * cs.sum1(X[3:6, :] ** 2)
        if transcription.jerk_weight:
            jerk = handle.alpha @ basis[3] / duration**3
            integrand = integrand + transcription.jerk_weight * cs.sum1(jerk**2)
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
        point_blocks=tuple(
            PointBlock(
                function=function,
                inputs=inputs,
                columns=columns,
                g_rows=np.array(g.point_rows[d][0], dtype=int),
                g_sources=np.array(g.point_rows[d][1], dtype=int),
            )
            for d, (function, inputs, columns) in enumerate(point_blocks)
        ),
        g_rest=cs.vertcat(*g.rest_expressions),
    )
    guess = initial_guess(problem, warm_start)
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
