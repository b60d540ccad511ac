"""IPOPT (MUMPS) on a built :class:`GaitProblem`: :class:`GaitSolver` (reusable, warm starts),
:func:`solve_gait_problem`, and the result object :class:`GaitResult`."""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass, field
from typing import Any

import casadi as cs
import numpy as np

from exostab.errors import ConfigError
from exostab.gait.collocation.derivative_cache import (
    DerivativeRecord,
    compiled_derivatives,
    structured_derivatives,
)
from exostab.gait.collocation.problem import GaitProblem
from exostab.gait.collocation.solution import gait_from_solution
from exostab.gait.gait_file import Gait

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class GaitResult:
    """Outcome of :func:`solve_gait_problem`.

    status: IPOPT's return status; success: IPOPT converged; iterations; cost in the cost's
    units (∫‖u‖² dt in [N²·m²·s] by default); max_violation: largest constraint violation;
    violations: per block; build_time (problem + solver creation), solve_time in [s]; gait: the
    result as a :class:`Gait`; z, lam_x, lam_g: primal and dual solution (for warm starts).
    """

    status: str
    success: bool
    iterations: int
    cost: float
    max_violation: float
    violations: dict[str, float]
    build_time: float
    solve_time: float
    gait: Gait
    z: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    lam_x: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    lam_g: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))


DERIVATIVES = ("structured", "compiled", "casadi")
"""How the solver gets the NLP's Jacobian and Hessian: 'structured' (assembled from one point's
symbolic derivatives, cached on disk: :mod:`.derivatives`, :mod:`.derivative_cache`),
'compiled' (the same, with the point derivatives generated as C and compiled once per problem
with the system C compiler, cached on disk; ~2 min the first time, then each IPOPT iteration
is 2–3.5× faster (measured: docs/gait.md, "Speed"); without a compiler it falls back to
'structured') or 'casadi' (CasADi's own derivatives of the MX graph, as before; also used
with ``transcription.expand``). All are derivatives of the same NLP."""


