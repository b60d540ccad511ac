"""Shared fixtures: the default description, its models and the shipped gait, built once per
session."""

from __future__ import annotations

import pytest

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
