"""Registries of named blocks: decision variables (with bounds and initial values) and
constraints g (with bounds), so that the problem, its tests and its unpacking name every block."""

from __future__ import annotations

from typing import Any

import casadi as cs
import numpy as np


class VariableRegistry:
    """Registry of named decision-variable blocks with bounds and initial values."""

    def __init__(self) -> None:
        self.blocks: dict[str, tuple[slice, tuple[int, int]]] = {}
        self.symbols: list[cs.MX] = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.initial: list[np.ndarray] = []
        self.size = 0

    def add(
        self, name: str, shape: tuple[int, int], lower: Any = -np.inf, upper: Any = np.inf, initial: Any = 0.0
    ) -> cs.MX:
        symbol = cs.MX.sym(name, *shape)
        count = shape[0] * shape[1]
        self.blocks[name] = (slice(self.size, self.size + count), shape)
        self.size += count

        def flat(value: Any) -> np.ndarray:
            # Column-major, matching CasADi's vec().
            return np.broadcast_to(np.asarray(value, dtype=float), shape).ravel(order="F").copy()

        self.symbols.append(symbol)
        self.lower.append(flat(lower))
        self.upper.append(flat(upper))
        self.initial.append(flat(initial))
        return symbol

    def columns(self, name: str) -> np.ndarray:
        """(columns of the block, rows of the block): the decision-vector index of each entry of
        block ``name``, transposed so that row k lists column k of the block (one point)."""
        span, shape = self.blocks[name]
        return np.arange(span.start, span.stop).reshape(shape, order="F").T

    def set_initial(self, name: str, value: np.ndarray) -> None:
        index = list(self.blocks).index(name)
        shape = self.blocks[name][1]
        self.initial[index] = np.broadcast_to(np.asarray(value, dtype=float), shape).ravel(order="F").copy()


class ConstraintRegistry:
    """Registry of named constraint blocks g with bounds.

    Besides g, it records what the structured derivatives (:mod:`~exostab.gait.collocation.
    derivatives`) need: which rows of g are outputs of a domain's per-point function
    (``point_rows``: g row → flat index into that domain's ``vec(point outputs)``), and the rest
    of g with those rows zeroed (``rest_expressions``), whose derivatives CasADi takes itself.
    """

    def __init__(self) -> None:
        self.blocks: dict[str, list[slice]] = {}
        self.expressions: list[cs.MX] = []
        self.rest_expressions: list[cs.MX] = []
        self.point_rows: dict[int, tuple[list[int], list[int]]] = {}
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.size = 0

    def add(
        self,
        name: str,
        expression: cs.MX,
        lower: Any = 0.0,
        upper: Any = 0.0,
        *,
        point_source: tuple[int, np.ndarray] | None = None,
        derivative_expression: cs.MX | None = None,
    ) -> None:
        """Add ``expression`` (any shape, stacked column-major) with bounds ``lower``/``upper``.

        point_source: (domain index, flat indices into that domain's vec(point outputs)) when
        ``expression`` is exactly those point outputs; derivative_expression: an expression equal
        to ``expression`` that does not go through the point outputs (for rows that are a
        nonlinear function of them).
        """
        expression = cs.vec(expression)
        count = expression.shape[0]
        self.blocks.setdefault(name, []).append(slice(self.size, self.size + count))
        if point_source is not None:
            domain, flat = point_source
            flat = np.asarray(flat, dtype=int).ravel()
            assert flat.size == count, name
            rows, sources = self.point_rows.setdefault(domain, ([], []))
            rows.extend(range(self.size, self.size + count))
            sources.extend(int(i) for i in flat)
            self.rest_expressions.append(cs.MX.zeros(count, 1))
        elif derivative_expression is not None:
            self.rest_expressions.append(cs.vec(derivative_expression))
        else:
            self.rest_expressions.append(expression)
        self.size += count
        self.expressions.append(expression)
        self.lower.append(np.broadcast_to(np.asarray(lower, dtype=float), (count,)).copy())
        self.upper.append(np.broadcast_to(np.asarray(upper, dtype=float), (count,)).copy())
