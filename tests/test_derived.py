"""Tables derived from a gait on a model are shared by exact content (exostab.gait.derived)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from exostab.control.feedforward import TorqueFeedforward
from exostab.gait.derived import content_key, derived
from exostab.gait.gait_file import load_gait
from exostab.gait.library import default_gait_path
from exostab.model.description import load_description


def _one_ulp_later(gait):
    domain = gait.domains[0]
    coefficients = domain.joint_coefficients.copy()
    coefficients[0, 1] = np.nextafter(coefficients[0, 1], np.inf)
    return dataclasses.replace(
        gait, domains=(dataclasses.replace(domain, joint_coefficients=coefficients), *gait.domains[1:])
    )


def test_the_key_is_the_content(description, gait):
    again = load_description("atalante_loaded")
    reloaded = load_gait(default_gait_path(), again.joint_names)
    assert content_key(reloaded, again) == content_key(gait, description)
    assert content_key(_one_ulp_later(gait), description) != content_key(gait, description)
    renamed = dataclasses.replace(description, name=description.name + "-other")
    assert content_key(gait, renamed) != content_key(gait, description)


def test_a_table_is_built_once_per_content(description, gait):
    calls = []

    def build():
        calls.append(1)
        return object()

    first = derived("test-kind", gait, description, build)
    assert derived("test-kind", gait, description, build) is first and len(calls) == 1
    assert derived("test-kind", _one_ulp_later(gait), description, build) is not first
    assert len(calls) == 2


def test_the_shared_feedforward_is_the_fresh_one_and_read_only(description, gait):
    shared = TorqueFeedforward.shared_from_gait(gait, description)
    fresh = TorqueFeedforward.from_gait(gait, description)
    assert np.array_equal(shared.tau, fresh.tau)
    for stance, table in fresh.torques.items():
        assert np.array_equal(shared.torques[stance], table)
        with pytest.raises(ValueError, match="read-only"):
            shared.torques[stance][0, 0] = 0.0
