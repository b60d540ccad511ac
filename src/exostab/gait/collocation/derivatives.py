"""Structured derivatives of the gait NLP: the constraint Jacobian and the Hessian of the
Lagrangian assembled from one point's symbolic derivatives.

Why. Most of g is one per-point function (dynamics, contact, friction, COP, …: 72 inputs, 36
outputs) mapped over the collocation points. CasADi's own derivatives of the MX graph call
vectorised directional derivatives of that function with symbolic seeds (57 forward
directions for the Jacobian, 22 forward-over-adjoint for the Hessian: 1.8 M and 2.0 M SX
instructions per point). The symbolic Jacobian and Hessian of the point function itself, taken
in SX where the seeds are constants and simplify away, are 4–10× smaller (171 k and 477 k
instructions for the default model) and are derived once, for one point, in ~10 s.

How. ``g`` is unchanged (the NLP is the same); only the derivative functions handed to IPOPT
(nlpsol's ``jac_g`` and ``hess_lag`` options) are built here:

- ``jac_g = J_rest + Σ_domains scatter(map(J_point))``, where J_rest is CasADi's Jacobian of g
  with the point-output rows zeroed (:attr:`GaitProblem.g_rest`) and the scatter places each
  point's Jacobian nonzeros at (g row, decision-vector column);
- ``hess_lag = triu ∇²(σ f + λᵀ g_rest) + Σ scatter(map(H_point(μ_k)))``, with μ_k the
  multipliers of the g rows that are point k's outputs (gathered from λ, a row used twice adds
  up).

The point functions come from :mod:`exostab.gait.collocation.compiled` (derived, cached on
disk, optionally compiled to C).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import casadi as cs
import numpy as np

from exostab.gait.collocation.problem import GaitProblem, PointBlock


@dataclass(frozen=True, eq=False)
class PointDerivatives:
    """The symbolic derivatives of one per-point function.

    jacobian: (inputs of the point function) → ∂outputs/∂inputs (n_out × n_in, sparse);
    hessian: (inputs, μ (n_out)) → lower triangle of ∇²(μᵀ outputs) (n_in × n_in, sparse);
    origin: 'derived' (just now), 'cached' (serialized SX from the disk cache) or 'compiled'
    (a shared library from the disk cache).
    """

    jacobian: cs.Function
    hessian: cs.Function
    origin: str


def derive_point_derivatives(point: cs.Function) -> tuple[cs.Function, cs.Function]:
    """The SX Jacobian and Hessian functions of ``point`` (see :class:`PointDerivatives`)."""
    inputs = [cs.SX.sym(point.name_in(i), point.sparsity_in(i)) for i in range(point.n_in())]
    stacked = cs.vertcat(*[cs.vec(value) for value in inputs])
    outputs = point(*inputs)
    multipliers = cs.SX.sym("mu", outputs.numel())
    jacobian = cs.Function(f"{point.name()}_jacobian", inputs, [cs.jacobian(outputs, stacked)], {"cse": True})
    hessian = cs.Function(
        f"{point.name()}_hessian",
        [*inputs, multipliers],
        [cs.tril(cs.hessian(cs.dot(multipliers, outputs), stacked)[0])],
        {"cse": True},
    )
    return jacobian, hessian


def _compressed_columns(
    n_rows: int, n_columns: int, rows: np.ndarray, columns: np.ndarray
) -> tuple[cs.Sparsity, np.ndarray]:
    """Sparsity of the (unique) entries (rows, columns) and the order that sorts them into it."""
    order = np.lexsort((rows, columns))
    sorted_rows, sorted_columns = rows[order], columns[order]
    column_start = np.searchsorted(sorted_columns, np.arange(n_columns + 1), side="left")
    sparsity = cs.Sparsity(n_rows, n_columns, column_start.tolist(), sorted_rows.tolist())
    return sparsity, order


def _scatter(values: cs.MX, n_rows: int, n_columns: int, rows, columns, nonzeros) -> cs.MX:
    """Sparse (n_rows, n_columns) MX with entry (rows[i], columns[i]) = nonzero nonzeros[i] of
    ``values``."""
    rows, columns, nonzeros = (np.asarray(a, dtype=int) for a in (rows, columns, nonzeros))
    sparsity, order = _compressed_columns(n_rows, n_columns, rows, columns)
    return cs.MX(sparsity, values.nz[nonzeros[order].tolist()])


def _point_jacobian(block: PointBlock, jacobian: cs.Function, n_g: int, n_z: int) -> cs.MX:
    points = block.columns.shape[0]
    n_out = jacobian.size1_out(0)
    local = jacobian.sparsity_out(0)
    local_rows, local_columns = (np.asarray(a) for a in local.get_triplet())
    nnz = local.nnz()
    nonzeros_of_row = [np.flatnonzero(local_rows == row) for row in range(n_out)]
    rows, columns, nonzeros = [], [], []
    for g_row, source in zip(block.g_rows, block.g_sources, strict=True):
        point, row = divmod(int(source), n_out)
        for nonzero in nonzeros_of_row[row]:
            rows.append(g_row)
            columns.append(block.columns[point, local_columns[nonzero]])
            nonzeros.append(point * nnz + nonzero)
    mapped = jacobian.map(points, "serial")(*block.inputs)
    return _scatter(mapped, n_g, n_z, rows, columns, nonzeros)


def _point_hessian(
    block: PointBlock, hessian: cs.Function, multipliers_g: cs.MX, n_g: int, n_z: int
) -> cs.MX:
    points = block.columns.shape[0]
    n_out = hessian.size1_in(hessian.n_in() - 1)
    gather = cs.DM(
        cs.Sparsity.triplet(n_out * points, n_g, block.g_sources.tolist(), block.g_rows.tolist()),
        1.0,
    )
    multipliers = cs.reshape(cs.mtimes(gather, multipliers_g), n_out, points)
    local = hessian.sparsity_out(0)
    local_rows, local_columns = (np.asarray(a) for a in local.get_triplet())
    nnz = local.nnz()
    rows, columns, nonzeros = [], [], []
    for point in range(points):
        a, b = block.columns[point, local_rows], block.columns[point, local_columns]
        rows.extend(np.minimum(a, b))
        columns.extend(np.maximum(a, b))
        nonzeros.extend(point * nnz + np.arange(nnz))
    mapped = hessian.map(points, "serial")(*block.inputs, multipliers)
    return _scatter(mapped, n_z, n_z, rows, columns, nonzeros)


def structured_nlp_functions(
    problem: GaitProblem,
    derivatives: Sequence[PointDerivatives],
    hessian: bool = True,
    rest: tuple[cs.Function, cs.Function | None] | None = None,
) -> dict[str, cs.Function]:
    """nlpsol options ``jac_g`` (and ``hess_lag`` if ``hessian``) for ``problem``, with the
    point blocks' derivatives from ``derivatives`` (one per :attr:`GaitProblem.point_blocks`);
    rest: the derivatives of the rest of the NLP (:func:`rest_derivatives`) if already made."""
    if problem.g_rest is None or len(derivatives) != len(problem.point_blocks):
        raise ValueError("structured derivatives need the problem's point blocks and g_rest")
    z, p, f, g = (problem.nlp[key] for key in ("x", "p", "f", "g"))
    n_z, n_g = z.shape[0], g.shape[0]
    rest_jacobian, rest_hessian = rest or rest_derivatives(problem, hessian)
    jacobian = rest_jacobian(z, p)
    for block, point in zip(problem.point_blocks, derivatives, strict=True):
        jacobian = jacobian + _point_jacobian(block, point.jacobian, n_g, n_z)
    functions = {
        "jac_g": cs.Function("nlp_jac_g", [z, p], [g, jacobian], ["x", "p"], ["g", "jac_g_x"]),
    }
    if rest_hessian is not None:
        lam_f, lam_g = cs.MX.sym("lam_f"), cs.MX.sym("lam_g", n_g)
        hessian_matrix = rest_hessian(z, p, lam_f, lam_g)
        for block, point in zip(problem.point_blocks, derivatives, strict=True):
            hessian_matrix = hessian_matrix + _point_hessian(block, point.hessian, lam_g, n_g, n_z)
        functions["hess_lag"] = cs.Function(
            "nlp_hess_l",
            [z, p, lam_f, lam_g],
            [hessian_matrix],
            ["x", "p", "lam_f", "lam_g"],
            ["hess_gamma_x_x"],
        )
    return functions


def rest_derivatives(problem: GaitProblem, hessian: bool) -> tuple[cs.Function, cs.Function | None]:
    """SX Jacobian of g_rest and upper-triangular Hessian of σ f + λᵀ g_rest, both taken
    symbolically on the expanded (SX) cost and g_rest: few nonlinear rows (swing target,
    impact, swing velocities at τ = 0, 1), so small functions."""
    nlp = problem.nlp
    rest = cs.Function("gait_rest", [nlp["x"], nlp["p"]], [nlp["f"], problem.g_rest]).expand()
    z, p = cs.SX.sym("x", rest.size1_in(0)), cs.SX.sym("p", rest.size1_in(1))
    f, g = rest(z, p)
    jacobian = cs.Function("gait_rest_jacobian", [z, p], [cs.jacobian(g, z)], {"cse": True})
    if not hessian:
        return jacobian, None
    lam_f, lam_g = cs.SX.sym("lam_f"), cs.SX.sym("lam_g", g.shape[0])
    lagrangian = lam_f * f + cs.dot(lam_g, g)
    hessian_function = cs.Function(
        "gait_rest_hessian", [z, p, lam_f, lam_g], [cs.triu(cs.hessian(lagrangian, z)[0])], {"cse": True}
    )
    return jacobian, hessian_function


__all__ = ["PointDerivatives", "derive_point_derivatives", "rest_derivatives", "structured_nlp_functions"]
