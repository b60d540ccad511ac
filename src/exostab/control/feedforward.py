"""Torque feedforward: the gait's own joint torques added to the joint PD (ours; not in the
paper, whose controller is PD only).

The gait's inverse dynamics (the gait check's, with the stance sole flat) gives the torques u*(τ)
that make the robot follow the gait exactly. Joint PD alone produces them only through tracking
errors: on the comfort default gait the pelvis then lags by up to 0.85° in pitch late in the step,
and the stance ankle's pelvis loop saturates the COP filter for 25 % of each step on the ``ideal``
profile. With u*(τ) added (to every joint, and to the stance ankle before the COP filter) the
errors are left to the PD, and the ideal walk's pelvis tracking is ten times better
(docs/control.md).

The table is sampled on the gait's first domain; the other stance leg gets it mirrored (joint
torques map like joint velocities). Between samples it is linear in τ; past τ = 1 (a late impact)
it holds the last sample.
"""

from __future__ import annotations

import numpy as np

from exostab.gait.derived import derived
from exostab.gait.gait_file import Gait
from exostab.model.description import ExoDescription
from exostab.model.side import Side


class TorqueFeedforward:
    """u*(τ) per stance leg (module docstring). tau (N,) increasing; torques: {stance: (N, n)} [N·m]."""

    def __init__(self, tau: np.ndarray, torques: dict[str, np.ndarray]) -> None:
        # Copies, read-only: the tables may be shared between controllers (shared_from_gait).
        self.tau = np.array(tau, dtype=float)
        self.torques = {Side.parse(side): np.array(table, dtype=float) for side, table in torques.items()}
        for table in (self.tau, *self.torques.values()):
            table.flags.writeable = False
        self._last = len(self.tau) - 1

    @classmethod
    def from_gait(cls, gait: Gait, description: ExoDescription, samples: int = 101) -> TorqueFeedforward:
        """The table of ``gait`` on ``description`` at ``samples`` points per step."""
        # The check's sampler, imported here: only a controller with the feedforward needs it.
        from exostab.gait.check.checker import nominal_domain_samples
        from exostab.model.symmetry import joint_relabeling

        domain = gait.domains[0]
        sampled = nominal_domain_samples(gait, description, samples)[0]
        torques = np.asarray(sampled.torques, dtype=float)
        permutation, signs = joint_relabeling(description)
        stance = Side.parse(domain.stance)
        return cls(sampled.tau, {stance: torques, stance.other: signs * torques[:, permutation]})

    @classmethod
    def shared_from_gait(cls, gait: Gait, description: ExoDescription) -> TorqueFeedforward:
        """:meth:`from_gait` at its default sampling, built once per process for each gait and
        model by content (:mod:`exostab.gait.derived`)."""
        return derived("feedforward", gait, description, lambda: cls.from_gait(gait, description))

    def at(self, stance: str, phase: float) -> np.ndarray:
        """u*(τ = ``phase``) [N·m] for the ``stance`` leg's step (clamped to [0, 1])."""
        table = self.torques[stance]
        tau = self.tau
        if phase <= tau[0]:
            return table[0].copy()
        if phase >= tau[-1]:
            return table[-1].copy()
        k = min(int(np.searchsorted(tau, phase, side="right")) - 1, self._last - 1)
        weight = (phase - tau[k]) / (tau[k + 1] - tau[k])
        return (1.0 - weight) * table[k] + weight * table[k + 1]