class GaitSolver:
    """IPOPT (MUMPS) for one built :class:`GaitProblem`, reusable: re-solve for new step
    targets (the NLP parameters) and warm-start from a previous result's primal and dual values
    without rebuilding the problem or re-deriving its Jacobians and Hessian.

    derivatives: one of :data:`DERIVATIVES`; use_cache: read and write the disk cache of the
    structured derivatives (:mod:`.derivative_cache`). creation_time: seconds spent creating
    the CasADi solver, including getting the derivatives; derivative_record: where the
    structured derivatives came from (None with 'casadi').
    """

    def __init__(self, problem: GaitProblem, derivatives: str = "structured", use_cache: bool = True) -> None:
        if derivatives not in DERIVATIVES:
            raise ConfigError(f"derivatives: expected one of {', '.join(DERIVATIVES)}, got {derivatives!r}")
        self.problem = problem
        self.derivatives = (
            "casadi" if problem.transcription.expand or not problem.point_blocks else derivatives
        )
        if self.derivatives != derivatives:
            logger.info("transcription.expand is set: CasADi's own derivatives of the expanded NLP are used")
        self.use_cache = use_cache
        self.derivative_record: DerivativeRecord | None = None
        self._derivative_functions: dict[str, cs.Function] | None = None
        self._solvers: dict[bool, Any] = {}
        self.creation_time = 0.0
        self._solver(warm=False)

    def _derivative_options(self) -> dict[str, cs.Function]:
        if self.derivatives == "casadi":
            return {}
        if self._derivative_functions is None:
            exact = self.problem.transcription.hessian == "exact"
            if self.derivatives == "compiled" and self.use_cache:
                self._derivative_functions, self.derivative_record = compiled_derivatives(
                    self.problem, hessian=exact
                )
            else:
                self._derivative_functions, self.derivative_record = structured_derivatives(
                    self.problem, hessian=exact, use_cache=self.use_cache
                )
        return dict(self._derivative_functions)

    def _solver(self, warm: bool) -> Any:
        if warm not in self._solvers:
            transcription = self.problem.transcription
            options = {
                "ipopt.max_iter": transcription.max_iterations,
                "ipopt.tol": transcription.tolerance,
                "ipopt.constr_viol_tol": 1e-6,
                "ipopt.print_level": transcription.print_level,
                "ipopt.linear_solver": "mumps",
                "ipopt.hessian_approximation": transcription.hessian,
                "ipopt.mu_strategy": "adaptive",
                "print_time": False,
                "expand": transcription.expand,
            }
            if transcription.print_level == 0:
                options["ipopt.sb"] = "yes"
            if warm:
                # Start close to the previous optimum: small barrier, multipliers reused.
                options.update(
                    {
                        "ipopt.warm_start_init_point": "yes",
                        "ipopt.mu_init": 1e-6,
                        "ipopt.warm_start_bound_push": 1e-8,
                        "ipopt.warm_start_mult_bound_push": 1e-8,
                        "ipopt.mu_strategy": "monotone",
                    }
                )
            start = time.perf_counter()
            options.update(self._derivative_options())
            self._solvers[warm] = cs.nlpsol("gait", "ipopt", self.problem.nlp, options)
            self.creation_time += time.perf_counter() - start
        return self._solvers[warm]

    def solve(
        self,
        step_length: float | None = None,
        step_width: float | None = None,
        step_duration: float | None = None,
        warm: GaitResult | None = None,
        provenance: dict[str, Any] | None = None,
    ) -> GaitResult:
        """Solve for the given targets ([m], [m], [s]; None keeps the problem's), from the
        problem's initial guess or, with ``warm``, from that result's primal and dual solution."""
        problem = self.problem
        parameters = problem.parameters.copy()
        for index, value in enumerate((step_length, step_width, step_duration)):
            if value is not None:
                parameters[index] = value
        solver = self._solver(warm=warm is not None)
        arguments = {
            "x0": problem.x0,
            "p": parameters,
            "lbx": problem.lbx,
            "ubx": problem.ubx,
            "lbg": problem.lbg,
            "ubg": problem.ubg,
        }
        if warm is not None:
            arguments.update({"x0": warm.z, "lam_x0": warm.lam_x, "lam_g0": warm.lam_g})
        start = time.perf_counter()
        solution = solver(**arguments)
        solve_time = time.perf_counter() - start
        stats = solver.stats()
        z = np.array(solution["x"]).ravel()
        g = np.array(solution["g"]).ravel()
        violations = problem.constraint_violation(g)
        violations["variable_bounds"] = float(
            np.max(np.maximum(problem.lbx - z, 0) + np.maximum(z - problem.ubx, 0))
        )
        max_violation = max(violations.values())
        status = str(stats.get("return_status", "unknown"))
        success = bool(stats.get("success", False))
        iterations = int(stats.get("iter_count", -1))
        cost = float(solution["f"])
        build_time = problem.build_time + self.creation_time
        solver_record = {
            "name": "ipopt (mumps)",
            "status": status,
            "success": success,
            "iterations": iterations,
            "cost": cost,
            "cost_kind": problem.transcription.cost,
            "max_violation": max_violation,
            "build_time_s": build_time,
            "solve_time_s": solve_time,
            "warm_started": warm is not None,
            "derivatives": self.derivatives,
        }
        targets = dataclasses.replace(
            problem.constraints,
            step_length=float(parameters[0]),
            step_width=float(parameters[1]),
            step_duration=float(parameters[2]),
        )
        gait = gait_from_solution(problem, problem.unpack(z), solver_record, provenance or {}, targets)
        return GaitResult(
            status=status,
            success=success,
            iterations=iterations,
            cost=cost,
            max_violation=max_violation,
            violations=violations,
            build_time=build_time,
            solve_time=solve_time,
            gait=gait,
            z=z,
            lam_x=np.array(solution["lam_x"]).ravel(),
            lam_g=np.array(solution["lam_g"]).ravel(),
        )


def solve_gait_problem(
    problem: GaitProblem, provenance: dict[str, Any] | None = None, derivatives: str = "structured"
) -> GaitResult:
    """Solve ``problem`` once with IPOPT (MUMPS) from its initial guess; IPOPT's iteration log
    goes to stdout when the transcription's print_level > 0. derivatives: see :data:`DERIVATIVES`."""
    return GaitSolver(problem, derivatives=derivatives).solve(provenance=provenance)
