"""What a hip strategy could take of a push: how much of an added stance-hip torque reaches the
ground force, on the simulator's walk (issue 11).

    python benchmarks/hip_strategy.py [--gait paper] [--profile ideal] [--variant NAME=ANKLE/HIPS[/k=v,...]]
        [--step 3] [--samples 9] [--swing 0.1,0.2,0.3] [--json]

Why: the last lever through the hips that no law here uses is the hip strategy: swing the torso
(the one body rigid with the pelvis) with the stance hip, so that the ground pushes the body
back under a sagittal push, or sideways under a lateral one. For a torso on a fixed pivot the
size follows from the pendulum alone (below); on the robot the stance leg counter-rotates about
the ankle and takes back part of it. This measures how much, from the simulator's dynamics.

How: one unpushed walk of ``--variant`` (logged). At ``--samples`` phases of step ``--step``, from
the walk's state and its commanded torques, MuJoCo's forward dynamics are run twice, the second
time with 10 N·m more on the stance leg's sagittal hip joint (then its frontal hip joint), with
the contacts as they are (the ankles' torques unchanged, as when the COP filter has the COP at the
sole's edge). Printed per phase and axis: the change of the horizontal ground force per N·m (the
whole-body COM's acceleration times the mass, along the walking direction x or across it y), its
value for a torso on a fixed pivot (1/z, z the COM height: all of the torque into the centroidal
angular momentum), their ratio, and the torso's angular acceleration about the hip axis per N·m.

What a swing of θ [rad] would take of a push: a torque τ held for t₁ and reversed for t₁ swings
the torso by θ = a·τ·t₁² (a the angular acceleration per N·m) and stops it; it shifts the
centroidal moment pivot by f·τ·z/(Mg) (f the force per N·m) meanwhile, which through the linear
pendulum ξ̇ = λ(ξ − p) moves the capture point by f·τ·z/(Mg)·(e^{λt₁} − 1)², a velocity step λ
times that: an impulse J = M·λ·Δξ. Given for the joint's torque limit and half of it, at the
phase where f is largest. The last line is one JSON object (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import mujoco
import numpy as np
from hip_stabilization import check_variant
from push_timing import pendulum_constants
from push_trace import _floats, _setup, walk_pushed
from push_variants import check_gait

from exostab.gait.library import EXPERIMENT_GAIT

PROBE_TORQUE = 10.0
"""[N·m] added to the stance hip (small against the 80–200 N·m it carries, large against the
contact solver's tolerance); the responses are given per N·m."""
AXES = ("sagittal", "frontal")
"""The stance hip's joints probed, and the horizontal ground force each is read on (x, y)."""


def torso_bodies(model: mujoco.MjModel) -> list[int]:
    """Bodies with no hinge between them and the floating base: the pelvis and what it carries
    rigidly (on the loaded model, the torso)."""

    def rigid_with_base(body: int) -> bool:
        while body != 0:
            start, count = model.body_jntadr[body], model.body_jntnum[body]
            if any(model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE for j in range(start, start + count)):
                return False
            body = model.body_parentid[body]
        return True

    return [body for body in range(1, model.nbody) if rigid_with_base(body)]


def torso_inertia(
    model: mujoco.MjModel, data: mujoco.MjData, bodies: list[int], axis: np.ndarray, point: np.ndarray
) -> float:
    """[kg·m²] of ``bodies`` (:func:`torso_bodies`) about the line through ``point`` along
    ``axis`` (world)."""
    inertia = 0.0
    for body in bodies:
        rotation = data.ximat[body].reshape(3, 3)
        about_com = rotation @ np.diag(model.body_inertia[body]) @ rotation.T
        arm = data.xipos[body] - point
        arm = arm - axis * (axis @ arm)
        inertia += float(axis @ about_com @ axis) + float(model.body_mass[body]) * float(arm @ arm)
    return inertia


def swing_impulse(
    force_per_nm: float,
    accel_per_nm: float,
    torque: float,
    swing: float,
    lam: float,
    height: float,
    mass: float,
    gravity: float,
) -> float:
    """[N·s] a bang-bang swing of ``swing`` [rad] at ``torque`` [N·m] takes of a push (module
    docstring)."""
    t1 = math.sqrt(swing / (accel_per_nm * torque))
    shift = force_per_nm * torque * height / (mass * gravity)
    return mass * lam * shift * math.expm1(lam * t1) ** 2


def measure(args: argparse.Namespace) -> dict:
    """The table (module docstring) of the walk of ``args.variant``."""
    from exostab.sim.walker import WalkSettings, walk_rig

    description, gait, realisation = _setup(args.profile, 0, args.gait)
    setup = (description, gait, realisation)
    result = walk_pushed(args.variant, (), args.profile, 0, args.step + 2, log=True, setup=setup)
    log = result.log
    if result.fell or result.steps_walked < args.step + 1:
        raise SystemExit(
            f"--variant: the unpushed walk did not reach step {args.step} ({result.fall_reason})"
        )
    rig = walk_rig(description, gait, realisation, WalkSettings())
    model, data = rig.model, rig.data
    lam, mass = pendulum_constants(args.gait)
    gravity = float(description.gravity)
    actuator = {model.joint(model.actuator_trnid[a, 0]).name: a for a in range(model.nu)}
    names = description.joint_names
    limits = {joint.name: float(joint.torque_limit) for joint in description.joints}
    phase, stance = log["phase"], log["stance"]
    impacts = np.flatnonzero(log["impact"])
    start, end = impacts[args.step - 1], impacts[args.step]
    jacobian = np.zeros((3, model.nv))
    torso = torso_bodies(model)
    rows = []
    for target in np.linspace(0.1, 0.9, args.samples):
        k = int(start + np.argmin(np.abs(phase[start:end] - target)))
        side = "left" if int(stance[k]) == 1 else "right"
        for axis_index, axis_name in enumerate(AXES):
            joint = next(n for n in names if n.startswith(side.title()) and f"{axis_name.title()}Hip" in n)
            hinge = model.joint(joint).id
            response = []
            for extra in (0.0, PROBE_TORQUE):
                data.qpos[:] = log["qpos"][k]
                data.qvel[:] = log["qvel"][k]
                data.ctrl[:] = 0.0
                for index, name in enumerate(names):
                    data.ctrl[actuator[name]] = log["torques"][k][index]
                data.ctrl[actuator[joint]] += extra
                mujoco.mj_forward(model, data)
                mujoco.mj_jacSubtreeCom(model, data, jacobian, 1)
                # The free joint's angular acceleration is in the base frame.
                omega_dot = data.xmat[1].reshape(3, 3) @ data.qacc[3:6]
                response.append((jacobian @ data.qacc, float(data.xaxis[hinge] @ omega_dot)))
            height = float(data.subtree_com[1][2])
            force = mass * float((response[1][0] - response[0][0])[axis_index]) / PROBE_TORQUE
            accel = (response[1][1] - response[0][1]) / PROBE_TORQUE
            inertia = torso_inertia(model, data, torso, data.xaxis[hinge], data.xanchor[hinge])
            rows.append(
                {
                    "tau": float(phase[k]),
                    "stance": side,
                    "axis": axis_name,
                    "joint": joint,
                    "force_per_nm": force,
                    "fixed_pivot_force_per_nm": 1.0 / height,
                    "ratio": abs(force) * height,
                    "torso_accel_per_nm": abs(accel),
                    "fixed_pivot_accel_per_nm": 1.0 / inertia,
                    "height": height,
                    "torque_limit": float(limits[joint]),
                }
            )
    swings = []
    for axis_name in AXES:
        best = max((r for r in rows if r["axis"] == axis_name), key=lambda r: abs(r["force_per_nm"]))
        for torque in (best["torque_limit"], best["torque_limit"] / 2):
            for swing in args.swing:
                common = (torque, swing, lam, best["height"], mass, gravity)
                swings.append(
                    {
                        "axis": axis_name,
                        "tau": best["tau"],
                        "torque": torque,
                        "swing": swing,
                        "impulse": swing_impulse(
                            abs(best["force_per_nm"]), best["torso_accel_per_nm"], *common
                        ),
                        "fixed_pivot_impulse": swing_impulse(
                            best["fixed_pivot_force_per_nm"], best["fixed_pivot_accel_per_nm"], *common
                        ),
                    }
                )
    return {
        "gait": args.gait,
        "profile": args.profile,
        "lambda": lam,
        "mass": mass,
        "rows": rows,
        "swings": swings,
        "torso_mass": float(sum(model.body_mass[b] for b in torso)),
    }


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--gait", default=EXPERIMENT_GAIT, help="a shipped gait's name or a gait file")
    parser.add_argument("--profile", default="ideal")
    parser.add_argument("--variant", default="ankle=on/off", help="NAME=ANKLE/HIPS[/key=value,...]")
    parser.add_argument("--step", type=int, default=3, help="the step sampled (1 = the first)")
    parser.add_argument("--samples", type=int, default=9, help="phases sampled in the step")
    parser.add_argument("--swing", default="0.1,0.2,0.3", help="torso swings [rad], a comma list")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.step < 1 or args.samples < 1:
        parser.error(f"--step, --samples: expected >= 1, got {args.step}, {args.samples}")
    args.swing = _floats(args.swing, "--swing")
    if not all(value > 0 for value in args.swing):
        parser.error(f"--swing: expected angles > 0 [rad], got {args.swing}")
    check_variant(args.variant)
    check_gait(parser, args.gait)
    out = measure(args)
    print(
        f"gait {args.gait}, profile {args.profile}, {args.variant.partition('=')[0]}: torso "
        f"{out['torso_mass']:.1f} kg; lambda {out['lambda']:.2f} 1/s; per N m added on the stance hip"
    )
    print(
        "  axis      tau   stance  dF [N per N m]  fixed pivot  ratio  "
        "torso accel [rad/s^2 per N m] (fixed pivot)"
    )
    for r in out["rows"]:
        print(
            f"  {r['axis']:<8}  {r['tau']:.2f}  {r['stance']:<6}  {r['force_per_nm']:+7.3f}  "
            f"{r['fixed_pivot_force_per_nm']:7.3f}  {r['ratio']:5.2f}  {r['torso_accel_per_nm']:.4f} "
            f"({r['fixed_pivot_accel_per_nm']:.4f})"
        )
    print(
        "  a torso swing, held and reversed, at the phase of the largest dF: impulse taken [N s] "
        "(fixed pivot)"
    )
    for s in out["swings"]:
        print(
            f"  {s['axis']:<8}  tau {s['tau']:.2f}  {s['torque']:5.0f} N m  {s['swing']:.2f} rad  "
            f"{s['impulse']:5.1f}  ({s['fixed_pivot_impulse']:.1f})"
        )
    if args.json:
        print(json.dumps(out))
    return out


if __name__ == "__main__":
    main(sys.argv[1:])
