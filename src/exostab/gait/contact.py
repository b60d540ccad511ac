"""Numeric stance dynamics and the flat-foot impact map on :class:`FloatingBaseDynamics`.

Stance (one sole flat and fixed, 6-D holonomic constraint)::

    [ M   −J_cᵀ ] [ ẍ ]   [ B u − h  ]
    [ J_c   0   ] [ λ ] = [ −J̇_c ẋ  ]

Impact (rigid, perfectly plastic, the new stance sole comes to rest; the old one lifts off)::

    M (ẋ⁺ − ẋ⁻) = J_newᵀ Λ,   J_new ẋ⁺ = 0.

λ (wrench [N, N·m]) and Λ (impulse [N·s, N·m·s]) are on the sole, in the sole frame, moment
about the sole origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exostab.gait.dynamics import FloatingBaseDynamics


def _kkt_solve(mass: np.ndarray, jacobian: np.ndarray, top: np.ndarray, bottom: np.ndarray) -> np.ndarray:
    n, m = mass.shape[0], jacobian.shape[0]
    kkt = np.zeros((n + m, n + m))
    kkt[:n, :n] = mass
    kkt[:n, n:] = -jacobian.T
    kkt[n:, :n] = jacobian
    return np.linalg.solve(kkt, np.concatenate([top, bottom]))


@dataclass(frozen=True)
class StanceAcceleration:
    """xdd: (18,) generalised accelerations; wrench: (6,) ground-on-sole wrench in the sole
    frame ([N], then [N·m] about the sole origin)."""

    xdd: np.ndarray
    wrench: np.ndarray


def stance_acceleration(
    dynamics: FloatingBaseDynamics, x: np.ndarray, xd: np.ndarray, torque: np.ndarray, stance: str
) -> StanceAcceleration:
    """Accelerations and contact wrench with the ``stance`` sole fixed; torque in [N·m]."""
    mass = np.array(dynamics.mass_matrix(x))
    bias = np.array(dynamics.bias(x, xd)).ravel()
    jacobian = np.array(dynamics.contact_jacobian[stance](x))
    drift = np.array(dynamics.contact_drift[stance](x, xd)).ravel()
    solution = _kkt_solve(mass, jacobian, dynamics.actuation @ torque - bias, -drift)
    return StanceAcceleration(xdd=solution[: dynamics.nx], wrench=solution[dynamics.nx :])


@dataclass(frozen=True)
class ImpactResult:
    """xd_post: (18,) post-impact velocities; impulse: (6,) on the new stance sole, sole frame;
    kinetic energies before/after in [J]."""

    xd_post: np.ndarray
    impulse: np.ndarray
    kinetic_energy_pre: float
    kinetic_energy_post: float


def impact_map(
    dynamics: FloatingBaseDynamics, x: np.ndarray, xd_pre: np.ndarray, new_stance: str
) -> ImpactResult:
    """Plastic flat-foot impact of the ``new_stance`` sole at configuration ``x``."""
    mass = np.array(dynamics.mass_matrix(x))
    jacobian = np.array(dynamics.contact_jacobian[new_stance](x))
    solution = _kkt_solve(mass, jacobian, mass @ xd_pre, np.zeros(jacobian.shape[0]))
    xd_post = solution[: dynamics.nx]
    return ImpactResult(
        xd_post=xd_post,
        impulse=solution[dynamics.nx :],
        kinetic_energy_pre=float(0.5 * xd_pre @ mass @ xd_pre),
        kinetic_energy_post=float(0.5 * xd_post @ mass @ xd_post),
    )
