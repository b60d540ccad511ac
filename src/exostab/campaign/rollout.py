"""One rollout of a campaign → one flat result row (a dict of scalars).

:func:`run_rollout` never raises on a failing simulation: the row then has status ``error`` and
the error text, so a crashing rollout is recorded and the campaign goes on. Columns: see
:func:`row_columns` and docs/campaigns.md.
"""

from __future__ import annotations

import functools
import logging
import math
import time
import traceback
from typing import Any

import mujoco
import numpy as np

from exostab.campaign.sampling import plan_rollout, realise_gap
from exostab.campaign.spec import CampaignSpec
from exostab.jit import njit
from exostab.model.description import ExoDescription
from exostab.sim.foot_sensors import FootForceReader
from exostab.sim.walker import WalkSettings, simulate_walk

logger = logging.getLogger(__name__)

LOADED_FOOT_FORCE = 50.0
"""Normal force [N] above which a foot counts as loaded for the COP excursion (below it the COP
of a barely touching foot is meaningless)."""

STATUS_OK = "ok"
STATUS_ERROR = "error"

# Result columns besides the sampled parameters, with their Arrow type names (see store.py).
BASE_COLUMNS: dict[str, str] = {
    "spec_hash": "string",
    "index": "int64",
    "seed_index": "int64",
    "variant": "string",
    "components": "string",
    "gap_seed": "int64",
    "status": "string",
    "error": "string",
    "steps_walked": "int64",
    "reached_horizon": "bool",
    "fell": "bool",
    "fall_reason": "string",
    "fall_kind": "string",
    "time_to_fall": "float64",
    "sim_time": "float64",
    "pelvis_roll_rms_deg": "float64",
    "pelvis_pitch_rms_deg": "float64",
    "max_cop_excursion": "float64",
    "cop_excursion_p95": "float64",
    "cop_edge_time": "float64",
    "max_cop_x": "float64",
    "max_cop_y": "float64",
    "faults": "int64",
    "wall_time": "float64",
}


TORSO_FAMILY_COLUMNS: dict[str, str] = {
    "torso_mass_scale_estimate": "float64",
    "torso_family_member": "float64",
    "torso_family_covered": "bool",
}
"""What a walk with a torso family chose (:attr:`~exostab.sim.walker.WalkResult.torso_family`):
the torso mass factor the standing calibration read [-], the member walked [-] and whether the
family covers the reading; empty (NaN, NaN, False) in the rows of a variant without a family."""


def row_columns(spec: CampaignSpec) -> dict[str, str]:
    """All columns of a row of ``spec`` → Arrow type name: the base columns, one float column
    per sampled parameter, ``push_impulse`` [N·s] when pushes are sampled and
    :data:`TORSO_FAMILY_COLUMNS` when a variant walks a torso family (so the stores of other
    specs keep their columns)."""
    columns = dict(BASE_COLUMNS)
    for sampled in spec.sample:
        columns[sampled.name] = "float64"
    if spec.sampled("push_peak_force") is not None:
        columns["push_impulse"] = "float64"
    if any(variant.torso_family for variant in spec.variants):
        columns.update(TORSO_FAMILY_COLUMNS)
    return columns


COP_BIN = 0.005
"""Width of the histogram bins of the COP excursion ratio [-] (the resolution of its p95)."""

COP_EDGE = 0.95
"""Excursion ratio [-] from which the COP counts as at the sole's edge."""


