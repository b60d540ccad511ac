"""What the simulated walk's step-to-step map is, against the Hybrid-LIP's (issue 11).

    python benchmarks/step_to_step.py [--profile ideal] [--gait paper] [--variant NAME=ANKLE/HIPS[/k=v,...]]
        [--walks 24] [--inject-step 4] [--amplitude 0.02] [--steps 10] [--seed 0] [--workers 2] [--json]

Why: the foot placement (:mod:`exostab.control.foot_placement`) takes its gain from the H-LIP,
whose step-to-step map is a passive inverted pendulum's. The robot is not one: its joints track
a time-indexed gait and its stance ankle is actuated. This measures the map the simulator does
walk, from the simulator's truth (not the controller's estimate), and what the H-LIP law's gain
does on it.

How: one walk without a perturbation, then ``--walks`` walks each with one landing moved by a
random (along, across) offset, uniform in ±``--amplitude`` [m], on the step ``--inject-step``
(added to the placement law's own offset from outside the controller, through
``simulate_walk(wrap_controller=…)``, so the variant must have ``foot_placement``; by default
its gain is 0, so the offset is the only one). The readable reference controller runs (the
compiled kernel cannot be probed from outside). At every impact the whole-body COM's position
and velocity relative to the stance sole's centre, ``--before`` ahead of the impact (MuJoCo's
``subtree_com``; the velocity by a backward difference over 10 ms) are recorded in world axes,
with the lateral axis mirrored on a left stance so that the map is the same every step; the step
taken is the landing sole's centre relative to the stance sole's. Deviations from the unperturbed
walk, step by step, fit

    δx_{j+1} = A δx_j + B δu_j,     x = (p_along, v_along, p_across, v_across), u = (along, across)

by least squares over every step from the perturbed one on. Printed: A and B, their H-LIP
counterparts (A = the LIP's flow over T_SSP, B = −its first column: the step resets the position
only), the fit's residual, and the eigenvalues of the closed loop A + B·g·K for the H-LIP law at
gain fractions g (K per axis [1, coth(λT)/λ], as the controller applies it), with the
identified map's own deadbeat gain per axis. The last line is one JSON object (``--json``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time

import numpy as np
from hip_stabilization import check_variant, parse_variant
from push_variants import map_with_progress

from exostab.control.controller import ControllerConfig
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.model.description import load_description
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import WalkSettings, simulate_walk

DEFAULT_VARIANT = (
    "S+fl+placement0=on/standing_calibration,calibration_shift,swing_reach,phase_lock,swing_level,"
    "swing_flat,forward_lean,foot_placement/placement_gain=0"
)
GAIN_FRACTIONS = (0.0, 0.1, 0.25, 0.5, 1.0)


def walk_job(arguments: tuple) -> dict:
    """One walk, with ``offset`` [m] (along, across) added to the landing of step ``inject_step``
    → its COM states ``before`` [s] each impact, and its steps."""
    profile, gait_name, variant, seed, steps, inject_step, offset, before = arguments
    _, ankle, hips, overrides = parse_variant(variant)
    description = load_description("atalante_loaded")
    gait = load_gait(gait_path(gait_name), description.joint_names)
    config = ControllerConfig.from_components(ankle, hips, **overrides)
    realisation = sample_gap(load_reality_gap(profile), seed)
    held: dict = {}

    def wrap(controller):
        placement = controller.placement
        law = placement.offset
        injected = np.asarray(offset, dtype=float)

        def offset_with_injection(stance, tau, position, velocity, landing_shift=None):
            value = law(stance, tau, position, velocity, landing_shift)
            # Walking axes, y to the left: "across" is outward, away from the stance foot.
            outward = -1.0 if stance == "left" else 1.0
            if controller.steps == inject_step:
                value = value + np.array([injected[0], outward * injected[1]])
            return value

        placement.offset = offset_with_injection
        held["controller"] = controller
        return controller

    times, coms, counts = [], [], []

    def record(model, data) -> None:
        times.append(float(data.time))
        coms.append(np.array(data.subtree_com[0]))
        counts.append(held["controller"].steps if "controller" in held else 0)

    result = simulate_walk(
        description,
        gait,
        config,
        realisation,
        WalkSettings(steps=steps, compiled=False),
        frame_callback=record,
        wrap_controller=wrap,
    )
    times_array, com_array, count_array = np.array(times), np.array(coms), np.array(counts)
    # The state ``before`` [s] ahead of each detected impact (the sole's first contact, a few
    # ms before the detector fires, would be in a difference across it); the velocity by a
    # backward difference over 10 ms.
    impacts = np.flatnonzero(np.diff(count_array) > 0)
    states = []
    for i in impacts:
        at = int(np.searchsorted(times_array, times_array[i] - before))
        back = int(np.searchsorted(times_array, times_array[at] - 0.01))
        velocity = (com_array[at] - com_array[back]) / (times_array[at] - times_array[back])
        states.append((com_array[at], velocity))
    records = result.steps
    rows = []
    # Step j's stance sole is where step j−1's swing sole landed; its pre-impact state is at
    # impact j; the step it takes lands at impact j.
    for j in range(1, min(len(records), len(states))):
        stance = records[j].stance
        mirror = -1.0 if stance == "left" else 1.0
        foot = np.array([records[j - 1].landing_x, records[j - 1].landing_y])
        landed = np.array([records[j].landing_x, records[j].landing_y])
        position, velocity = states[j]
        relative = position[:2] - foot
        rows.append(
            {
                "step": j,
                "stance": stance,
                "x": [relative[0], velocity[0], mirror * relative[1], mirror * velocity[1]],
                "u": [landed[0] - foot[0], mirror * (landed[1] - foot[1])],
            }
        )
    return {
        "offset": list(offset),
        "steps_walked": result.steps_walked,
        "fall_reason": result.fall_reason,
        "rows": rows,
        "wall_time": result.wall_time,
    }


def fit_map(nominal: dict, perturbed: list[dict], inject_step: int) -> dict:
    """Least-squares A (4×4), B (4×2) from the deviations of each perturbed walk from the
    nominal one, every step from ``inject_step`` on (both walks must have reached j + 1)."""
    base = {row["step"]: row for row in nominal["rows"]}
    regressors, targets = [], []
    for walk in perturbed:
        rows = {row["step"]: row for row in walk["rows"]}
        for j in sorted(rows):
            if j < inject_step or j + 1 not in rows or j + 1 not in base or j not in base:
                continue
            dx = np.subtract(rows[j]["x"], base[j]["x"])
            du = np.subtract(rows[j]["u"], base[j]["u"])
            dx_next = np.subtract(rows[j + 1]["x"], base[j + 1]["x"])
            regressors.append(np.concatenate([dx, du]))
            targets.append(dx_next)
    if len(regressors) < 8:
        raise SystemExit(f"too few step pairs to fit the map: {len(regressors)} (more --walks or --steps)")
    X, Y = np.array(regressors), np.array(targets)
    solution, *_ = np.linalg.lstsq(X, Y, rcond=None)
    matrix = solution.T  # 4 × 6
    residual = Y - X @ solution
    return {
        "A": matrix[:, :4],
        "B": matrix[:, 4:],
        "pairs": len(X),
        "residual_rms": np.sqrt((residual**2).mean(axis=0)),
        "target_rms": np.sqrt((Y**2).mean(axis=0)),
    }


def hlip_map(lam: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """The H-LIP's step-to-step A, B in this benchmark's state order: along, the step moves the
    position to p − u, then the LIP's flow over T; across, mirrored at every leg swap, to u − p
    and −v."""
    c, s = math.cosh(lam * duration), math.sinh(lam * duration)
    flow = np.array([[c, s / lam], [lam * s, c]])
    A, B = np.zeros((4, 4)), np.zeros((4, 2))
    for axis, sign in ((0, 1.0), (1, -1.0)):
        block = slice(2 * axis, 2 * axis + 2)
        A[block, block] = sign * flow
        B[block, axis] = -sign * flow[:, 0]
    return A, B


def deadbeat(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Per axis, the gain k (1×2) with A_axis + B_axis k nilpotent (both eigenvalues 0), from the
    axis's own 2×2 block (Ackermann's formula); NaN where the block is not controllable."""
    gains = np.full((2, 2), np.nan)
    for axis in (0, 1):
        block = slice(2 * axis, 2 * axis + 2)
        a, b = A[block, block], B[block, axis].reshape(2, 1)
        controllability = np.hstack([b, a @ b])
        if abs(np.linalg.det(controllability)) < 1e-12:
            continue
        # u = −[0 1] C⁻¹ a² x, so the closed loop's gain in u = k x is its negative.
        gains[axis] = -(np.array([[0.0, 1.0]]) @ np.linalg.inv(controllability) @ a @ a).ravel()
    return gains


