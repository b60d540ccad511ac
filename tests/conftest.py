"""Shared fixtures: the default description, its models, the shipped gait and the one-leg
balance pose, built once per session."""

from __future__ import annotations

import importlib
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
