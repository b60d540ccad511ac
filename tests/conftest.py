"""Shared fixtures: the default description, its models, the shipped gait and the one-leg
balance pose, built once per session; and, under pytest-xdist, one compile of the walk's
kernels for all the workers (below)."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from exostab.experiments.balance_pose import BalancePose, solve_balance_pose
from exostab.gait.gait_file import Gait, load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import ExoDescription, load_description
from exostab.model.mjcf import build_mujoco_model


@pytest.fixture(scope="session")
def description() -> ExoDescription:
    return load_description("atalante_loaded")


@pytest.fixture(scope="session")
def mujoco_model(description):
    return build_mujoco_model(description)


@pytest.fixture(scope="session")
def gait(description) -> Gait:
    """The shipped default gait."""
    return load_gait(default_gait_path(), description.joint_names)


@pytest.fixture(scope="session")
def balance_pose(description) -> BalancePose:
    """The static one-leg balance pose (paper Fig. 8) of the default description: an NLP solve,
    shared by the balance-pose tests and the single-support rigs."""
    return solve_balance_pose(description)


@pytest.fixture(scope="module")
def benchmark(request):
    """The script ``benchmarks/<BENCHMARK>.py`` of the requesting test module (its ``BENCHMARK``
    name), imported with ``benchmarks/`` on ``sys.path`` (the scripts import each other)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.syspath_prepend(str(Path(__file__).resolve().parents[1] / "benchmarks"))
        yield importlib.import_module(request.module.BENCHMARK)


# One compile for all the xdist workers. On an empty numba cache every worker compiles the
# controller kernel itself (≈ 14 s each, side by side on the cores). Instead the controller
# process starts `exostab compile-kernels` once, in the background, holding a lock; the workers
# run first the test modules that never call the controller kernel, and wait for the lock before
# the first test of a module that does. Only the order and the wait change: a test misfiled
# below still passes (it compiles the kernel itself), and without xdist (-n 0) nothing happens.
KERNEL_MODULES = frozenset(
    {
        "test_campaign.py",
        "test_compiled_controller.py",
        "test_controller.py",
        "test_envs.py",
        "test_faults.py",
        "test_foot_sensors.py",
        "test_phase_lock.py",
        "test_posture_trim.py",
        "test_replay.py",
        "test_standing_calibration.py",
        "test_terrain_diagnosis.py",
        "test_touchdown_vault_benchmark.py",
        "test_walking.py",
        "test_warmup.py",
    }
)
"""The test modules with a test that walks through the compiled controller (measured with a
wrapper on ``kernel.controller_tick`` over the fast suite, 2026-12-24)."""

_WARMUP_LOCK = "EXOSTAB_TEST_WARMUP_LOCK"
_WARMUP_WAIT = 300.0  # [s] at most; then the worker compiles on its own


def pytest_configure(config):
    if hasattr(config, "workerinput") or config.getoption("dist", "no") == "no":
        return
    try:
        import fcntl
    except ImportError:  # no flock (Windows): every worker compiles on its own
        return
    directory = Path(tempfile.mkdtemp(prefix="exostab-warmup-"))
    lock = directory / "lock"
    with lock.open("w") as handle:
        # The child inherits the locked descriptor: the lock is held until it exits.
        fcntl.flock(handle, fcntl.LOCK_EX)
        with (directory / "log").open("w") as log:
            config._exostab_warmup = (
                directory,
                subprocess.Popen(
                    [sys.executable, "-m", "exostab", "compile-kernels"],
                    stdin=subprocess.DEVNULL,
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    pass_fds=(handle.fileno(),),
                    start_new_session=True,
                ),
            )
    os.environ[_WARMUP_LOCK] = str(lock)


def pytest_unconfigure(config):
    warmup = getattr(config, "_exostab_warmup", None)
    if warmup is not None:
        directory, process = warmup
        process.terminate()  # still compiling only if the run ended first (e.g. a few tests chosen)
        process.wait()
        shutil.rmtree(directory, ignore_errors=True)


def pytest_collection_modifyitems(config, items):
    if os.environ.get(_WARMUP_LOCK):
        items.sort(key=lambda item: item.path.name in KERNEL_MODULES)  # stable: the order within stays


_waited = False


def pytest_runtest_setup(item):
    global _waited
    lock = os.environ.get(_WARMUP_LOCK)
    if _waited or not lock or item.path.name not in KERNEL_MODULES:
        return
    _waited = True
    import fcntl

    deadline = time.monotonic() + _WARMUP_WAIT
    with open(lock) as handle:
        while time.monotonic() < deadline:
            try:
                fcntl.flock(handle, fcntl.LOCK_SH | fcntl.LOCK_NB)
                return
            except BlockingIOError:
                time.sleep(0.05)