def law_matrix(velocity_gain: float, fraction: float) -> np.ndarray:
    """The controller's law δu = g [1, K_v] δx per axis as a 2 × 4 matrix."""
    K = np.zeros((2, 4))
    K[0, 0:2] = fraction * np.array([1.0, velocity_gain])
    K[1, 2:4] = fraction * np.array([1.0, velocity_gain])
    return K


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--profile", default="ideal")
    parser.add_argument("--gait", default="paper")
    parser.add_argument("--variant", default=DEFAULT_VARIANT)
    parser.add_argument("--walks", type=int, default=24, help="perturbed walks")
    parser.add_argument("--inject-step", type=int, default=4)
    parser.add_argument("--amplitude", type=float, default=0.02, help="[m] offsets uniform in ±this")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument(
        "--before", type=float, default=0.02, help="[s] the state this long before each impact"
    )
    parser.add_argument("--seed", type=int, default=0, help="the reality gap's seed (every walk)")
    parser.add_argument("--offset-seed", type=int, default=0, help="the offsets' random seed")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.walks < 2 or not 1 <= args.inject_step < args.steps - 2 or not args.amplitude > 0:
        parser.error("--walks: at least 2; --inject-step: 1 to --steps − 3; --amplitude: > 0")
    check_variant(args.variant)
    _, ankle, hips, overrides = parse_variant(args.variant)
    if not ControllerConfig.from_components(ankle, hips, **overrides).foot_placement:
        parser.error(
            f"--variant: expected hips with foot_placement (the offset goes through it), got {hips!r}"
        )
    rng = np.random.default_rng(args.offset_seed)
    offsets = [(0.0, 0.0)] + [
        tuple(rng.uniform(-args.amplitude, args.amplitude, 2)) for _ in range(args.walks)
    ]
    jobs = [
        (args.profile, args.gait, args.variant, args.seed, args.steps, args.inject_step, offset, args.before)
        for offset in offsets
    ]
    started = time.perf_counter()
    walks = map_with_progress(walk_job, jobs, args.workers)
    nominal, perturbed = walks[0], walks[1:]
    if nominal["steps_walked"] < args.steps:
        raise SystemExit(
            f"the unperturbed walk fell at step {nominal['steps_walked']}: no nominal to compare"
        )
    fit = fit_map(nominal, perturbed, args.inject_step)

    # The H-LIP's constants as the controller computes them (its placement's own z0 and T).
    from exostab.control.foot_placement import HlipPlacement
    from exostab.control.trajectory import GaitTrajectory

    description = load_description("atalante_loaded")
    gait = load_gait(gait_path(args.gait), description.joint_names)
    gains = HlipPlacement(GaitTrajectory(gait, description), description).gains
    A_hlip, B_hlip = hlip_map(gains.lam, gains.step_duration)
    closed = {}
    for fraction in GAIN_FRACTIONS:
        K = law_matrix(gains.velocity_gain, fraction)
        closed[fraction] = np.abs(np.linalg.eigvals(fit["A"] + fit["B"] @ K))
    own = deadbeat(fit["A"], fit["B"])
    hlip_own = deadbeat(A_hlip, B_hlip)

    np.set_printoptions(precision=3, suppress=True, linewidth=120)
    fell = sum(walk["steps_walked"] < args.steps for walk in perturbed)
    print(
        f"{args.profile}, {args.gait}, {args.walks} walks with one landing moved by up to "
        f"±{args.amplitude * 100:.0f} cm at step {args.inject_step} ({fell} fell), "
        f"{fit['pairs']} step pairs, {time.perf_counter() - started:.0f} s"
    )
    print("state x = (p_along [m], v_along [m/s], p_across [m], v_across [m/s]) at impact, u = step [m]")
    print(f"identified A:\n{fit['A']}\nidentified B:\n{fit['B']}")
    print(f"H-LIP (λ = {gains.lam:.3f} /s, T = {gains.step_duration:.3f} s) A:\n{A_hlip}\nH-LIP B:\n{B_hlip}")
    print(
        f"|eig A| identified {np.abs(np.linalg.eigvals(fit['A']))}, H-LIP {np.abs(np.linalg.eigvals(A_hlip))}"
    )
    print(f"fit residual RMS {fit['residual_rms']} against deviations' RMS {fit['target_rms']}")
    print("| g (fraction of the H-LIP deadbeat) | closed-loop |eigenvalues| on the identified map |")
    print("|---|---|")
    for fraction, magnitudes in closed.items():
        print(f"| {fraction:g} | {np.sort(magnitudes)[::-1]} |")
    print(f"deadbeat gain of the identified map, per axis [k_p, k_v]: along {own[0]}, across {own[1]}")
    print(
        f"H-LIP's own deadbeat (check: [1, {gains.velocity_gain:.3f}]): "
        f"along {hlip_own[0]}, across {hlip_own[1]}"
    )
    if args.json:
        print(
            json.dumps(
                {
                    "profile": args.profile,
                    "gait": args.gait,
                    "variant": args.variant,
                    "walks": walks,
                    "A": fit["A"].tolist(),
                    "B": fit["B"].tolist(),
                    "pairs": fit["pairs"],
                    "residual_rms": fit["residual_rms"].tolist(),
                    "A_hlip": A_hlip.tolist(),
                    "B_hlip": B_hlip.tolist(),
                    "closed_loop_eig_abs": {str(k): v.tolist() for k, v in closed.items()},
                    "deadbeat_identified": own.tolist(),
                }
            )
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
