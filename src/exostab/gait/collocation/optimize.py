"""Build and solve in one call (:func:`optimize_gait`)."""

from __future__ import annotations

from typing import Any

from exostab.errors import ExostabError
from exostab.gait.collocation.solver import GaitResult, solve_gait_problem
from exostab.gait.collocation.transcription import build_gait_problem
from exostab.gait.gait_file import Gait
from exostab.gait.settings import GaitConstraints, Transcription
from exostab.model.description import ExoDescription


def optimize_gait(
    description: ExoDescription,
    constraints: GaitConstraints | None = None,
    transcription: Transcription | None = None,
    warm_start: Gait | None = None,
    provenance: dict[str, Any] | None = None,
    derivatives: str = "structured",
) -> GaitResult:
    """Build and solve in one call; raises :class:`ExostabError` if the hybrid forms differ."""
    transcription = transcription or Transcription()
    if warm_start is not None and warm_start.hybrid_form != transcription.hybrid_form:
        raise ExostabError(
            f"warm start: gait has hybrid form {warm_start.hybrid_form}, the problem "
            f"{transcription.hybrid_form}"
        )
    problem = build_gait_problem(description, constraints, transcription, warm_start)
    return solve_gait_problem(problem, provenance, derivatives=derivatives)
