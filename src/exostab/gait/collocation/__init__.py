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

Modules: :mod:`~exostab.gait.collocation.registries` (named variable and constraint blocks),
:mod:`~exostab.gait.collocation.problem` (:class:`GaitProblem`),
:mod:`~exostab.gait.collocation.geometry` (foot placement, sole-pose residual),
:mod:`~exostab.gait.collocation.transcription` (:func:`build_gait_problem`),
:mod:`~exostab.gait.collocation.initial_guess`, :mod:`~exostab.gait.collocation.solver`
(:class:`GaitSolver`, :class:`GaitResult`), :mod:`~exostab.gait.collocation.derivatives`
(IPOPT's Jacobian and Hessian assembled from one point's symbolic derivatives),
:mod:`~exostab.gait.collocation.derivative_cache` (their disk cache),
:mod:`~exostab.gait.collocation.solution` (solution → gait),
:mod:`~exostab.gait.collocation.optimize` (:func:`optimize_gait`). The public names are
re-exported here.
"""

from __future__ import annotations

from exostab.gait.collocation.optimize import optimize_gait
from exostab.gait.collocation.problem import GaitProblem
from exostab.gait.collocation.solver import DERIVATIVES, GaitResult, GaitSolver, solve_gait_problem
from exostab.gait.collocation.transcription import build_gait_problem

__all__ = [
    "DERIVATIVES",
    "GaitProblem",
    "GaitResult",
    "GaitSolver",
    "build_gait_problem",
    "optimize_gait",
    "solve_gait_problem",
]
