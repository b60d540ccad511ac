"""Contact behaviour of our MuJoCo model against the AMBER lab reference (``loadedExo.xml``,
meshes removed): summed normal force at a sink in the standing pose, and the worst contact /
force / ``qacc`` differences over the seeded contact states of ``tests/test_reference_contact.py``.

    python benchmarks/reference_contact.py [--reference-dir DIR] [--json]

Two columns for ours: as shipped (its solver options, listed in
``exostab.model.mjcf.REFERENCE_DEPARTURES``) and harmonised (those options set to the
reference's, which is what the test compares at 1e-6).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import mujoco
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from test_reference_contact import _contacts, _forward, contact_state  # noqa: E402
from test_reference_model import compile_reference  # noqa: E402

from exostab.model.description import load_description  # noqa: E402
from exostab.model.mjcf import REFERENCE_DEPARTURES, build_mujoco_model  # noqa: E402
from exostab.model.standing import standing_configuration  # noqa: E402


def _normal_force(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    return sum(float(c["normal_force"][0]) for c in _contacts(model, data))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default_dir = os.environ.get(
        "EXOSTAB_REFERENCE_DIR", Path(__file__).resolve().parents[2] / "shared/reference/atalante"
    )
    parser.add_argument("--reference-dir", default=str(default_dir))
    parser.add_argument("--seeds", type=int, default=12)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description("atalante_loaded")
    reference = compile_reference(Path(args.reference_dir) / "loadedExo.xml")
    shipped = build_mujoco_model(description)
    harmonised = build_mujoco_model(description)
    for departure in REFERENCE_DEPARTURES:
        if departure.field.startswith("opt."):
            name = departure.field.removeprefix("opt.")
            setattr(harmonised.opt, name, getattr(reference.opt, name))
    for model in (reference, shipped, harmonised):
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_ACTUATION
    stand = standing_configuration(description).qpos
    rows = []
    print(f"{'sink [mm]':>10}{'reference [N]':>15}{'ours shipped [N]':>18}{'ours harmonised [N]':>21}")
    for sink in (0.5, 1.0, 2.0, 3.0):
        qpos = stand.copy()
        qpos[2] -= sink * 1e-3
        forces = [
            _normal_force(m, _forward(m, qpos, np.zeros(m.nv))) for m in (reference, shipped, harmonised)
        ]
        rows.append({"sink_mm": sink, "reference": forces[0], "shipped": forces[1], "harmonised": forces[2]})
        print(f"{sink:>10.1f}{forces[0]:>15.1f}{forces[1]:>18.1f}{forces[2]:>21.1f}")
    worst = {"force": 0.0, "qacc": 0.0, "contacts_equal": True}
    for seed in range(args.seeds):
        qpos, qvel = contact_state(harmonised, stand, np.random.default_rng(seed))
        data_ours, data_reference = _forward(harmonised, qpos, qvel), _forward(reference, qpos, qvel)
        worst["contacts_equal"] &= data_ours.ncon == data_reference.ncon
        total = _normal_force(reference, data_reference)
        worst["force"] = max(worst["force"], abs(_normal_force(harmonised, data_ours) - total) / total)
        scale = np.abs(data_reference.qacc).max()
        worst["qacc"] = max(worst["qacc"], float(np.abs(data_ours.qacc - data_reference.qacc).max() / scale))
    print(
        f"seeded contact states (seeds 0-{args.seeds - 1}): contact counts equal: {worst['contacts_equal']}; "
        f"worst relative difference, summed normal force {worst['force']:.1e}, qacc {worst['qacc']:.1e}"
    )
    if args.json:
        print(json.dumps({"sinks": rows, "seeded": worst}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
