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
- ``torque``: max |u_i| / limit_i ≤ 1. ``cop_x``, ``cop_y``: max |COP − centre| along x and y
  ≤ half of ``cop_length`` / ``cop_width`` (rectangle centred at the constraints' ``cop_center``:
  ``position_ankle_in_sole`` for 'ankle', the sole box's centre for 'sole').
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

Modules
-------
:mod:`~exostab.gait.check.report` (report types), :mod:`~exostab.gait.check.machine` (MuJoCo
helpers), :mod:`~exostab.gait.check.resampling`, :mod:`~exostab.gait.check.items`,
:mod:`~exostab.gait.check.checker` (:func:`check_gait`), :mod:`~exostab.gait.check.table`,
:mod:`~exostab.gait.check.plots`. Everything public is re-exported here.
"""

from __future__ import annotations

from exostab.gait.check.checker import check_gait, nominal_cop_envelope
from exostab.gait.check.machine import ImpactResult, mass_matrix, plastic_impact, site_jacobian
from exostab.gait.check.plots import plot_gait_check
from exostab.gait.check.report import CheckItem, CheckTolerances, DomainSamples, GaitCheckReport
from exostab.gait.check.table import format_report

__all__ = [
    "CheckItem",
    "CheckTolerances",
    "DomainSamples",
    "GaitCheckReport",
    "ImpactResult",
    "check_gait",
    "format_report",
    "mass_matrix",
    "nominal_cop_envelope",
    "plastic_impact",
    "plot_gait_check",
    "site_jacobian",
]
