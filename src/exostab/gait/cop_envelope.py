"""A gait's nominal COP envelope on the stance sole (MuJoCo-free, so the controller can take it).

:func:`exostab.gait.check.nominal_cop_envelope` computes it by inverse dynamics; the controller
uses it to keep its COP filter from clipping the gait's own COP.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class CopEnvelope:
    """Where a gait's own (nominal) COP goes on the stance sole, from the inverse dynamics of
    its joint trajectory with the stance sole flat.

    x_range, y_range: (min, max) of the COP in the stance sole frame [m] (origin under the sole
    box's centre), left-stance steps mirrored into the right foot's frame (+y = inward);
    fraction: (x, y) max |COP| over the sole's half extents [-] (1 = the sole's edge).
    """

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    fraction: tuple[float, float]

    @property
    def max_fraction(self) -> float:
        """The larger of the two fractions [-]."""
        return max(self.fraction)


def cop_envelope(domains: Sequence[Any], sole_half_extent: np.ndarray) -> CopEnvelope:
    """The :class:`CopEnvelope` of sampled domains (objects with ``stance`` and ``cop_in_sole``
    (N, 2) [m], such as :class:`exostab.gait.check.DomainSamples`; left-stance y mirrored)."""
    cops = []
    for samples in domains:
        cop = np.array(samples.cop_in_sole, dtype=float)
        if samples.stance == "left":
            cop[:, 1] *= -1.0
        cops.append(cop)
    cop = np.concatenate(cops)
    cop = cop[np.all(np.isfinite(cop), axis=1)]
    half = np.asarray(sole_half_extent, dtype=float)
    return CopEnvelope(
        x_range=(float(cop[:, 0].min()), float(cop[:, 0].max())),
        y_range=(float(cop[:, 1].min()), float(cop[:, 1].max())),
        fraction=(float(np.abs(cop[:, 0]).max() / half[0]), float(np.abs(cop[:, 1]).max() / half[1])),
    )
