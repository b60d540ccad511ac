"""Our MuJoCo model *behaves* like the AMBER lab reference in contact, not only in parameters.

Same masses and frames are not enough: a sole box on a massless body gets MuJoCo contact
regularisation from that body's ``body_invweight0`` and is about 2x softer than the same box on
the foot link. So, at seeded states with the soles in contact (sinks 0.5–3 mm, foot tilts up to
3°, random velocities), we compare what MuJoCo computes in both models: the contacts (count,
positions, frames, depths, parameters), the summed normal force and ``qacc`` under zero torque.

The fields listed in :data:`exostab.model.mjcf.REFERENCE_DEPARTURES` (solver options and the
actuator model) are harmonised first; every other option is required to be equal, so a new,
unlisted difference fails here.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from test_reference_model import REFERENCE_DIR, compile_reference

from exostab.model.description import load_description
from exostab.model.mjcf import REFERENCE_DEPARTURES, build_mujoco_model
from exostab.model.standing import standing_configuration

TOLERANCE = 1e-6
SEEDS = range(12)
OPTION_FIELDS_NOT_PHYSICS = {"disableflags", "enableflags"}  # set by the harness itself


@pytest.fixture(scope="module")
def models():
    path = REFERENCE_DIR / "loadedExo.xml"
    if not path.is_file():
        pytest.skip(f"reference model {path} not present (set EXOSTAB_REFERENCE_DIR to check it)")
    description = load_description("atalante_loaded")
    ours, reference = build_mujoco_model(description), compile_reference(path)
    for departure in REFERENCE_DEPARTURES:
        if departure.field.startswith("opt."):
            name = departure.field.removeprefix("opt.")
            setattr(reference.opt, name, getattr(ours.opt, name))
    # Zero torque: the reference's position servos would push even at ctrl = 0.
    for model in (ours, reference):
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    return description, ours, reference, standing_configuration(description).qpos


def _option_values(option: mujoco.MjOption) -> dict[str, np.ndarray]:
    names = [n for n in dir(option) if not n.startswith("_") and n not in OPTION_FIELDS_NOT_PHYSICS]
    values = {}
    for name in names:
        value = getattr(option, name)
        if not callable(value):
            values[name] = np.atleast_1d(np.asarray(value, dtype=float))
    return values


def test_only_listed_options_differ():
    """Before harmonising, the options that differ are exactly the listed departures."""
    path = REFERENCE_DIR / "loadedExo.xml"
    if not path.is_file():
        pytest.skip(f"reference model {path} not present")
    ours = build_mujoco_model(load_description("atalante_loaded"))
    reference = compile_reference(path)
    ours_options, reference_options = _option_values(ours.opt), _option_values(reference.opt)
    differing = {
        f"opt.{name}"
        for name, value in ours_options.items()
        if value.shape != reference_options[name].shape or np.abs(value - reference_options[name]).max() > 0
    }
    listed = {d.field for d in REFERENCE_DEPARTURES if d.field.startswith("opt.")}
    assert differing == listed
    for departure in REFERENCE_DEPARTURES:
        assert departure.reason and departure.ours != departure.reference


def test_passive_and_regularisation_parameters_match(models):
    """Joint damping, armature, friction loss, stiffness and the invweights that set contact
    softness are the reference's."""
    description, ours, reference, _ = models
    for name in description.joint_names:
        i, j = ours.joint(name).dofadr[0], reference.joint(name).dofadr[0]
        for field in ("dof_damping", "dof_armature", "dof_frictionloss", "dof_invweight0"):
            a, b = getattr(ours, field)[i], getattr(reference, field)[j]
            assert abs(a - b) <= TOLERANCE * max(1.0, abs(b)), (field, name)
        assert ours.jnt_stiffness[ours.joint(name).id] == reference.jnt_stiffness[reference.joint(name).id]
    for body in description.bodies:
        a, b = ours.body(body.name).invweight0, reference.body(body.name).invweight0
        assert np.abs(a - b).max() <= TOLERANCE * np.abs(b).max(), body.name


def contact_state(model: mujoco.MjModel, stand_qpos: np.ndarray, rng: np.random.Generator):
    """A standing pose with each foot tilted by up to 3° (ankle joints) and the base lowered so
    that the lowest sole corner sinks 0.5–3 mm; random velocities of a walking robot's size."""
    qpos = stand_qpos.copy()
    for side in ("Left", "Right"):
        for joint in (f"{side}SagittalAnkleJoint", f"{side}HenkeAnkleJoint"):
            qpos[model.joint(joint).qposadr[0]] += rng.uniform(-1.0, 1.0) * np.deg2rad(3.0)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    lowest = np.inf
    for side in ("left", "right"):
        geom = model.geom(f"{side}_sole_box").id
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        corners = corners * model.geom_size[geom]
        heights = data.geom_xpos[geom][2] + corners @ data.geom_xmat[geom].reshape(3, 3)[2]
        lowest = min(lowest, heights.min())
    qpos[2] -= lowest + rng.uniform(0.0005, 0.003)
    qvel = np.concatenate([rng.normal(0, 0.05, 6), rng.normal(0, 0.2, model.nv - 6)])
    return qpos, qvel


