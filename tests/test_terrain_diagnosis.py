"""simulate_walk's ``wrap_controller`` hook and benchmarks/terrain_diagnosis.py's heading probe and
summary."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.control.controller import ControllerConfig
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.model.description import load_description
from exostab.model.sim_options import Terrain, Tile
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import StepRecord, WalkSettings, first_landing_off_terrain, simulate_walk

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


def test_the_walk_runs_the_wrapped_controller_and_a_pass_through_wrapper_changes_nothing():
    _, plain = _walk()
    wrappers = []

    def zero(controller):
        wrappers.append(_ZeroTorques(controller))
        return wrappers[-1]

    _, limp = _walk(zero)
    assert wrappers and wrappers[0].ticks > 0
    assert limp.fell and not plain.fell  # the wrapper's (zero) torques are what the robot got
    # A wrapper that hands the controller back: the same walk.
    _, probed = _walk(lambda controller: controller)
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
            "left_tiles_at_step": None,
            "left_tiles": "",
        },
        {
            "steps": 30,
            "y_last": -0.4,
            "yaw_drift_deg": 5.0,
            "last_step_long": False,
            "stances": [(0.5, 0.1, 0.01)],
            "left_tiles_at_step": 9,
            "left_tiles": "side",
        },
        {
            "steps": 12,
            "y_last": 0.9,
            "yaw_drift_deg": 20.0,
            "last_step_long": True,
            "stances": [(-1.5, 0.3, 0.05)],
            "left_tiles_at_step": None,
            "left_tiles": "",
        },
    ]
    summary = benchmark.summarise(rows, 30)
    assert summary["success"] == 2 / 3 and summary["falls"] == 1 and summary["falls_after_long_step"] == 1
    assert abs(summary["finished_median_abs_y"] - 0.3) < 1e-12
    assert summary["finished_median_abs_yaw_drift_deg"] == 4.0
    assert (summary["all_steps_on_tiles"], summary["left_tiles_side"], summary["fell_on_tiles"]) == (1, 1, 1)
    down, level, up = summary["roll_bins"]
    assert (down["stances"], level["stances"], up["stances"]) == (2, 1, 0)
    assert abs(down["saturated"] - 0.4) < 1e-12 and abs(down["cop_outward_mm"] - 40.0) < 1e-9


def test_the_first_landing_off_the_tiles_is_found_sideways_or_past_their_end():
    tiles = tuple(
        Tile(x=0.5 + 0.25 * i, y=0.0, size_x=0.25, size_y=1.0, height=0.0, roll=0.0, pitch=0.0)
        for i in range(4)
    )
    terrain = Terrain(tiles=tiles)  # x in [0.375, 1.375], y in [-0.5, 0.5]

    def steps(*landings):
        return [StepRecord(k + 1, "left", 1.0, 0.0, 0.0, 0.0, 0.0, x, y) for k, (x, y) in enumerate(landings)]

    assert first_landing_off_terrain(terrain, steps((0.5, 0.1), (1.0, -0.4))) == (None, "")
    assert first_landing_off_terrain(terrain, steps((0.5, 0.1), (0.9, 0.6), (1.5, 0.0))) == (2, "side")
    assert first_landing_off_terrain(terrain, steps((0.5, 0.1), (1.5, 0.0))) == (2, "end")
    assert first_landing_off_terrain(None, steps((9.0, 9.0))) == (None, "")
    assert first_landing_off_terrain(Terrain(), steps((9.0, 9.0))) == (None, "")


def test_a_heading_gain_walks_the_controllers_own_heading_loop(benchmark, monkeypatch):
    seen = []

    class Stop(Exception):
        pass

    def capture(description, gait, config, realisation, settings, frame_callback=None):
        seen.append(config)
        raise Stop

    monkeypatch.setattr(benchmark, "simulate_walk", capture)
    for hips, gain in (("swing_reach", 0.0), ("swing_reach", 0.1), ("off", 0.3)):
        with pytest.raises(Stop):
            benchmark.walk_job(("ideal", 0, 4, "paper", hips, gain))
    assert not seen[0].heading
    assert seen[1].heading and seen[1].swing_reach and seen[1].heading_gain == 0.1
    assert seen[2].heading and not seen[2].swing_reach and seen[2].heading_gain == 0.3
