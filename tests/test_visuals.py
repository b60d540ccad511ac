"""The visual model (exostab.model.visuals) is visual only: the simulated geometry, masses and
inertias are those of the model without it, and so is the motion; the user's figure has the
user's size; the terrain is drawn without coplanar faces."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from exostab.model.anthropometry import segment_properties, total_mass_fraction
from exostab.model.description import load_description
from exostab.model.mjcf import build_mujoco_model
from exostab.model.patient import Patient, patient_description
from exostab.model.visuals import COLLISION_GROUP, DENSITY, TILE_INSET, TILE_LIFT, VISUAL_GROUP
from exostab.sim.reality_gap import load_reality_gap, sample_gap

GEOM_FIELDS = (
    "type",
    "size",
    "pos",
    "quat",
    "contype",
    "conaffinity",
    "friction",
    "solref",
    "solimp",
    "margin",
    "gap",
    "condim",
    "priority",
)
BODY_FIELDS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos", "body_quat")


def _models(description, **options):
    """The hardware-profile model (tiles, flexible joints, link collisions) with and without the
    visuals."""
    realisation = sample_gap(load_reality_gap("hardware"), 1)
    simulated = realisation.description(description)
    base = realisation.simulation_options(collision_links=True)
    assert base.visuals and base.terrain is not None and base.terrain.tiles
    with_visuals = build_mujoco_model(simulated, options=base)
    without = build_mujoco_model(simulated, options=dataclasses.replace(base, visuals=False))
    return with_visuals, without


def _colliding(model):
    return [i for i in range(model.ngeom) if model.geom_contype[i] or model.geom_conaffinity[i]]


@pytest.fixture(scope="module")
def models(description):
    return _models(description)


def test_collision_geometry_masses_and_inertias_are_unchanged(models):
    drawn, plain = models
    assert drawn.ngeom > plain.ngeom + 30  # the visuals are there, the user's figure too
    assert drawn.geom("visual_user_head").id >= 0
    assert (drawn.nbody, drawn.nq, drawn.nv, drawn.nu) == (plain.nbody, plain.nq, plain.nv, plain.nu)
    ours, theirs = _colliding(drawn), _colliding(plain)
    assert len(ours) == len(theirs) > 20
    for i, j in zip(ours, theirs, strict=True):
        assert drawn.geom(i).name == plain.geom(j).name
        assert drawn.body(drawn.geom_bodyid[i]).name == plain.body(plain.geom_bodyid[j]).name
        for name in GEOM_FIELDS:
            np.testing.assert_array_equal(
                getattr(drawn, f"geom_{name}")[i], getattr(plain, f"geom_{name}")[j]
            )
        if drawn.geom(i).name != "floor":  # the floor plane is drawn as it is simulated
            assert drawn.geom_group[i] == int(COLLISION_GROUP)
    for name in BODY_FIELDS:
        np.testing.assert_array_equal(getattr(drawn, name), getattr(plain, name))
    np.testing.assert_array_equal(drawn.dof_armature, plain.dof_armature)
    added = [i for i in range(drawn.ngeom) if drawn.geom(i).name.startswith("visual_")]
    assert len(added) == drawn.ngeom - plain.ngeom
    assert all(drawn.geom_contype[i] == drawn.geom_conaffinity[i] == 0 for i in added)
    assert all(drawn.geom_group[i] == int(VISUAL_GROUP) for i in added)


def test_the_motion_is_the_same_to_the_bit(models):
    """Random torques from the standing pose, through a fall onto the tiles (soles, links and
    ground in contact): the same qpos at every step with and without the visuals."""
    trajectories = []
    for model in models:
        data = mujoco.MjData(model)
        mujoco.mj_resetDataKeyframe(model, data, 0)
        rng = np.random.default_rng(0)
        qpos = []
        for _ in range(600):
            data.ctrl[:] = rng.uniform(-1.0, 1.0, model.nu) * model.actuator_ctrlrange[:, 1] * 0.3
            mujoco.mj_step(model, data)
            qpos.append(data.qpos.copy())
        trajectories.append((np.array(qpos), data.ncon))
    assert trajectories[0][1] > 0
    np.testing.assert_array_equal(trajectories[0][0], trajectories[1][0])


def _standing(description):
    model = build_mujoco_model(description)
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    return model, data


def _vertex_z(model, data) -> float:
    head = model.geom("visual_user_head").id
    return float(data.geom_xpos[head][2] + model.geom_size[head][0])


def test_the_user_has_the_users_size():
    """Standing, the reference manikin's head top is at its stature above the soles (within 5 %:
    the legs are the exo's, whose lengths fit this user); a 1.60 m user's upper body (hips to
    vertex) is 1.60 / 1.75 of it (the exo's legs do not change with the user, so the whole
    figure does not scale); the thigh's radius holds de Leva's thigh mass at the body's density."""
    model, data = _standing(load_description("atalante_loaded"))
    sole = model.geom("left_sole_box").id
    sole_bottom = data.geom_xpos[sole][2] - model.geom_size[sole].min()
    assert _vertex_z(model, data) - sole_bottom == pytest.approx(1.75, rel=0.05)
    upper_body = {}
    for mass, height in ((65.8, 1.75), (50.0, 1.60)):
        # Through a reality gap's realisation (its name carries a suffix), as walks build it.
        plant = sample_gap(load_reality_gap("hardware"), 0).description(
            patient_description(Patient(mass=mass, height=height))
        )
        model, data = _standing(plant)
        hip = data.xpos[model.body("LeftSagittalHipLink").id][2]
        upper_body[height] = _vertex_z(model, data) - hip
        thigh = model.geom("visual_left_thigh").id
        length = 2.0 * model.geom_size[thigh][1]
        thigh_mass = segment_properties("thigh", mass / total_mass_fraction("male"), height, "male").mass
        radius = np.sqrt(thigh_mass / (DENSITY * np.pi * length))
        assert model.geom_size[thigh][0] == pytest.approx(radius, rel=1e-5)
    assert upper_body[1.60] / upper_body[1.75] == pytest.approx(1.60 / 1.75, rel=0.02)


def test_the_empty_exoskeleton_has_no_user():
    model = build_mujoco_model(load_description("atalante_empty"))
    names = [model.geom(i).name for i in range(model.ngeom)]
    assert "visual_left_foot_plate" in names
    assert not any("user" in name or "thigh" in name for name in names)


def test_tiles_are_drawn_inset_and_lifted(models):
    drawn, _ = models
    tiles = [i for i in range(drawn.ngeom) if drawn.geom(i).name.startswith("tile_")]
    for i in tiles[:20]:
        visual = drawn.geom(f"visual_{drawn.geom(i).name}").id
        np.testing.assert_allclose(drawn.geom_size[visual][:2], drawn.geom_size[i][:2] - TILE_INSET)
        normal = np.zeros(9)
        mujoco.mju_quat2Mat(normal, drawn.geom_quat[i])
        lift = (drawn.geom_pos[visual] - drawn.geom_pos[i]) @ normal.reshape(3, 3)[:, 2]
        assert lift == pytest.approx(TILE_LIFT, abs=1e-6)
