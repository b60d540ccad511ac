"""Hanging-leg rig (paper Fig. 7): the swing-foot IK keeps the foot flat while the shank moves."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from exostab.cli.main import main
from exostab.experiments.hanging_leg import angle_statistics, run_hanging_leg


def test_angle_statistics_on_synthetic_data():
    time = np.linspace(0.0, 2.0, 2001)
    roll = 0.1 * np.sin(2 * math.pi * time)
    pitch = np.full_like(time, -0.05)
    stats = angle_statistics(roll, pitch)
    assert math.isclose(stats.roll_max, 0.1, rel_tol=1e-6)
    assert math.isclose(stats.roll_rms, 0.1 / math.sqrt(2), rel_tol=1e-3)
    assert math.isclose(stats.pitch_max, 0.05) and math.isclose(stats.pitch_rms, 0.05)
    assert math.isclose(stats.roll_range, 0.2, rel_tol=1e-6) and stats.pitch_range == 0.0


@pytest.mark.slow  # two 4 s runs; the IK itself is checked fast in test_controller.py
def test_ik_keeps_the_foot_flat_while_the_shank_sweeps(description):
    with_ik = run_hanging_leg(description, "ik", seed=0, duration=4.0)
    without = run_hanging_leg(description, "joint", seed=0, duration=4.0)
    assert with_ik.shank.roll_range > math.radians(8.0) and with_ik.shank.pitch_range > math.radians(8.0)
    assert with_ik.foot.roll_max < math.radians(1.0) and with_ik.foot.pitch_max < math.radians(1.0)
    assert without.foot.roll_max > 5 * with_ik.foot.roll_max
    assert without.foot.pitch_max > 5 * with_ik.foot.pitch_max


@pytest.mark.slow  # the same two 4 s runs, through the catalogue and a figure
def test_cli(tmp_path, capsys):
    assert main(["experiment", "hanging-leg", "--quick", "--out", str(tmp_path), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert (tmp_path / "hanging_leg.png").exists()
    assert {"ik", "joint"} <= set(payload["metrics"])
    assert payload["verdict"] == "matches"
