"""Types of a gait check: the checker's tolerances, one verified item, the dense samples of a
domain, and the report that collects them (see :mod:`exostab.gait.check`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from exostab.gait.settings import GaitConstraints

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
    case is (joint, τ) or the raw numbers behind the value. For the inequalities of
    :class:`~exostab.gait.settings.GaitConstraints` also: scale, the size of the limit that
    :attr:`relative_margin` is a fraction of (the limit, or half the span of a range; NaN for
    the checker's own tolerances); enforced, the margin the optimiser kept at its collocation
    points (the constraint back-off; NaN if it imposed none); active, whether the optimum sits
    on that enforced limit at the points (None when unknown, e.g. a FROST import).
    """

    name: str
    value: float
    limit: float
    margin: float
    passed: bool
    unit: str
    domain: str = ""
    detail: str = ""
    scale: float = math.nan
    enforced: float = math.nan
    active: bool | None = None

    @property
    def relative_margin(self) -> float:
        """margin / scale (NaN for a tolerance item)."""
        return self.margin / self.scale if self.scale > 0 else math.nan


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

    def thin_margins(self, fraction: float = 0.05) -> tuple[CheckItem, ...]:
        """Inequalities not active at the optimum whose margin is under ``fraction`` of their
        scale (a shipped gait keeps ≥ 5 % on every inequality the optimiser is not pressing)."""
        return tuple(
            item for item in self.items if item.active is not True and item.relative_margin < fraction
        )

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