class CopMonitor:
    """COP excursion of the stance foot in single support, per control tick, as a walker
    ``frame_callback``.

    From the true sole force/torque (the ground reaction summed from the sole's contacts, at the
    sole-frame origin, the centre of the sole's bottom face): COP = (−τ_y, τ_x) / F_z in the sole frame,
    and its excursion ratio max(|x|/half_length, |y|/half_width) [-] (≈ 1 at the sole's edge;
    soft-contact penetration lets it exceed 1 by a few %). Only ticks with exactly one loaded
    foot count: at touch-down the landing foot's COP sits at its heel by nature.

    Kept: max |x|, |y| [m] and max ratio; a histogram of the ratio (bins of :data:`COP_BIN`) for
    its 95th percentile; the time [s] with the ratio ≥ :data:`COP_EDGE`. The maximum alone is
    set by the briefest transient (the COP touches the toe for a few ms around most impacts in
    the ``hardware`` profile); the percentile and the time at the edge say how the walk went.
    A few float operations per tick, instead of keeping per-tick logs.
    """

    def __init__(
        self,
        description: ExoDescription,
        control_period: float = 0.001,
        reader: FootForceReader | None = None,
    ) -> None:
        """reader: where the sole wrenches come from (default: a FootForceReader of the model
        passed at the first call)."""
        self._description = description
        self._half_extents = [
            tuple(float(h) for h in foot.sole_half_extent_in_foot[:2]) for foot in description.feet
        ]
        self._reader = reader
        self._captured_by: FootForceReader | None = None
        self._period = control_period
        self._half = np.array(self._half_extents, dtype=float)
        self._wrenches = np.zeros((len(description.feet), 6))
        # max |x|, max |y|, max ratio, edge time; and the ratio histogram.
        self._state = np.zeros(4)
        self._histogram = np.zeros(int(round(1.5 / COP_BIN)), dtype=np.int64)

    def bind_foot_reader(self, reader: FootForceReader) -> None:
        """Use the walker's reader: its :attr:`~FootForceReader.captured` wrenches are those of
        the step just simulated when the walker calls this monitor (no second computation)."""
        self._captured_by = reader

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self._captured_by is not None:
            wrenches = self._captured_by.captured
        else:
            if self._reader is None:
                self._reader = FootForceReader(model, self._description)
            wrenches = self._reader.sole_wrenches(data, out=self._wrenches)
        _cop_update(wrenches, self._half, self._state, self._histogram, self._period)

    @property
    def max_x(self) -> float:
        """Max |COP x| [m] in single support."""
        return float(self._state[0])

    @property
    def max_y(self) -> float:
        """Max |COP y| [m] in single support."""
        return float(self._state[1])

    @property
    def max_ratio(self) -> float:
        """Max excursion ratio [-]."""
        return float(self._state[2])

    @property
    def edge_time(self) -> float:
        """Time [s] with the ratio ≥ :data:`COP_EDGE`."""
        return float(self._state[3])

    @property
    def ratio_p95(self) -> float:
        """95th percentile of the excursion ratio over the single-support ticks [-] (upper edge
        of its histogram bin; NaN without single support)."""
        total = int(self._histogram.sum())
        if total == 0:
            return math.nan
        running = 0
        for k, count in enumerate(self._histogram.tolist()):
            running += count
            if running >= 0.95 * total:
                return (k + 1) * COP_BIN
        return math.nan


@njit
def _cop_update(wrenches, half, state, histogram, period):
    """One tick of :class:`CopMonitor` (compiled: it runs at every control tick of a rollout)."""
    loaded, k = 0, -1
    for foot in range(wrenches.shape[0]):
        if wrenches[foot, 2] >= LOADED_FOOT_FORCE:
            loaded += 1
            k = foot
    if loaded != 1:
        return  # no support or double support
    fz = wrenches[k, 2]
    x = abs(wrenches[k, 4] / fz)
    y = abs(wrenches[k, 3] / fz)
    ratio = max(x / half[k, 0], y / half[k, 1])
    state[0] = max(state[0], x)
    state[1] = max(state[1], y)
    state[2] = max(state[2], ratio)
    histogram[min(int(ratio / COP_BIN), histogram.size - 1)] += 1
    if ratio >= COP_EDGE:
        state[3] += period


_CACHE: dict[tuple[str, str], tuple[Any, Any]] = {}


def _model_and_gait(spec: CampaignSpec):
    """The description and gait of ``spec``, loaded once per process (workers run many
    rollouts of the same campaign)."""
    key = (spec.model_source, spec.gait_path)
    if key not in _CACHE:
        from exostab.gait.gait_file import load_gait
        from exostab.model.description import load_description

        description = load_description(spec.model_source)
        _CACHE[key] = (description, load_gait(spec.gait_path, description.joint_names))
    return _CACHE[key]


