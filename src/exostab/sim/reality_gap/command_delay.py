"""The command delay: torque commands reach the motors a whole number of control ticks late.

The closed loop (:mod:`exostab.sim.walker`) pushes each tick's command through a
:class:`CommandDelay` of :attr:`~exostab.sim.reality_gap.sampling.SampledGap.control_delay_ticks`
ticks, the realisation of the :class:`~exostab.sim.reality_gap.profiles.DelayGap` effect.
"""

from __future__ import annotations

import numpy as np


class CommandDelay:
    """A FIFO delaying torque commands by ``ticks`` control ticks (0: pass-through).

    :meth:`push` takes this tick's command and returns the one to apply now. Until ``ticks``
    commands have been pushed, the first command is repeated (the motors hold the start-up
    torque instead of dropping to zero for a tick).
    """

    def __init__(self, ticks: int) -> None:
        if ticks < 0:
            raise ValueError(f"ticks: expected a non-negative integer, got {ticks}")
        self.ticks = ticks
        # A ring of the last ``ticks`` commands and the output, allocated at the first push.
        self._ring: np.ndarray | None = None
        self._out = np.zeros(0)
        self._next = 0

    def push(self, torques: np.ndarray) -> np.ndarray:
        """Queue ``torques`` (N·m) and return the command issued ``ticks`` ticks ago (an array
        this delay rewrites at the next push: apply it, or copy it)."""
        if self.ticks == 0:
            return torques
        ring = self._ring
        if ring is None:
            ring = self._ring = np.tile(np.asarray(torques, dtype=float), (self.ticks, 1))
            self._out = np.empty(ring.shape[1])
        slot = self._next
        self._out[:] = ring[slot]
        ring[slot] = torques
        self._next = (slot + 1) % self.ticks
        return self._out
