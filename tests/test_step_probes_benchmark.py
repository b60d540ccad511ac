"""benchmarks/step_probes.py's inputs are checked before any walk starts, and each probe refuses
a controller it cannot patch."""

from __future__ import annotations

import math

import pytest

BENCHMARK = "step_probes"
"""benchmarks/step_probes.py, imported by the ``benchmark`` fixture (conftest.py)."""

GOOD = ["--probe", "hold", "--variant", "a=on/foot_placement"]


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["--variant", "a=on/foot_placement"], "--probe"),
        (["--probe", "hold"], "--variant"),
        ([*GOOD, "--pushes", "0"], "--pushes"),
        ([*GOOD, "--directions", "up"], "--directions"),
        ([*GOOD, "--probe", "lateral_timing"], "--probe"),  # built in since (phase_lock_lateral_gain)
    ],
)
def test_bad_arguments_are_refused_before_any_walk(benchmark, argv, field, capsys):
    with pytest.raises(SystemExit):
        benchmark.main(argv)
    assert field in capsys.readouterr().err


def test_a_controller_without_what_a_probe_patches_is_refused(benchmark):
    class Controller:
        placement = None

    with pytest.raises(SystemExit, match="--variant: .*foot_placement"):
        benchmark.hold_landing_offset(Controller())


@pytest.mark.parametrize("probe", ["double_support_hold", "handover_hold"])
def test_the_swing_holds_refuse_a_controller_without_placement_or_phase_lock(benchmark, probe):
    class Controller:
        placement = None
        phase_lock = None

    with pytest.raises(SystemExit, match="--variant: .*foot_placement"):
        getattr(benchmark, probe)(Controller())
    Controller.placement = object()
    with pytest.raises(SystemExit, match="--variant: .*phase_lock"):
        getattr(benchmark, probe)(Controller())


@pytest.mark.slow
def test_the_double_support_hold_leaves_an_unpushed_walk_alone_and_holds_after_a_stall(benchmark):
    """Unpushed, the estimated capture point clears the heel edge at every touchdown, so the
    probe's swing is the shipped one (the same landings); a backward push late in a stance
    makes the next touchdown a stall, and the probe holds the rear foot down after it."""
    from exostab.sim.push import Push

    held = []

    def probed(controller):
        controller = benchmark.double_support_hold(controller)
        place = controller._place_swing_foot

        def watched(*arguments):
            result = place(*arguments)
            held.append(controller.steps if controller._place_swing_foot_state["holding"] else -1)
            return result

        controller._place_swing_foot = watched
        return controller

    walk = _pw_walker(benchmark)

    shipped, probe = walk((), None), walk((), probed)
    assert probe.steps_walked == shipped.steps_walked == 3
    for a, b in zip(shipped.steps, probe.steps, strict=True):
        assert abs(a.landing_x - b.landing_x) < 1e-6 and abs(a.landing_y - b.landing_y) < 1e-6
    assert max(held) == -1
    walk((Push(300.0, math.pi, 1.6, 0.2),), probed)
    assert max(held) >= 1


@pytest.mark.parametrize("probe", ["torso_swing", "torso_roll"])
def test_the_torso_probes_refuse_a_controller_without_placement(benchmark, probe):
    class Controller:
        placement = None

    with pytest.raises(SystemExit, match="--variant: .*foot_placement"):
        getattr(benchmark, probe)(Controller())


@pytest.mark.slow
def test_the_torso_swing_leaves_an_unpushed_walk_alone_and_tilts_after_a_push(benchmark):
    """Unpushed, the capture point's error stays inside the band (the leg swap's tick, when the
    estimate is still over the old sole, is skipped), so the probe's walk is the shipped one; a
    lateral push tilts the torso towards it (pushed left, rolled left: roll < 0)."""
    from exostab.sim.push import Push

    tilts = []

    def probed(controller):
        controller = benchmark.torso_swing(controller)
        step = controller.step

        def watched(reading, dt=None):
            command = step(reading, dt)
            tilts.append(controller._torso_state["tilt"].copy())
            return command

        controller.step = watched
        return controller

    walk = _pw_walker(benchmark)

    shipped, probe = walk((), None), walk((), probed)
    assert probe.steps_walked == shipped.steps_walked == 3
    for a, b in zip(shipped.steps, probe.steps, strict=True):
        assert abs(a.landing_x - b.landing_x) < 1e-9 and abs(a.landing_y - b.landing_y) < 1e-9
    assert max(abs(t).max() for t in tilts) == 0.0
    tilts.clear()
    walk((Push(300.0, math.pi / 2, 1.6, 0.2),), probed)
    assert min(t[0] for t in tilts) < -0.05


def _pw_walker(benchmark):
    """walk(pushes, wrap): 3 steps of the paper gait by Pw's readable controller on `ideal`,
    patched by ``wrap`` (None: as shipped)."""
    from exostab.control.controller import ControllerConfig
    from exostab.gait.gait_file import load_gait
    from exostab.gait.library import EXPERIMENT_GAIT, shipped_gait_path
    from exostab.model.description import load_description
    from exostab.sim.reality_gap import load_reality_gap, sample_gap
    from exostab.sim.walker import WalkSettings, simulate_walk

    description = load_description("atalante_loaded")
    gait = load_gait(shipped_gait_path(EXPERIMENT_GAIT), description.joint_names)
    _, ankle, hips, overrides = benchmark.parse_variant("Pw=@configs/controllers/ideal_pushes.toml")
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    realisation = sample_gap(load_reality_gap("ideal"), 0)

    def walk(pushes, wrap):
        settings = WalkSettings(steps=3, pushes=pushes, compiled=False)
        return simulate_walk(description, gait, config, realisation, settings, wrap_controller=wrap)

    return walk
