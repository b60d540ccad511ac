"""The foot-force reader's compiled path (persistent views of MuJoCo's contact array) gives the
numpy reference's sole wrenches bit for bit, at every tick of walks, and notices a contact array
that moves."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from exostab.control.controller import ControllerConfig
from exostab.errors import ExostabError
from exostab.sim.foot_sensors import ArenaContacts, FootForceReader
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk, walk_rig


class _CompareEveryTick:
    """A frame callback: the reader's captured wrenches (compiled) against the numpy reference
    of the same state, and the contact count, at every control tick."""

    def __init__(self) -> None:
        self.reader: FootForceReader | None = None
        self.ticks = self.ticks_in_contact = 0
        self.max_contacts = 0
        self.mismatches: list[tuple[int, float]] = []

    def bind_foot_reader(self, reader: FootForceReader) -> None:
        self.reader = reader

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        expected = self.reader.sole_wrenches_numpy(data)
        captured = self.reader.captured
        if not np.array_equal(captured, expected):
            self.mismatches.append((self.ticks, float(np.abs(captured - expected).max())))
        pairs = self.reader.contact_pairs
        assert np.array_equal(pairs, data.contact.geom)
        self.ticks += 1
        self.ticks_in_contact += bool(data.ncon)
        self.max_contacts = max(self.max_contacts, data.ncon)


@pytest.mark.parametrize("profile", ["ideal", "hardware"])
def test_captured_wrenches_equal_the_numpy_reference_every_tick(description, gait, profile, monkeypatch):
    # Check the contact array's address at every capture, not every 64th.
    monkeypatch.setattr(ArenaContacts, "VERIFY_EVERY", 1)
    compare = _CompareEveryTick()
    walk = simulate_walk(
        description,
        gait,
        ControllerConfig(),
        sample_gap(load_reality_gap(profile), 3),
        WalkSettings(steps=3),
        frame_callback=compare,
    )
    assert compare.ticks > 1000 and walk.steps_walked >= 2
    assert compare.ticks_in_contact == compare.ticks and compare.max_contacts >= 8  # both soles down
    assert compare.mismatches == []


def test_a_moved_contact_array_is_an_error(description, gait):
    rig = walk_rig(description, gait, sample_gap(load_reality_gap("ideal"), 0))
    arena = ArenaContacts(rig.model, rig.data)
    arena.verify(rig.data)  # the first call checks
    arena.address += 320  # as if MuJoCo had written this step's contacts elsewhere
    for _ in range(ArenaContacts.VERIFY_EVERY - 1):
        arena.verify(rig.data)  # not checked until the next 64th call
    with pytest.raises(ExostabError, match="moved the contact array"):
        arena.verify(rig.data)
    fresh = ArenaContacts(rig.model, rig.data)
    fresh.address += 320
    with pytest.raises(ExostabError, match="moved the contact array"):
        fresh.verify(rig.data)  # a moved array is noticed at the first capture


def test_a_state_without_contacts_reads_zero_and_binds_later(description, gait):
    rig = walk_rig(description, gait, sample_gap(load_reality_gap("ideal"), 0))
    model, data = rig.model, rig.data
    reader = FootForceReader(model, rig.plant)
    data.qpos[2] += 0.5  # lifted: no contact
    mujoco.mj_forward(model, data)
    assert data.ncon == 0
    assert np.array_equal(reader.sole_wrenches(data, out=np.ones((2, 6))), np.zeros((2, 6)))
    assert reader.contact_pairs.shape == (0, 2)
    data.qpos[2] -= 0.5
    mujoco.mj_forward(model, data)
    assert data.ncon > 0
    assert np.array_equal(reader.sole_wrenches(data), reader.sole_wrenches_numpy(data))
    assert np.abs(reader.sole_wrenches(data)[:, 2]).sum() > 500.0  # the robot's weight, on the soles
    with pytest.raises(ExostabError, match="data: expected a state with contacts"):
        data.qpos[2] += 0.5
        mujoco.mj_forward(model, data)
        ArenaContacts(model, data)
