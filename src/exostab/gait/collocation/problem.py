"""The built, unsolved gait NLP (:class:`GaitProblem`) and the sizes of its coordinates."""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as cs
import numpy as np

from exostab.gait.dynamics import FloatingBaseDynamics
from exostab.gait.hybrid import HybridSystem
from exostab.gait.settings import GaitConstraints, Transcription
from exostab.model.description import ExoDescription

NX = 18
NJ = 12


@dataclass(frozen=True, eq=False)
class PointBlock:
    """One domain's per-point function, mapped over its P points, as the structured derivatives
    see it (:mod:`~exostab.gait.collocation.derivatives`).

    function: (x, ẋ, ẍ, u, λ) of one point → its outputs (rows of
    :data:`~exostab.gait.collocation.transcription.POINT_OUTPUTS`); inputs: the MX symbols of
    the domain's X, XD, XDD, U, LAMBDA blocks (each (n, P)); columns (P, n_in): the decision
    vector index of every input entry of each point; g_rows, g_sources: the rows of g that are
    point outputs and, for each, its flat index into vec(outputs) (outputs stacked (n_out, P)).
    """

    function: cs.Function
    inputs: tuple[cs.MX, ...]
    columns: np.ndarray
    g_rows: np.ndarray
    g_sources: np.ndarray


@dataclass
class GaitProblem:
    """A built (unsolved) gait NLP.

    nlp: CasADi ``{"x", "f", "g"}``; lbx/ubx/lbg/ubg/x0: bounds and initial guess;
    variable_blocks: name → (slice, shape) into the decision vector (column-major);
    blocks: name → slices into g; tau: (P,) phases of the points; parameters: values of the NLP
    parameters (step length [m], step width [m], step duration [s]); build_time in [s];
    point_blocks, g_rest: what the structured derivatives need (:class:`PointBlock` per domain,
    and g with the point-output rows zeroed).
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
    point_blocks: tuple[PointBlock, ...] = ()
    g_rest: cs.MX | None = None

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
