"""Shared fixtures: the default description and its models, built once per session."""

from __future__ import annotations

import pytest

from exostab.model.description import ExoDescription, load_description
from exostab.model.mjcf import build_mujoco_model


@pytest.fixture(scope="session")
def description() -> ExoDescription:
    return load_description("atalante_loaded")


@pytest.fixture(scope="session")
def mujoco_model(description):
    return build_mujoco_model(description)
