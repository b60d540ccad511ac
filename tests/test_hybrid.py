"""Hybrid model: cycle consistency, relabeling in minimal coordinates, reset maps."""

from __future__ import annotations

import numpy as np
import pytest

from exostab.errors import ModelError
from exostab.gait.dynamics import build_floating_base_dynamics, qpos_from_coordinates
from exostab.gait.hybrid import (
    Domain,
    HybridSystem,
    relabel_coordinates,
    reset_map,
    swing_sole_height,
    symmetric_one_domain,
    two_domain_cycle,
)
from exostab.model.symmetry import mirror_qpos


@pytest.fixture(scope="module")
def dynamics(description):
    return build_floating_base_dynamics(description)


def random_coordinates(description, seed):
    rng = np.random.default_rng(seed)
    x = np.concatenate([rng.uniform(-1, 1, 3), rng.uniform(-0.4, 0.4, 3), rng.uniform(-0.15, 0.15, 12)])
    return x, rng.normal(size=18)


def test_inconsistent_cycle_is_rejected():
    with pytest.raises(ModelError, match="must be followed"):
        HybridSystem((Domain("a", "right"), Domain("b", "right")))
    with pytest.raises(ModelError):
        HybridSystem((Domain("a", "right"),))  # one domain without relabeling


@pytest.mark.parametrize("seed", range(5))
def test_relabeling_agrees_with_the_mujoco_mirror_and_is_an_involution(description, seed):
    x, xd = random_coordinates(description, seed)
    mirrored, mirrored_velocity = relabel_coordinates(description, x, xd)
    expected = mirror_qpos(qpos_from_coordinates(x), description)
    got = qpos_from_coordinates(mirrored)
    # Quaternions q and −q are the same rotation.
    sign = np.sign(got[3] * expected[3]) or 1.0
    np.testing.assert_allclose(got[:3], expected[:3], atol=1e-12)
    np.testing.assert_allclose(sign * got[3:7], expected[3:7], atol=1e-12)
    np.testing.assert_allclose(got[7:], expected[7:], atol=1e-12)
    back, back_velocity = relabel_coordinates(description, mirrored, mirrored_velocity)
    np.testing.assert_allclose(back, x)
    np.testing.assert_allclose(back_velocity, xd)


@pytest.mark.parametrize("seed", range(5))
def test_mirrored_state_swaps_the_sole_heights(description, dynamics, seed):
    """Up to the reference's sole asymmetry: both sole centres sit at y = −33 µm in their foot
    frame, so the mirrored sole is 66 µm off; a tilted foot turns that into < 66 µm height."""
    x, _ = random_coordinates(description, seed)
    right = Domain("r", "right")
    left = Domain("l", "left")
    mirrored = relabel_coordinates(description, x)
    assert abs(swing_sole_height(dynamics, right, x) - swing_sole_height(dynamics, left, mirrored)) < 6.6e-5


@pytest.mark.parametrize("seed", range(5))
def test_reset_leaves_the_next_stance_sole_at_rest(description, dynamics, seed):
    x, xd = random_coordinates(description, seed)
    for system in (two_domain_cycle(), symmetric_one_domain()):
        for index in range(len(system.domains)):
            x_post, xd_post = reset_map(dynamics, system, index, x, xd)
            next_stance = system.domains[(index + 1) % len(system.domains)].stance
            jacobian = np.array(dynamics.contact_jacobian[next_stance](x_post))
            assert np.abs(jacobian @ xd_post).max() < 1e-9 * max(1.0, np.abs(xd).max())
