"""simulate_walk's ``wrap_controller`` hook and benchmarks/terrain_diagnosis.py's heading probe and
summary."""

from __future__ import annotations

import numpy as np

from exostab.control.controller import ControllerConfig
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.model.description import load_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk

BENCHMARK = "terrain_diagnosis"
"""benchmarks/terrain_diagnosis.py, imported by the ``benchmark`` fixture (conftest.py)."""


def _walk(wrap=None, steps: int = 2):
    description = load_description("atalante_loaded")
    gait = load_gait(gait_path("paper"), description.joint_names)
    realisation = sample_gap(load_reality_gap("ideal"), 0)
    result = simulate_walk(
        description, gait, ControllerConfig(), realisation, WalkSettings(steps=steps), wrap_controller=wrap
    )
    return description, result


class _ZeroTorques:
    """Delegates everything but the torques, which it zeroes."""

    def __init__(self, inner) -> None:
        self.inner, self.ticks = inner, 0

    def __getattr__(self, name):
        return getattr(self.inner, name)

    def tick(self, reading, dt) -> None:
        self.inner.tick(reading, dt)
        self.ticks += 1

    @property
    def torques(self) -> np.ndarray:
        return np.zeros_like(self.inner.torques)


def test_the_walk_runs_the_wrapped_controller_and_a_zero_gain_heading_probe_changes_nothing(benchmark):
    description, plain = _walk()
    wrappers = []

    def zero(controller):
        wrappers.append(_ZeroTorques(controller))
        return wrappers[-1]

    _, limp = _walk(zero)
    assert wrappers and wrappers[0].ticks > 0
    assert limp.fell and not plain.fell  # the wrapper's (zero) torques are what the robot got
    # The probe with gain 0 rebuilds the torques from the unclipped command: the same walk.
    _, probed = _walk(lambda controller: benchmark.HeadingProbe(controller, description, 0.0))
    assert (probed.steps_walked, probed.time, probed.pelvis_roll_rms) == (
        plain.steps_walked,
        plain.time,
        plain.pelvis_roll_rms,
    )


def test_summary_bins_stances_by_roll_and_counts_long_steps_before_falls(benchmark):
    rows = [
        {
            "steps": 30,
            "y_last": 0.2,
            "yaw_drift_deg": -3.0,
            "last_step_long": False,
            "stances": [(-2.0, 0.5, 0.03)],
        },
        {
            "steps": 30,
            "y_last": -0.4,
            "yaw_drift_deg": 5.0,
            "last_step_long": False,
            "stances": [(0.5, 0.1, 0.01)],
        },
        {
            "steps": 12,
            "y_last": 0.9,
            "yaw_drift_deg": 20.0,
            "last_step_long": True,
            "stances": [(-1.5, 0.3, 0.05)],
        },
    ]
    summary = benchmark.summarise(rows, 30)
    assert summary["success"] == 2 / 3 and summary["falls"] == 1 and summary["falls_after_long_step"] == 1
    assert abs(summary["finished_median_abs_y"] - 0.3) < 1e-12
    assert summary["finished_median_abs_yaw_drift_deg"] == 4.0
    down, level, up = summary["roll_bins"]
    assert (down["stances"], level["stances"], up["stances"]) == (2, 1, 0)
    assert abs(down["saturated"] - 0.4) < 1e-12 and abs(down["cop_outward_mm"] - 40.0) < 1e-9