def _forward(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:], data.qvel[:] = qpos, qvel
    mujoco.mj_forward(model, data)
    return data


def _contacts(model: mujoco.MjModel, data: mujoco.MjData) -> list[dict[str, np.ndarray | str]]:
    rows = []
    force = np.zeros(6)
    for i in range(data.ncon):
        contact = data.contact[i]
        mujoco.mj_contactForce(model, data, i, force)
        bodies = sorted(model.body(model.geom_bodyid[g]).name for g in contact.geom)
        rows.append(
            {
                "bodies": "/".join(bodies),
                "pos": contact.pos.copy(),
                "frame": contact.frame.copy(),
                "dist": np.array([contact.dist]),
                "normal_force": np.array([force[0]]),
                "solref": contact.solref.copy(),
                "solimp": contact.solimp.copy(),
                "friction": contact.friction.copy(),
                "includemargin": np.array([contact.includemargin]),
                "dim": np.array([contact.dim]),
            }
        )
    return sorted(rows, key=lambda row: (row["bodies"], *np.round(row["pos"], 9)))


@pytest.mark.parametrize("seed", SEEDS)
def test_contact_behaviour_matches_reference(models, seed):
    description, ours, reference, stand = models
    qpos, qvel = contact_state(ours, stand, np.random.default_rng(seed))
    data_ours, data_reference = _forward(ours, qpos, qvel), _forward(reference, qpos, qvel)
    assert data_reference.ncon > 0
    assert data_ours.ncon == data_reference.ncon
    ours_contacts, reference_contacts = _contacts(ours, data_ours), _contacts(reference, data_reference)
    for a, b in zip(ours_contacts, reference_contacts, strict=True):
        assert a["bodies"] == b["bodies"]
        for key in ("pos", "frame", "dist", "solref", "solimp", "friction", "includemargin", "dim"):
            assert np.abs(a[key] - b[key]).max() <= TOLERANCE * max(1.0, np.abs(b[key]).max()), key
    total_ours = sum(float(c["normal_force"][0]) for c in ours_contacts)
    total_reference = sum(float(c["normal_force"][0]) for c in reference_contacts)
    assert total_reference > 1.0  # the soles really are loaded
    assert abs(total_ours - total_reference) <= TOLERANCE * total_reference
    scale = np.abs(data_reference.qacc).max()
    assert np.abs(data_ours.qacc - data_reference.qacc).max() <= TOLERANCE * scale


@pytest.mark.parametrize("cone", ["elliptic", "pyramidal"])
def test_sole_wrench_is_the_sum_of_the_sole_contacts(models, cone):
    """FootForceReader (vectorised for the elliptic cone) against a per-contact
    ``mj_contactForce`` sum, in the world, about the sole site; both cones."""
    from exostab.sim.foot_sensors import FootForceReader

    description, ours, _, stand = models
    model = build_mujoco_model(description)
    model.opt.cone = getattr(mujoco.mjtCone, f"mjCONE_{cone.upper()}")
    reader = FootForceReader(model, description)
    qpos, qvel = contact_state(model, stand, np.random.default_rng(7))
    data = _forward(model, qpos, qvel)
    force6 = np.zeros(6)
    loaded = 0.0
    for side in ("left", "right"):
        geom, site = model.geom(f"{side}_sole_box").id, model.site(f"{side}_sole").id
        force_world, torque_world = np.zeros(3), np.zeros(3)
        for i in range(data.ncon):
            contact = data.contact[i]
            if geom not in contact.geom:
                continue
            mujoco.mj_contactForce(model, data, i, force6)
            force = contact.frame.reshape(3, 3).T @ force6[:3]
            force = force if contact.geom[1] == geom else -force
            force_world += force
            torque_world += np.cross(contact.pos - data.site_xpos[site], force)
        rotation = data.site_xmat[site].reshape(3, 3)
        force_sole, torque_sole = reader.sole_wrench(data, side)
        loaded += force_world[2]
        assert np.abs(force_sole - rotation.T @ force_world).max() <= 1e-9 * max(
            1.0, np.abs(force_world).max()
        )
        assert np.abs(torque_sole - rotation.T @ torque_world).max() < 1e-9 * max(
            1.0, np.abs(torque_world).max()
        )
    assert loaded > 1.0
