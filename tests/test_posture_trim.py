"""The posture trim (load-cell COP → pelvis reference) and the torque feedforward (issue 11,
beyond the hip regulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from exostab.cli.common import HIP_CHOICES
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.feedforward import TorqueFeedforward
from exostab.control.hip_regulator import HIP_COMPONENTS
from exostab.control.posture_trim import NominalCop, PostureTrim
from exostab.errors import ConfigError
from exostab.gait.check.machine import Machine
from exostab.gait.check.report import CheckTolerances
from exostab.gait.check.resampling import sample_domain
from exostab.model.load_cells import LoadCellArray
from exostab.model.symmetry import joint_relabeling
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk

CELLS_XY = np.array([[0.1, 0.05], [0.1, -0.05], [-0.1, 0.05], [-0.1, -0.05]])
CELLS = LoadCellArray(("a", "b", "c", "d"), np.column_stack([CELLS_XY, np.zeros(4)]))


def _cells_at(cop_xy: tuple[float, float], total: float = 1000.0) -> np.ndarray:
    """Corner forces (4, 3) [N] on CELLS_XY whose COP is ``cop_xy`` (bilinear split)."""
    u = 0.5 + cop_xy[0] / 0.2
    v = 0.5 + cop_xy[1] / 0.1
    weights = np.array([u * v, u * (1 - v), (1 - u) * v, (1 - u) * (1 - v)])
    forces = np.zeros((4, 3))
    forces[:, 2] = total * weights
    return forces


def _trim(gain: float = 0.5, limit: float = math.radians(3.0)) -> PostureTrim:
    nominal = NominalCop(np.array([0.0, 1.0]), np.array([[0.0, 0.01], [0.0, 0.01]]))
    return PostureTrim(nominal, height=0.85, gain=gain, limit=limit)


def _stride(trim: PostureTrim, cop_right, cop_left, ticks: int = 50) -> None:
    for stance, cop in (("right", cop_right), ("left", cop_left)):
        for k in range(ticks):
            trim.update(stance, k / ticks, _cells_at(cop), CELLS)
        trim.end_step()


def test_cop_behind_and_left_on_both_feet_leans_the_body_forward_and_right():
    # The nominal COP is y = +0.01 on the right sole, −0.01 on the left (mirrored).
    trim = _trim()
    _stride(trim, (-0.02, 0.01 + 0.004), (-0.02, -0.01 + 0.004))
    # 2 cm behind: the body must move +x, a forward lean (+pitch). 4 mm to the left: the body
    # must move −y, which +roll does.
    # Two updates: the first step alone (no partner yet), then the stride's mean.
    assert trim.pitch == pytest.approx(2 * 0.5 * 0.02 / 0.85, rel=1e-9)
    assert trim.roll == pytest.approx(2 * 0.5 * 0.004 / 0.85, rel=1e-9)


def test_a_cop_inward_on_both_soles_is_the_gait_width_not_a_lean():
    trim = _trim()
    # 5 mm inward on both soles (right sole: +y, left sole: −y); no lean. The first step, which
    # has no partner yet, moves the roll trim once; the strides after it do not.
    _stride(trim, (0.0, 0.015), (0.0, -0.015))
    after_first = trim.roll
    assert after_first == pytest.approx(0.5 * 0.005 / 0.85, rel=1e-9)
    for _ in range(3):
        _stride(trim, (0.0, 0.015), (0.0, -0.015))
    assert trim.roll == pytest.approx(after_first, abs=1e-12)
    assert abs(trim.pitch) < 1e-12


def test_trim_is_clipped_and_ignores_an_unloaded_foot():
    trim = _trim(gain=1.0, limit=0.01)
    for _ in range(5):
        _stride(trim, (-0.05, 0.01), (-0.05, -0.01))
    assert trim.pitch == pytest.approx(0.01)
    before = (trim.roll, trim.pitch)
    for k in range(20):
        trim.update("right", k / 20, _cells_at((0.05, 0.01), total=100.0), CELLS)
    trim.end_step()
    assert (trim.roll, trim.pitch) == before


def test_trim_refuses_a_non_positive_gain():
    with pytest.raises(ConfigError, match="gain"):
        _trim(gain=0.0)


def test_help_lists_every_hip_component():
    assert ", ".join(HIP_COMPONENTS) == HIP_CHOICES


def test_feedforward_is_the_checks_inverse_dynamics_and_its_mirror(description, gait):
    feedforward = TorqueFeedforward.from_gait(gait, description, samples=21)
    domain = gait.domains[0]
    sampled = sample_domain(
        Machine(description), domain, np.eye(4), 21, CheckTolerances().finite_difference_step
    )
    permutation, signs = joint_relabeling(description)
    for k in (0, 7, 20):
        tau = float(sampled.tau[k])
        np.testing.assert_allclose(feedforward.at(domain.stance, tau), sampled.torques[k], atol=1e-9)
        other = "left" if domain.stance == "right" else "right"
        np.testing.assert_allclose(
            feedforward.at(other, tau), signs * np.asarray(sampled.torques[k])[permutation], atol=1e-9
        )
    # Between samples: linear; past the step: held.
    middle = 0.5 * (sampled.tau[3] + sampled.tau[4])
    np.testing.assert_allclose(
        feedforward.at(domain.stance, middle), 0.5 * (sampled.torques[3] + sampled.torques[4]), atol=1e-9
    )
    np.testing.assert_allclose(feedforward.at(domain.stance, 1.3), sampled.torques[-1], atol=1e-9)


def test_feedforward_and_trim_off_leave_the_controller_unchanged(description, gait):
    plain = AnkleCompensationController(gait, description, ControllerConfig())
    assert plain.feedforward is None and plain.trim is None
    with_hips = ControllerConfig.from_components("on", "posture_trim,feedforward")
    assert with_hips.posture_trim and with_hips.feedforward and not with_hips.hip_roll


def test_feedforward_removes_the_cop_saturation_of_the_ideal_walk(description, gait):
    """Behaviour, not parameters: on the ideal profile the comfort gait's joint PD lags enough to
    saturate the COP filter late in each step; with the gait's torques fed forward it does not,
    and the pelvis tracks several times better."""
    gap = sample_gap(load_reality_gap("ideal"), 0)
    settings = WalkSettings(steps=5, log=True)
    plain = simulate_walk(description, gait, ControllerConfig(), gap, settings)
    fed = simulate_walk(description, gait, ControllerConfig(feedforward=True), gap, settings)
    assert plain.steps_walked == fed.steps_walked == 5
    assert plain.log["cop_saturated"].mean() > 0.05
    assert fed.log["cop_saturated"].mean() < 0.01
    assert fed.pelvis_pitch_rms < 0.3 * plain.pelvis_pitch_rms
