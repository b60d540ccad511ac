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
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from exostab.atomic_io import write_text_atomic
from exostab.errors import ConfigError
from exostab.gait.settings import BOUNDS as GAIT_BOUNDS
from exostab.gait.settings import constraints_from_dict
from exostab.user_files import load_json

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


def gait_json_text(gait: Gait) -> str:
    """The text :func:`save_gait` writes for ``gait`` (so its sha256 identifies the file)."""
    return json.dumps(gait.to_json_dict(), indent=1) + "\n"


def save_gait(gait: Gait, path: str | Path) -> Path:
    """Write ``gait`` to ``path`` atomically (a crash leaves no half-written file)."""
    return write_text_atomic(path, gait_json_text(gait))


def _get(table: Any, key: str, where: str) -> Any:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected an object, got {type(table).__name__}")
    if key not in table:
        raise ConfigError(f"{where}.{key}: missing (required)")
    return table[key]


def _shown(value: Any) -> str:
    """A short one-line rendering of a bad value for error messages."""
    text = repr(value) if not isinstance(value, list | dict) else str(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _float(value: Any, where: str, *, positive: bool = False, bound: float | None = None) -> float:
    """``value`` as a finite float (> 0 if ``positive``, |value| ≤ ``bound`` if given)."""
    number = None
    if not isinstance(value, bool) and isinstance(value, int | float):
        try:
            number = float(value)
        except OverflowError:  # an integer beyond the float range
            number = None
    if number is None or not math.isfinite(number):
        raise ConfigError(f"{where}: expected a finite number, got {_shown(value)}")
    if positive and number <= 0:
        raise ConfigError(f"{where}: expected a positive number, got {_shown(value)}")
    if bound is not None and abs(number) > bound:
        raise ConfigError(f"{where}: expected a number within ±{bound:g}, got {_shown(value)}")
    return number


def _vector(value: Any, where: str, size: int | None = None, bound: float | None = None) -> np.ndarray:
    if not isinstance(value, list) or (size is not None and len(value) != size):
        expected = f"a list of {size} numbers" if size is not None else "a list of numbers"
        raise ConfigError(f"{where}: expected {expected}, got {_shown(value)}")
    return np.array([_float(v, f"{where}[{i}]", bound=bound) for i, v in enumerate(value)], dtype=float)


def _matrix(value: Any, where: str, rows: int, width: int | None) -> np.ndarray:
    """A list of ``rows`` numbers (``width`` None) or of ``rows`` lists of ``width`` numbers."""
    if not isinstance(value, list) or len(value) != rows:
        raise ConfigError(f"{where}: expected a list of {rows} rows, got {_shown(value)}")
    if width is None:
        return _vector(value, where, rows)
    return np.array([_vector(row, f"{where}[{i}]", width) for i, row in enumerate(value)]).reshape(
        rows, width
    )


def _rows(table: Any, names: tuple[str, ...], where: str, width: int, bound: float) -> np.ndarray:
    if not isinstance(table, dict):
        raise ConfigError(f"{where}: expected an object keyed by {names[0]}, ..., got {type(table).__name__}")
    unknown = sorted(set(table) - set(names))
    if unknown:
        raise ConfigError(f"{where}: unknown row {unknown[0]!r} (expected {', '.join(names)})")
    return np.array([_vector(_get(table, name, where), f"{where}.{name}", width, bound) for name in names])


# Physical bounds of a gait file's numbers (a gait beyond them is a corrupt or foreign file).
MAX_STEP_DURATION = GAIT_BOUNDS["step_duration"][1]
"""Longest step [s] (10: human walking takes ≈ 0.5–1.5 s per step, the slowest exoskeleton
gaits ≈ 2–4 s), the optimiser config's bound of the same setting."""
MAX_ANGLE = 2 * math.pi
"""Largest |Bezier coefficient| or initial value of an angle [rad] (joints, base orientation):
a full turn; the joints' ranges are within ±2 rad."""
MAX_POSITION = 10.0
"""Largest |base position| [m] in the Bezier rows, the initial state and the step targets."""
MAX_SPEED = 100.0
"""Largest |initial velocity| [m/s, rad/s]."""
MAX_STEP_LENGTH = GAIT_BOUNDS["step_length"][1]
MAX_STEP_WIDTH = GAIT_BOUNDS["step_width"][1]
"""Largest |step_length| and step_width [m]: the bounds of the same targets in an optimiser
config (:data:`exostab.gait.settings.BOUNDS`)."""

# Node arrays: (rows, width); rows "nodes" = one per collocation node (the length of ``tau``),
# "domains" = one per domain; widths "state" = 6 + joints, "joints" = joints, ints = fixed.
NODE_SHAPES: dict[str, tuple[str, str | int | None]] = {
    "tau": ("nodes", None),
    "domain": ("nodes", None),
    "x": ("nodes", "state"),
    "xd": ("nodes", "state"),
    "xdd": ("nodes", "state"),
    "torque": ("nodes", "joints"),
    "wrench": ("nodes", 6),
    "impact_impulse": ("domains", 6),
    "xd_post_impact": ("domains", "state"),
}


def _nodes(raw: Any, joints: int, domains: int, source: str) -> dict[str, np.ndarray]:
    """The ``nodes`` table: known arrays of the shapes of :data:`NODE_SHAPES`, finite numbers."""
    if raw is None:
        return {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{source}.nodes: expected an object, got {type(raw).__name__}")
    unknown = sorted(set(raw) - set(NODE_SHAPES))
    if unknown:
        raise ConfigError(f"nodes.{unknown[0]}: unknown node array (expected {', '.join(NODE_SHAPES)})")
    count = len(raw["tau"]) if isinstance(raw.get("tau"), list) else None
    if raw and count is None:
        raise ConfigError("nodes.tau: expected a list of numbers (required with any node array)")
    widths = {"state": 6 + joints, "joints": joints}
    nodes = {}
    for key, value in raw.items():
        rows_kind, width = NODE_SHAPES[key]
        rows = count if rows_kind == "nodes" else domains
        nodes[key] = _matrix(value, f"nodes.{key}", rows, widths.get(width, width))
    if "tau" in nodes and (np.any(nodes["tau"] < 0) or np.any(nodes["tau"] > 1)):
        raise ConfigError("nodes.tau: expected phases in [0, 1]")
    if "domain" in nodes and not np.all(np.isin(nodes["domain"], np.arange(domains))):
        raise ConfigError(f"nodes.domain: expected domain indices 0..{domains - 1}")
    return nodes


def _table(document: dict[str, Any], key: str, source: str) -> dict[str, Any]:
    """An optional free-form object of the document (``constraints``, ``solver``, ...)."""
    value = document.get(key)
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ConfigError(f"{source}.{key}: expected an object, got {type(value).__name__}")
    return dict(value)


def parse_gait(document: Any, joint_names: tuple[str, ...], source: str = "gait") -> Gait:
    """Validate a parsed gait document; raises :class:`ConfigError` naming the bad field."""
    if _get(document, "format", source) != FORMAT:
        raise ConfigError(f"{source}.format: expected {FORMAT!r}, got {_shown(document.get('format'))}")
    version = _get(document, "format_version", source)
    if version != FORMAT_VERSION:
        raise ConfigError(f"{source}.format_version: expected {FORMAT_VERSION}, got {_shown(version)}")
    model = _get(document, "model", source)
    hybrid = _get(document, "hybrid", source)
    form = _get(hybrid, "form", "hybrid")
    if form not in HYBRID_FORMS:
        raise ConfigError(f"hybrid.form: expected one of {', '.join(HYBRID_FORMS)}, got {_shown(form)}")
    raw_domains = _get(document, "domains", source)
    expected_domains = 1 if form == "symmetric_one_domain" else 2
    if not isinstance(raw_domains, list) or len(raw_domains) != expected_domains:
        raise ConfigError(
            f"domains: expected {expected_domains} domain(s) for form {form}, got "
            f"{len(raw_domains) if isinstance(raw_domains, list) else _shown(raw_domains)}"
        )
    domains = []
    for index, raw in enumerate(raw_domains):
        where = f"domains[{index}]"
        degree = _get(raw, "bezier_degree", where)
        if not isinstance(degree, int) or isinstance(degree, bool) or not 1 <= degree <= 20:
            raise ConfigError(f"{where}.bezier_degree: expected an integer in 1..20, got {_shown(degree)}")
        stance = _get(raw, "stance", where)
        if stance not in ("left", "right"):
            raise ConfigError(f"{where}.stance: expected 'left' or 'right', got {_shown(stance)}")
        name = _get(raw, "name", where)
        if not isinstance(name, str):
            raise ConfigError(f"{where}.name: expected a string, got {_shown(name)}")
        step_duration = _float(_get(raw, "step_duration", where), f"{where}.step_duration", positive=True)
        if step_duration > MAX_STEP_DURATION:
            raise ConfigError(
                f"{where}.step_duration: expected at most {MAX_STEP_DURATION:g} s, got {step_duration!r}"
            )
        base = _rows(_get(raw, "base", where), BASE_ROWS, f"{where}.base", degree + 1, MAX_POSITION)
        if np.any(np.abs(base[3:]) > MAX_ANGLE):
            raise ConfigError(f"{where}.base: expected roll, pitch, yaw within ±{MAX_ANGLE:.4g} rad")
        domains.append(
            GaitDomain(
                name=name,
                stance=stance,
                step_duration=step_duration,
                joint_coefficients=_rows(
                    _get(raw, "joints", where), joint_names, f"{where}.joints", degree + 1, MAX_ANGLE
                ),
                base_coefficients=base,
            )
        )
    if len(domains) == 2 and domains[0].stance == domains[1].stance:
        raise ConfigError(
            f"domains[1].stance: expected the other stance than domains[0] ({domains[0].stance!r}), "
            f"got {domains[1].stance!r}"
        )
    state = _get(document, "initial_state", source)
    size = 6 + len(joint_names)
    initial_x = _vector(_get(state, "x", "initial_state"), "initial_state.x", size, MAX_POSITION)
    if np.any(np.abs(initial_x[3:]) > MAX_ANGLE):
        raise ConfigError(f"initial_state.x: expected angles (x[3:]) within ±{MAX_ANGLE:.4g} rad")
    model_name, model_hash = _get(model, "name", "model"), _get(model, "content_hash", "model")
    for key, value in (("name", model_name), ("content_hash", model_hash)):
        if not isinstance(value, str):
            raise ConfigError(f"model.{key}: expected a string, got {_shown(value)}")
    return Gait(
        model_name=model_name,
        model_hash=model_hash,
        joint_names=tuple(joint_names),
        hybrid_form=form,
        domains=tuple(domains),
        initial_x=initial_x,
        initial_xd=_vector(_get(state, "xd", "initial_state"), "initial_state.xd", size, MAX_SPEED),
        step_length=_float(_get(document, "step_length", source), "step_length", bound=MAX_STEP_LENGTH),
        step_width=_float(
            _get(document, "step_width", source), "step_width", positive=True, bound=MAX_STEP_WIDTH
        ),
        constraints=_constraints(document, source),
        solver=_table(document, "solver", source),
        provenance=_table(document, "provenance", source),
        nodes=_nodes(document.get("nodes"), len(joint_names), len(domains), source),
    )


def _constraints(document: dict[str, Any], source: str) -> dict[str, Any]:
    """The ``constraints`` object, checked as :class:`~exostab.gait.settings.GaitConstraints`
    (``exostab gait check`` verifies the gait against them)."""
    table = _table(document, "constraints", source)
    if table:
        constraints_from_dict(table)
    return table


def load_gait(path: str | Path, joint_names: tuple[str, ...]) -> Gait:
    """Read and validate a gait file; ``joint_names`` of the model, in model order."""
    document = load_json(path, "gait")
    return parse_gait(document, tuple(joint_names), str(path))
