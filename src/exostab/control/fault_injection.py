"""Sensor-fault injection for the fault model (:mod:`exostab.control.fault_monitor`): the fault
kinds a reading can suffer, each with the flag the monitor must raise, and a seeded fuzzer that
replays recorded readings through the controller with faults injected.

Used by the tests (one kind at a time, in replays and in closed-loop walks through
``simulate_walk(inject=...)``), by the 10⁴-tick fuzz test and by ``benchmarks/fault_fuzz.py``
(10⁶ ticks).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from exostab.control.sensors import SensorReading
from exostab.model.description import quat_to_matrix
from exostab.model.rotations import quat_wxyz_from_rotation, rotation_from_rpy
from exostab.model.side import SIDES


@dataclass(frozen=True)
class FaultKind:
    """One way a reading goes wrong.

    corrupt(reading, previous, rng): corrupts ``reading`` in place (``previous``: the reading
    of the tick before, as the driver sent it) and returns False when this corruption is, by the
    fault model's rules, indistinguishable from a valid reading (e.g. a dead cell on a foot
    that then carries less than the dead-cell load), None or True otherwise; flags: the
    monitor must raise a flag starting with one of these on that tick (empty: no expectation,
    e.g. random garbage that may be harmless); needs_clean_previous: the kind copies
    ``previous`` (a stale or repeated packet), which must then have been a clean one for the
    expectation to hold; clock: the kind corrupts
    the time stamp, and right after a tick with a time flag two consistent stamps are a clock
    reset that the monitor re-anchors to (:attr:`FaultMonitor.clock_offset
    <exostab.control.fault_monitor.FaultMonitor.clock_offset>`), so the expectation holds only
    after a tick without one; lasting_detectable: False when the fault, lasting, is by the
    fault model's rules caught only on its first ticks (an ankle encoder's sign flip passes the
    jump rule once held long enough, and no IMU sits below the ankle: docs/faults.md, Known
    limits), so inside a burst only its first tick is expected to be flagged."""

    name: str
    corrupt: Callable[[SensorReading, SensorReading, np.random.Generator], bool | None]
    flags: tuple[str, ...]
    needs_clean_previous: bool = False
    clock: bool = False
    lasting_detectable: bool = True


def _loaded(reading: SensorReading) -> str:
    return max(SIDES, key=lambda side: float(reading.load_cells[side][:, 2].sum()))


def _unloaded(reading: SensorReading) -> str:
    return min(SIDES, key=lambda side: float(reading.load_cells[side][:, 2].sum()))


def _flip_largest_joint(reading: SensorReading, previous: SensorReading, rng: np.random.Generator) -> None:
    q = reading.joint_positions
    index = int(np.argmax(np.abs(q)))
    q[index] = -q[index]


def _tilt_tibia(reading: SensorReading, previous: SensorReading, rng: np.random.Generator) -> None:
    quat = reading.imus[f"{SIDES[int(rng.integers(2))]}_tibia_imu"].quat
    quat[:] = quat_wxyz_from_rotation(quat_to_matrix(quat) @ rotation_from_rpy((0.5, 0.0, 0.0)))


def _shear(cells: np.ndarray) -> float:
    return math.hypot(float(cells[:, 0].sum()), float(cells[:, 1].sum()))


def _negative_load(reading: SensorReading, previous: SensorReading, rng: np.random.Generator) -> None:
    # A pull no friction on the sole's sides can explain (FaultConfig.shear_friction = 1.5).
    cells = reading.load_cells[SIDES[int(rng.integers(2))]]
    cells[:, 2] = -(100.0 + 2.0 * _shear(cells)) / 4.0


def _dead_cell(reading: SensorReading, previous: SensorReading, rng: np.random.Generator) -> bool:
    cells = reading.load_cells[_loaded(reading)]
    cells[int(rng.integers(4))] = 0.0
    return float(cells[:, 2].sum()) > 200.0  # FaultConfig.dead_cell_load


def _negative_cell(reading: SensorReading, previous: SensorReading, rng: np.random.Generator) -> None:
    # Enough pull that the foot's sum fails the load rule whatever the other (valid) cells read
    # (with FaultConfig's cell_tension = 4 and shear_friction = 1.5).
    cells = reading.load_cells[_loaded(reading)]
    cells[int(rng.integers(4)), 2] = -(6.0 * abs(float(cells[:, 2].sum())) + 7.0 * _shear(cells) + 300.0)


def _set(view_of: Callable[[SensorReading], np.ndarray], value: float) -> Callable:
    def corrupt(reading: SensorReading, previous: SensorReading, rng: np.random.Generator) -> None:
        view = view_of(reading)
        view[int(rng.integers(view.size))] = value

    return corrupt


def _garbage(reading: SensorReading, previous: SensorReading, rng: np.random.Generator) -> None:
    values = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e-300, -0.0, 0.0, 1e4, -1e4)
    for _ in range(int(rng.integers(1, 4))):
        index = int(rng.integers(reading.buffer.size))
        reading.buffer[index] = (
            values[int(rng.integers(len(values)))] if rng.random() < 0.7 else rng.normal(0, 1e3)
        )


FAULT_KINDS: tuple[FaultKind, ...] = (
    FaultKind("nan_joint", _set(lambda r: r.joint_positions, math.nan), ("nan:joint_positions",)),
    FaultKind("inf_velocity", _set(lambda r: r.joint_velocities, math.inf), ("nan:joint_velocities",)),
    FaultKind("spike_velocity", _set(lambda r: r.joint_velocities, 1e3), ("spike:joint_velocities",)),
    # A flip that lasts passes the jump rule once the encoder may have moved that far; on the hip
    # and knee joints the IMU/encoder rule then flags it (documented: not on the ankles).
    FaultKind(
        "encoder_sign_flip",
        _flip_largest_joint,
        ("jump:joint_positions", "disagree:"),
        lasting_detectable=False,
    ),
    FaultKind(
        "zero_quat",
        lambda r, p, g: r.imus["pelvis_imu"].quat.__setitem__(slice(None), 0.0),
        ("quat_norm:imus.pelvis_imu",),
    ),
    FaultKind(
        "tiny_quat",
        lambda r, p, g: r.imus["left_tibia_imu"].quat.__setitem__(slice(None), 1e-200),
        ("quat_norm:imus.left_tibia_imu",),
    ),
    FaultKind(
        "double_quat", lambda r, p, g: r.imus["pelvis_imu"].quat.__imul__(2.0), ("quat_norm:imus.pelvis_imu",)
    ),
    FaultKind("nan_gyro", _set(lambda r: r.imus["pelvis_imu"].gyro, math.nan), ("nan:imus.pelvis_imu.gyro",)),
    FaultKind("imu_encoder", _tilt_tibia, ("disagree:",)),
    FaultKind("time_inf", lambda r, p, g: r.buffer.__setitem__(0, math.inf), ("time:nonfinite",), clock=True),
    FaultKind("time_nan", lambda r, p, g: r.buffer.__setitem__(0, math.nan), ("time:nonfinite",), clock=True),
    FaultKind("time_far", lambda r, p, g: r.buffer.__setitem__(0, r.time + 1e9), ("time:jump",), clock=True),
    FaultKind(
        "time_backwards",
        lambda r, p, g: r.buffer.__setitem__(0, r.time - 0.01),
        ("time:backwards",),
        clock=True,
    ),
    FaultKind(
        "repeated",
        lambda r, p, g: r.buffer.__setitem__(slice(None), p.buffer),
        ("time:repeated",),
        needs_clean_previous=True,
    ),
    FaultKind(
        "stale",
        lambda r, p, g: r.buffer.__setitem__(slice(1, None), p.buffer[1:]),
        ("stale",),
        needs_clean_previous=True,
    ),
    FaultKind(
        "cells_4999",
        lambda r, p, g: r.load_cells[_unloaded(r)].__setitem__((slice(None), 2), 4999.0),
        ("implausible_load:",),
    ),
    FaultKind(
        "saturated_cell", _set(lambda r: r.load_cells[_loaded(r)][:, 2], 12000.0), ("saturated_cell:",)
    ),
    FaultKind("negative_load", _negative_load, ("negative_load:",)),
    FaultKind("negative_cell", _negative_cell, ("negative_cell:", "negative_load:")),
    FaultKind(
        "dead_cell",
        _dead_cell,
        # Zeroing a cell moves the foot's load: a cell in tension may then pull beyond the rule.
        ("dead_cell:", "negative_cell:", "negative_load:"),
    ),
    FaultKind("garbage", _garbage, ()),
)
"""Every fault kind, by name in :data:`FAULTS`."""
FAULTS = {kind.name: kind for kind in FAULT_KINDS}


REJECTED = ("time:backwards", "time:repeated")
"""Flags of a packet rejected as a whole for its time stamp (every value replaced by the last
valid one): whatever else was wrong with it is then handled too."""


@dataclass
class FuzzReport:
    """What :func:`fuzz` saw: ticks run, faults injected, injected faults whose flag was not
    raised on their tick (missed; with up to 20 examples), exceptions raised by the controller,
    ticks whose command before the final clip was non-finite, ticks whose torques left the
    limits, and the ticks spent in each fault mode."""

    ticks: int = 0
    injected: int = 0
    missed: int = 0
    missed_examples: list[str] = field(default_factory=list)
    exceptions: int = 0
    exception_examples: list[str] = field(default_factory=list)
    non_finite_requested: int = 0
    out_of_limits: int = 0
    modes: dict[str, int] = field(default_factory=dict)
    by_kind: dict[str, int] = field(default_factory=dict)


def fuzz(
    controller,
    torque_limit: np.ndarray,
    sequences: Sequence[Sequence[SensorReading]],
    ticks: int,
    seed: int,
    probability: float = 0.3,
    kinds: Sequence[FaultKind] = FAULT_KINDS,
    progress: Callable[[int], None] | None = None,
    burst_probability: float = 0.002,
    burst_ticks: tuple[int, int] = (10, 200),
    quiet_ticks: int = 450,
) -> FuzzReport:
    """Replay ``sequences`` of recorded readings (each from the start, the controller reset at
    its first time stamp, cycling until ``ticks`` ticks) through ``controller`` (``reset``,
    ``step(reading, dt) -> command`` with ``requested``), injecting on each tick with
    ``probability`` a fault of a kind drawn uniformly from ``kinds`` (seeded by ``seed``); and,
    so that the safe state and the recovery are exercised too, starting with
    ``burst_probability`` per tick a burst of ``burst_ticks`` (uniform, both included)
    consecutive faulty ticks of one kind (not a clock kind: a clock that stays off is a clock
    reset, which the monitor re-anchors to; nor one that copies the previous reading), followed
    by ``quiet_ticks`` clean ones (longer than the recovery and the resume: under 30 % of
    faulty ticks the controller would otherwise stay in safe state, as it should)."""
    rng = np.random.default_rng(seed)
    burst_kinds = [kind for kind in kinds if not kind.clock and not kind.needs_clean_previous]
    burst_kind: FaultKind | None = None
    burst_left = quiet_left = 0
    report = FuzzReport()
    sequence_index = 0
    position = 0
    previous_clean = previous_time_fault = False
    previous: SensorReading | None = None
    while report.ticks < ticks:
        sequence = sequences[sequence_index % len(sequences)]
        if position == 0:
            controller.reset(sequence[0].time)
            previous, previous_clean, previous_time_fault = None, False, False
        reading = sequence[position]
        kind = None
        detectable = True
        if position == 0:  # a first reading has nothing to compare with
            burst_left = quiet_left = 0
        elif burst_left > 0:
            kind, burst_left = burst_kind, burst_left - 1
            detectable = kind.lasting_detectable
            if burst_left == 0:
                quiet_left = quiet_ticks
        elif quiet_left > 0:
            quiet_left -= 1
        elif burst_kinds and rng.random() < burst_probability:
            burst_kind = burst_kinds[int(rng.integers(len(burst_kinds)))]
            burst_left = int(rng.integers(burst_ticks[0], burst_ticks[1] + 1)) - 1
            kind = burst_kind
            if burst_left == 0:
                quiet_left = quiet_ticks
        elif rng.random() < probability:
            kind = kinds[int(rng.integers(len(kinds)))]
            if kind.needs_clean_previous and not (previous is not None and previous_clean):
                kind = None
        sent = reading
        if kind is not None:
            sent = reading.copy()
            detectable &= kind.corrupt(sent, previous if previous is not None else reading, rng) is not False
            report.injected += 1
            report.by_kind[kind.name] = report.by_kind.get(kind.name, 0) + 1
        try:
            command = controller.step(sent, 0.001)
        except Exception as error:  # noqa: BLE001 - the fuzzer counts every exception
            report.exceptions += 1
            if len(report.exception_examples) < 20:
                report.exception_examples.append(f"tick {report.ticks} ({kind and kind.name}): {error!r}")
            controller.reset(reading.time)
            command = None
        if command is not None:
            status = command.status
            report.modes[status.mode] = report.modes.get(status.mode, 0) + 1
            if not np.all(np.isfinite(command.requested)):
                report.non_finite_requested += 1
            if not np.all(np.abs(command.torques) <= torque_limit):
                report.out_of_limits += 1
            if (
                kind is not None
                and kind.flags
                and detectable
                and not (kind.clock and previous_time_fault)
                and not any(flag.startswith(kind.flags + REJECTED) for flag in status.faults)
            ):
                report.missed += 1
                if len(report.missed_examples) < 20:
                    report.missed_examples.append(f"tick {report.ticks}: {kind.name} gave {status.faults}")
            previous_clean = not status.faults
            previous_time_fault = any(flag.startswith("time:") for flag in status.faults)
        previous = sent
        report.ticks += 1
        position += 1
        if position == len(sequence):
            position = 0
            sequence_index += 1
        if progress is not None and report.ticks % 1000 == 0:
            progress(report.ticks)
    return report
