"""The gait file: a periodic HZD gait as human-readable JSON.

Layout (format ``exostab-gait``, version 1); every array is keyed or labelled so that its shape
and order are explicit:

.. code-block:: text

    {
      "format": "exostab-gait", "format_version": 1,
      "model": {"name": "atalante_loaded", "content_hash": "<sha256 of the model description>"},
      "hybrid": {"form": "symmetric_one_domain" | "two_domain", "relabel_after_last": true},
      "phase": "tau = (t - t0) / step_duration, in [0, 1] over each domain",
      "coordinates": "x = [base x, y, z (m, world), roll, pitch, yaw (rad, R = Rz Ry Rx), 12 joints (rad)]",
      "step_length": 0.12, "step_width": 0.29,           # m, targets the gait was made for
      "domains": [
        {"name": "right_stance", "stance": "right", "step_duration": 1.0,       # s
         "bezier_degree": 7,
         "joints": {"LeftFrontalHipJoint": [a0, ..., a7], ...},  # one row per joint, model order,
                                                                  # columns = Bezier order k = 0..7 (rad)
         "base": {"x": [...], "y": [...], "z": [...], "roll": [...], "pitch": [...], "yaw": [...]}}
      ],
      "initial_state": {"x": [18 numbers], "xd": [18 numbers]},   # at tau = 0 of domains[0]
      "constraints": {...},           # the optimisation settings the gait was made with
      "solver": {...},                # status, iterations, cost, violation, times
      "provenance": {"command": "...", "config": {...}},
      "nodes": {"tau": [...], "x": [[18], ...], "xd": ..., "torque": [[12], ...], "wrench": [[6], ...]}
    }

In the symmetric one-domain form, the left step is the right step relabeled (legs swapped;
frontal hip, transverse hip, Henke, base y, roll, yaw sign-flipped; see
:mod:`exostab.model.symmetry`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exostab.atomic_io import write_text_atomic
from exostab.errors import ConfigError

FORMAT = "exostab-gait"
FORMAT_VERSION = 1
BASE_ROWS = ("x", "y", "z", "roll", "pitch", "yaw")
HYBRID_FORMS = ("symmetric_one_domain", "two_domain")
PHASE = "tau = (t - t0) / step_duration, in [0, 1] over each domain"
COORDINATES = "x = [base x, y, z (m, world), roll, pitch, yaw (rad, R = Rz Ry Rx), 12 joints (rad)]"


@dataclass(frozen=True)
class GaitDomain:
    """One single-support domain of a gait.

    joint_coefficients: (12, degree + 1) Bezier coefficients in [rad], rows in model joint
    order; base_coefficients: (6, degree + 1), rows x, y, z [m], roll, pitch, yaw [rad];
    step_duration in [s].
    """

    name: str
    stance: str
    step_duration: float
    joint_coefficients: np.ndarray
    base_coefficients: np.ndarray

    @property
    def degree(self) -> int:
        """Bezier degree of the outputs."""
        return self.joint_coefficients.shape[1] - 1


@dataclass(frozen=True)
class Gait:
    """A periodic gait (see the module docstring for the file layout).

    initial_x, initial_xd: (18,) state at τ = 0 of the first domain (coordinates
    ``[p, rpy, q]``); step_length, step_width in [m]; nodes: optional arrays of the optimiser's
    collocation points (``tau``, ``x``, ``xd``, ``torque``, ``wrench``).
    """

    model_name: str
    model_hash: str
    joint_names: tuple[str, ...]
    hybrid_form: str
    domains: tuple[GaitDomain, ...]
    initial_x: np.ndarray
    initial_xd: np.ndarray
    step_length: float
    step_width: float
    constraints: dict[str, Any] = field(default_factory=dict)
    solver: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)
    nodes: dict[str, np.ndarray] = field(default_factory=dict)

    def to_json_dict(self) -> dict[str, Any]:
        """The JSON document of the gait."""
        return {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "model": {"name": self.model_name, "content_hash": self.model_hash},
            "hybrid": {
                "form": self.hybrid_form,
                "relabel_after_last": self.hybrid_form == "symmetric_one_domain",
            },
            "phase": PHASE,
            "coordinates": COORDINATES,
            "step_length": self.step_length,
            "step_width": self.step_width,
            "domains": [
                {
                    "name": domain.name,
                    "stance": domain.stance,
                    "step_duration": domain.step_duration,
                    "bezier_degree": domain.degree,
                    "joints": {
                        name: [float(v) for v in row]
                        for name, row in zip(self.joint_names, domain.joint_coefficients, strict=True)
                    },
                    "base": {
                        name: [float(v) for v in row]
                        for name, row in zip(BASE_ROWS, domain.base_coefficients, strict=True)
                    },
                }
                for domain in self.domains
            ],
            "initial_state": {
                "x": [float(v) for v in self.initial_x],
                "xd": [float(v) for v in self.initial_xd],
            },
            "constraints": self.constraints,
            "solver": self.solver,
            "provenance": self.provenance,
            "nodes": {key: np.asarray(value).tolist() for key, value in self.nodes.items()},
        }


def save_gait(gait: Gait, path: str | Path) -> Path:
    """Write ``gait`` to ``path`` atomically (a crash leaves no half-written file)."""
    return write_text_atomic(path, json.dumps(gait.to_json_dict(), indent=1) + "\n")


def _get(table: Any, key: str, where: str) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected an object, got {type(table).__name__}")
    if key not in table:
        raise ConfigError(f"{where}.{key}: missing (required)")
    return table[key]


def _float(value: Any, where: str, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ConfigError(f"{where}: expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise ConfigError(f"{where}: expected a positive number, got {value!r}")
    return float(value)


def _vector(value: Any, where: str, size: int | None = None) -> np.ndarray:
    if not isinstance(value, list) or (size is not None and len(value) != size):
        expected = f"a list of {size} numbers" if size is not None else "a list of numbers"
        raise ConfigError(f"{where}: expected {expected}, got {str(value)[:60]}")
    return np.array([_float(v, f"{where}[{i}]") for i, v in enumerate(value)])


def _rows(table: Any, names: tuple[str, ...], where: str, width: int) -> np.ndarray:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected an object keyed by {names[0]}, ..., got {type(table).__name__}")
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ConfigError(f"{where}: unknown row {unknown[0]!r} (expected {', '.join(names)})")
    return np.array([_vector(_get(table, name, where), f"{where}.{name}", width) for name in names])


def parse_gait(document: Any, joint_names: tuple[str, ...], source: str = "gait") -> Gait:
    """Validate a parsed gait document; raises :class:`ConfigError` naming the bad field."""
    if _get(document, "format", source) != FORMAT:
        raise ConfigError(f"{source}.format: expected {FORMAT!r}, got {document.get('format')!r}")
    version = _get(document, "format_version", source)
    if version != FORMAT_VERSION:
        raise ConfigError(f"{source}.format_version: expected {FORMAT_VERSION}, got {version!r}")
    model = _get(document, "model", source)
    hybrid = _get(document, "hybrid", source)
    form = _get(hybrid, "form", "hybrid")
    if form not in HYBRID_FORMS:
        raise ConfigError(f"hybrid.form: expected one of {', '.join(HYBRID_FORMS)}, got {form!r}")
    raw_domains = _get(document, "domains", source)
    expected_domains = 1 if form == "symmetric_one_domain" else 2
    if not isinstance(raw_domains, list) or len(raw_domains) != expected_domains:
        raise ConfigError(
            f"domains: expected {expected_domains} domain(s) for form {form}, got "
            f"{len(raw_domains) if isinstance(raw_domains, list) else raw_domains!r}"
        )
    domains = []
    for index, raw in enumerate(raw_domains):
        where = f"domains[{index}]"
        degree = _get(raw, "bezier_degree", where)
        if not isinstance(degree, int) or isinstance(degree, bool) or not 1 <= degree <= 20:
            raise ConfigError(f"{where}.bezier_degree: expected an integer in 1..20, got {degree!r}")
        stance = _get(raw, "stance", where)
        if stance not in ("left", "right"):
            raise ConfigError(f"{where}.stance: expected 'left' or 'right', got {stance!r}")
        domains.append(
            GaitDomain(
                name=str(_get(raw, "name", where)),
                stance=stance,
                step_duration=_float(
                    _get(raw, "step_duration", where), f"{where}.step_duration", positive=True
                ),
                joint_coefficients=_rows(
                    _get(raw, "joints", where), joint_names, f"{where}.joints", degree + 1
                ),
                base_coefficients=_rows(_get(raw, "base", where), BASE_ROWS, f"{where}.base", degree + 1),
            )
        )
    state = _get(document, "initial_state", source)
    nodes_raw = document.get("nodes", {}) or {}
    if not isinstance(nodes_raw, dict):
        raise ConfigError(f"{source}.nodes: expected an object, got {type(nodes_raw).__name__}")
    nodes = {}
    for key, value in nodes_raw.items():
        array = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(array)):
            raise ConfigError(f"nodes.{key}: expected finite numbers")
        nodes[key] = array
    return Gait(
        model_name=str(_get(model, "name", "model")),
        model_hash=str(_get(model, "content_hash", "model")),
        joint_names=tuple(joint_names),
        hybrid_form=form,
        domains=tuple(domains),
        initial_x=_vector(_get(state, "x", "initial_state"), "initial_state.x", 6 + len(joint_names)),
        initial_xd=_vector(_get(state, "xd", "initial_state"), "initial_state.xd", 6 + len(joint_names)),
        step_length=_float(_get(document, "step_length", source), "step_length"),
        step_width=_float(_get(document, "step_width", source), "step_width", positive=True),
        constraints=dict(document.get("constraints", {}) or {}),
        solver=dict(document.get("solver", {}) or {}),
        provenance=dict(document.get("provenance", {}) or {}),
        nodes=nodes,
    )


def load_gait(path: str | Path, joint_names: tuple[str, ...]) -> Gait:
    """Read and validate a gait file; ``joint_names`` of the model, in model order."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"gait: no such file {str(path)!r}")
    try:
        document = json.loads(path.read_text())
    except json.JSONDecodeError as error:
        raise ConfigError(f"{path}: not valid JSON ({error.msg} at line {error.lineno})") from None
    return parse_gait(document, tuple(joint_names), str(path))
