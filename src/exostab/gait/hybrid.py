"""The hybrid model of walking: a directed cycle of single-support domains with guards and
reset maps (paper Eq. 3, ``HC = (Γ, D, U, S, Δ)``).

- A :class:`Domain` is a single-support phase: its stance sole is flat and fixed (6-D holonomic
  constraint); its guard S is the swing sole reaching the ground (height 0, descending).
- The reset Δ at the end of a domain is the plastic flat-foot impact of the swing sole (it
  becomes the next stance sole; instantaneous double support), followed, in the symmetric
  one-domain form, by the left/right relabeling that maps the state back to the same domain.

Two forms are provided: :func:`two_domain_cycle` (right stance → left stance, the paper's) and
:func:`symmetric_one_domain` (right stance + relabeling: half the decision variables, gaits
symmetric by construction). Coordinates are those of :mod:`exostab.gait.dynamics`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from exostab.errors import ModelError
from exostab.gait.contact import impact_map
from exostab.gait.dynamics import FloatingBaseDynamics
from exostab.model.description import ExoDescription
from exostab.model.symmetry import coordinate_mirror

OTHER_SIDE = {"left": "right", "right": "left"}


@dataclass(frozen=True)
class Domain:
    """A single-support domain: name, stance side ('left' or 'right'); the swing side is the
    other one."""

    name: str
    stance: str

    @property
    def swing(self) -> str:
        """The swing side, whose sole defines the guard."""
        return OTHER_SIDE[self.stance]


@dataclass(frozen=True)
class HybridSystem:
    """A directed cycle of domains: domain i is followed by domain (i + 1) mod n.
    ``relabel_after_last``: apply the left/right relabeling in the reset that closes the cycle
    (the symmetric one-domain form)."""

    domains: tuple[Domain, ...]
    relabel_after_last: bool = False

    def __post_init__(self) -> None:
        if not self.domains:
            raise ModelError("hybrid system: expected at least one domain")
        for index, domain in enumerate(self.domains):
            following = self.next_stance(index)
            if following != domain.swing:
                raise ModelError(
                    f"hybrid system: domain {domain.name!r} (stance {domain.stance}) must be followed by "
                    f"stance on its swing foot ({domain.swing}), got {following}"
                )

    def next_stance(self, index: int) -> str:
        """Stance side of the domain after domain ``index`` as seen in its own coordinates
        before relabeling (the swing side of domain ``index`` becomes the stance)."""
        following = self.domains[(index + 1) % len(self.domains)].stance
        if self.relabel_after_last and index == len(self.domains) - 1:
            following = OTHER_SIDE[following]
        return following


def two_domain_cycle() -> HybridSystem:
    """Right single support → left single support → right … (the paper's Fig. 3)."""
    return HybridSystem((Domain("right_stance", "right"), Domain("left_stance", "left")))


def symmetric_one_domain() -> HybridSystem:
    """Right single support, closed by impact + left/right relabeling."""
    return HybridSystem((Domain("right_stance", "right"),), relabel_after_last=True)


def relabel_coordinates(description: ExoDescription, x: np.ndarray, xd: np.ndarray | None = None):
    """Mirror ``x = [p, rpy, q]`` (and ``ẋ``) in the sagittal plane: legs swapped; base y, roll,
    yaw and the frontal-hip, transverse-hip and Henke joints change sign. Returns x, or (x, ẋ)."""
    matrix = coordinate_mirror(description)

    def mirror(vector: np.ndarray) -> np.ndarray:
        return matrix @ np.asarray(vector, dtype=float)

    return mirror(x) if xd is None else (mirror(x), mirror(xd))


def swing_sole_height(dynamics: FloatingBaseDynamics, domain: Domain, x: np.ndarray) -> float:
    """Guard function in [m]: height of the swing sole origin above the ground (z = 0)."""
    return float(np.array(dynamics.sole_position[domain.swing](x)).ravel()[2])


def reset_map(
    dynamics: FloatingBaseDynamics, system: HybridSystem, index: int, x: np.ndarray, xd_pre: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """State (x⁺, ẋ⁺) after the guard of domain ``index``: impact of its swing sole, then the
    relabeling if this reset closes a symmetric cycle."""
    domain = system.domains[index]
    xd_post = impact_map(dynamics, x, xd_pre, domain.swing).xd_post
    if system.relabel_after_last and index == len(system.domains) - 1:
        return relabel_coordinates(dynamics.description, x, xd_post)
    return np.array(x, dtype=float), xd_post
