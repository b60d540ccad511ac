"""``exostab compile-kernels`` (exostab.sim.warmup) and the test suite's one compile for all the
xdist workers (tests/conftest.py)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from conftest import KERNEL_MODULES

from exostab.cli.main import main
from exostab.jit import HAVE_NUMBA


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
def test_compile_kernels_leaves_every_kernel_of_a_walk_with_machine_code(capsys):
    assert main(["compile-kernels", "--json"]) == 0
    report = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert report["numba"] and report["seconds"] > 0
    done = set(report["compiled"]) | set(report["loaded"])
    for name in (
        "exostab.control.kernel.controller_tick",
        "exostab.sim.reality_gap.sensor_model._read_into",
        "exostab.sim.foot_sensors._elliptic_wrenches",
        "exostab.sim.walker._fall_verdict",
    ):
        assert name in done, name
    # A second call in the same process runs and reports the same functions (numba's hit and miss
    # counts are per process and only grow, so this checks the report, not that nothing recompiled).
    assert main(["compile-kernels", "--json"]) == 0
    again = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert again["compiled"] == report["compiled"] and again["loaded"] == report["loaded"]


def test_compile_kernels_refuses_an_unknown_hip_component(capsys):
    assert main(["compile-kernels", "--hips", "phase_lock,hip_yaw"]) != 0
    error = capsys.readouterr().err
    assert "hips" in error and "hip_yaw" in error and len(error.strip().splitlines()) == 1


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_NUMBA, reason="numba is not installed")
def test_compile_kernels_with_the_phase_lock_compiles_its_specialisation_too():
    from exostab.control import kernel

    assert main(["compile-kernels", "--hips", "phase_lock"]) == 0
    # The COM estimate's scratch (lock_work): None for the default controller, an array with the
    # phase lock; one machine code per kind, both now compiled or loaded.
    kinds = {str(signature[-2]) for signature in kernel.controller_tick.signatures}
    assert "none" in kinds and any(kind.startswith("array") for kind in kinds), kinds


def test_compile_kernels_needs_no_optional_extra(monkeypatch, capsys):
    """`pip install .` has no gymnasium (the `env` extra): the command must not import it."""
    for name in [name for name in sys.modules if name == "gymnasium" or name.startswith("exostab.envs")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "gymnasium", None)  # any import of it now fails
    assert main(["compile-kernels"]) == 0


def test_the_modules_run_after_the_warmup_are_test_modules():
    tests = Path(__file__).resolve().parent
    assert "test_warmup.py" in KERNEL_MODULES  # this module compiles the kernels when alone
    for name in KERNEL_MODULES:
        assert (tests / name).is_file(), name
