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

    def set_initial(self, name: str, value: np.ndarray) -> None:
        index = list(self.blocks).index(name)
        shape = self.blocks[name][1]
        self.initial[index] = np.broadcast_to(np.asarray(value, dtype=float), shape).ravel(order="F").copy()


class ConstraintRegistry:
    """Registry of named constraint blocks g with bounds."""

    def __init__(self) -> None:
        self.blocks: dict[str, list[slice]] = {}
        self.expressions: list[cs.MX] = []
        self.lower: list[np.ndarray] = []
        self.upper: list[np.ndarray] = []
        self.size = 0

    def add(self, name: str, expression: cs.MX, lower: Any = 0.0, upper: Any = 0.0) -> None:
        expression = cs.vec(expression)
        count = expression.shape[0]
        self.blocks.setdefault(name, []).append(slice(self.size, self.size + count))
        self.size += count
        self.expressions.append(expression)
        self.lower.append(np.broadcast_to(np.asarray(lower, dtype=float), (count,)).copy())
        self.upper.append(np.broadcast_to(np.asarray(upper, dtype=float), (count,)).copy())