@functools.cache
def _torso_family(folder: str):
    """The torso family in ``folder``, loaded once per process."""
    from exostab.gait.torso_family import load_torso_family

    return load_torso_family(folder)


def fall_kind(reason: str) -> str:
    """The fall reason without its numbers, for counting (e.g. 'pelvis tilted over 35 deg,
    frontal plane'); '' when it did not fall."""
    return reason.split(" (", 1)[0]


def run_rollout(spec: CampaignSpec, index: int) -> dict[str, Any]:
    """Run rollout ``index`` of ``spec`` and return its row. Everything but ``wall_time`` is
    a deterministic function of (spec, index)."""
    start = time.perf_counter()
    row = error_row(spec, index)
    try:
        plan = plan_rollout(spec, index)
        row.update(
            seed_index=plan.seed_index,
            variant=plan.variant.name,
            components=plan.variant.components,
            gap_seed=plan.gap_seed,
            **plan.parameters,
        )
        if "push_impulse" in row:
            row["push_impulse"] = plan.push_impulse
        description, gait = _model_and_gait(spec)
        settings = WalkSettings(
            steps=spec.horizon_steps,
            max_time=spec.max_time,
            pushes=plan.pushes,
            torso_family=_torso_family(plan.variant.torso_family) if plan.variant.torso_family else None,
        )
        monitor = CopMonitor(description, settings.control_period)
        result = simulate_walk(
            description,
            gait,
            plan.variant.config(),
            realise_gap(spec.gap, plan),
            settings,
            frame_callback=monitor,
        )
        row.update(
            status=STATUS_OK,
            steps_walked=result.steps_walked,
            reached_horizon=result.steps_walked >= spec.horizon_steps and not result.fell,
            fell=result.fell,
            fall_reason=result.fall_reason,
            fall_kind=fall_kind(result.fall_reason),
            time_to_fall=result.time if result.fell else math.nan,
            sim_time=result.time,
            pelvis_roll_rms_deg=math.degrees(result.pelvis_roll_rms),
            pelvis_pitch_rms_deg=math.degrees(result.pelvis_pitch_rms),
            max_cop_excursion=monitor.max_ratio,
            cop_excursion_p95=monitor.ratio_p95,
            cop_edge_time=monitor.edge_time,
            max_cop_x=monitor.max_x,
            max_cop_y=monitor.max_y,
            faults=result.faults,
        )
        if result.torso_family is not None:
            row.update(
                torso_mass_scale_estimate=result.torso_family["torso_mass_scale_estimate"],
                torso_family_member=result.torso_family["member"],
                torso_family_covered=result.torso_family["covered"],
            )
    except Exception as error:  # a failing rollout is a result, not the end of the campaign
        row["error"] = f"{type(error).__name__}: {error}".splitlines()[0]
        logger.warning("rollout %d failed:\n%s", index, traceback.format_exc())
    row["wall_time"] = time.perf_counter() - start
    return row


def error_row(spec: CampaignSpec, index: int, message: str = "") -> dict[str, Any]:
    """The row of rollout ``index`` with status ``error`` and every result column empty."""
    row: dict[str, Any] = {name: _empty(kind) for name, kind in row_columns(spec).items()}
    row.update(spec_hash=spec.content_hash, index=index, status=STATUS_ERROR, error=message)
    return row


def _empty(kind: str) -> Any:
    """The value of a column not (yet) set: NaN, -1, False or ''."""
    return {"float64": math.nan, "int64": -1, "bool": False, "string": ""}[kind]


def rows_equal(a: dict[str, Any], b: dict[str, Any], ignore: tuple[str, ...] = ("wall_time",)) -> bool:
    """Bit-identical rows (NaN equals NaN), ignoring the columns in ``ignore``."""
    if a.keys() != b.keys():
        return False
    for key in a:
        if key in ignore:
            continue
        x, y = a[key], b[key]
        if isinstance(x, float) and isinstance(y, float) and np.isnan(x) and np.isnan(y):
            continue
        if x != y:
            return False
    return True
