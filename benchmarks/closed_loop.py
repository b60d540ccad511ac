"""Closed-loop speed against a minimal peer loop on the same model, in one run.

Run: python benchmarks/closed_loop.py [--steps N] [--repeats R] [--gait G] [--loop-only] [--json]

- peer: a plain Python joint-PD loop on the same MuJoCo model (same options, link collisions
  on): it tracks the gait's joints (precomputed per tick), switches the stance leg every step
  duration, and checks falls (pelvis height, tilt, a non-sole body on the ground) every tick.
  Its sensing is ``data.qpos``/``data.qvel``; no reality gap, no ankle logic;
- ours: ``simulate_walk`` (compensation on, ankle components + the hip regulator off), ideal
  profile and hardware profile (flex joints, terrain, sensor noise, delay);
  both run for the same simulated seconds (ours: the walk of N steps; peer: as long);
- ratio: our simulated-seconds-per-wall-second over the peer's (targets: ideal >= 0.9,
  hardware >= 0.5), best of R repeats each, the repeats interleaved (ours ideal, peer, ours
  hardware, then again); beside it the median and range of the paired ratios (each repeat's
  walk over the peer run next to it), which a drift of the machine's speed moves less;
- controller tick: the compiled controller (:class:`~exostab.control.compiled.CompiledController`)
  and the reference on the readings of a recorded walk, p50 / p99 [µs] and the p99 of each
  tick's fastest of ≥ 3 passes ("own": the machine's noise removed), ankle components on,
  with and without the hip regulator, with the torque feedforward, the reach and phase lock,
  the heading loop, the H-LIP foot placement, the posture trim, every hip part at once, and
  each shipped controller file of ``configs/controllers/`` (target p99 <= 20 µs);
- machine: a compiled spin of fixed cost calibrated to the every-hip-part tick's p50, timed the
  same way: its p99 − p50 is what the machine adds to any call of that length (on this project's
  2-core VM ≈ 10 µs to ≈ 1.5 % of 13 µs calls, a periodic interruption about every millisecond);
- pieces: each piece of a tick timed alone (sensor read, controller, capture, contact check, the
  walker's fall rule, physics);
- allocations: the loop's hot path (sensor read in place, compiled tick, command delay, contact
  check) over 1000 ticks under tracemalloc: net bytes per tick and the transient peak.
Prints a table and, with --json, one JSON object as the last line.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import tracemalloc
from pathlib import Path

import mujoco
import numpy as np

from exostab.control.compiled import CompiledController
from exostab.control.controller import AnkleCompensationController, ControllerConfig
from exostab.control.controller_file import load_controller_file
from exostab.control.hip_regulator import every_walking_component
from exostab.control.kernel import controller_tick
from exostab.control.trajectory import GaitTrajectory
from exostab.gait.dynamics import qpos_from_coordinates, qvel_from_coordinates
from exostab.gait.gait_file import load_gait
from exostab.gait.library import gait_path
from exostab.jit import njit
from exostab.model.description import load_description
from exostab.model.mjcf import actuated_addresses, build_mujoco_model
from exostab.sim.closed_loop import run_closed_loop
from exostab.sim.ground_contact import GroundContactCheck
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.walker import FallRule, WalkSettings, logged_readings, simulate_walk, walk_rig

# Every --hips component but the standing calibration's two, which need a still stand first.
EVERY_HIP_PART = every_walking_component()
SHIPPED_CONTROLLERS = sorted((Path(__file__).resolve().parents[1] / "configs" / "controllers").glob("*.toml"))


def peer_loop(description, gait, sim_seconds: float) -> tuple[float, float]:
    """The minimal peer: (simulated seconds, wall seconds)."""
    options = sample_gap(load_reality_gap("ideal"), 0).simulation_options(collision_links=True)
    model = build_mujoco_model(description, options=options)
    data = mujoco.MjData(model)
    qpos_adr, dof_adr = actuated_addresses(model, description)
    trajectory = GaitTrajectory(gait, description)
    duration = trajectory.step_duration["right"]
    ticks = int(round(duration / model.opt.timestep))
    # Desired joints per tick of a step, for each stance leg: the peer does no polynomial work.
    desired = {
        stance: [trajectory.setpoint(stance, k / ticks) for k in range(ticks + 1)]
        for stance in ("left", "right")
    }
    q_table = {s: np.array([p.joint_positions for p in v]) for s, v in desired.items()}
    v_table = {s: np.array([p.joint_velocities for p in v]) for s, v in desired.items()}
    kp = np.array([j.kp for j in description.joints])
    kd = np.array([j.kd for j in description.joints])
    limit = np.array([j.torque_limit for j in description.joints])
    qpos = qpos_from_coordinates(gait.initial_x)
    qvel = qvel_from_coordinates(gait.initial_x, gait.initial_xd)
    data.qpos[:7], data.qpos[qpos_adr] = qpos[:7], qpos[7:]
    data.qvel[:6], data.qvel[dof_adr] = qvel[:6], qvel[6:]
    mujoco.mj_forward(model, data)
    ground = GroundContactCheck(model, description)
    cos_tilt = math.cos(math.radians(35.0))
    stance, k = "right", 0
    n_ticks = int(round(sim_seconds / model.opt.timestep))
    start = time.perf_counter()
    for _ in range(n_ticks):
        q, v = data.qpos[qpos_adr], data.qvel[dof_adr]
        torques = kp * (q_table[stance][k] - q) + kd * (v_table[stance][k] - v)
        np.clip(torques, -limit, limit, out=torques)
        data.ctrl[:] = torques
        mujoco.mj_step(model, data)
        k += 1
        if k > ticks:  # contact switching: the other leg's step
            stance, k = ("left" if stance == "right" else "right"), 0
        # Fall checks, as a loop must make them (the peer keeps going: same seconds as ours).
        _fell = (
            data.qpos[2] < 0.6
            or data.xmat[1][8] < cos_tilt
            or ground.touching_body(model, data) is not None
            or not np.isfinite(data.qpos[2])
        )
    return n_ticks * model.opt.timestep, time.perf_counter() - start


def recorded_readings(description, gait, steps: int):
    """The readings of an ideal walk."""
    settings = WalkSettings(steps=steps, log=True)
    walk = simulate_walk(
        description, gait, ControllerConfig(), sample_gap(load_reality_gap("ideal"), 0), settings
    )
    return logged_readings(walk.log, description)


def tick_percentiles(make_controller, readings, passes: int) -> tuple[float, float, float]:
    """(p50, p99, p99 of the per-tick minimum) [µs] over ``passes`` passes of a fresh controller
    through ``readings``: p50 and p99 of the pass with the lowest p99, and the p99 of each
    tick's fastest pass. A tick's own cost repeats from pass to pass (the same readings, the
    same branches); what the scheduler and the other processes on the cores add does not, so
    the per-tick minimum is the tick's cost and the gap to the plain p99 is the machine's."""
    # One buffer for all readings, as in the loop (the layout check is then an identity test).
    live = readings[0].copy()
    durations = np.empty((passes, len(readings)))
    for run in range(passes):
        controller = make_controller()
        for k, reading in enumerate(readings):
            live.buffer[:] = reading.buffer
            start = time.perf_counter()
            controller.tick(live)
            durations[run, k] = time.perf_counter() - start
    best = durations[int(np.argmin(np.percentile(durations, 99, axis=1)))]
    own = durations.min(axis=0)
    return tuple(float(np.percentile(d, q) * 1e6) for d, q in ((best, 50), (best, 99), (own, 99)))


@njit
def _spin(n: int) -> float:
    """A fixed amount of pure arithmetic (no memory traffic, the same every call)."""
    total = 0.0
    for i in range(n):
        total += i * 1e-9
    return total


def machine_floor(target_us: float, calls: int = 4000, passes: int = 3) -> tuple[float, float, float]:
    """What this machine adds to a call's wall time: a compiled spin calibrated to take
    ``target_us`` [µs], timed ``calls`` times like a tick (best of ``passes`` by p99): (p50, p99
    [µs], fraction of calls more than 8 µs over the p50). The spin's own cost is the same every
    call, so its p99 − p50 is the machine's (interrupts, the host's scheduler), not the code's."""
    _spin(10)
    start = time.perf_counter()
    _spin(100_000)
    per_iteration = (time.perf_counter() - start) / 100_000
    n = max(1, int(target_us * 1e-6 / per_iteration))
    best = None
    for _ in range(passes):
        durations = np.empty(calls)
        for k in range(calls):
            start = time.perf_counter()
            _spin(n)
            durations[k] = time.perf_counter() - start
        durations *= 1e6
        p50, p99 = float(np.percentile(durations, 50)), float(np.percentile(durations, 99))
        late = float((durations > p50 + 8.0).mean())
        if best is None or p99 < best[1]:
            best = (p50, p99, late)
    return best


def hot_path_allocations(description, gait, ticks: int = 1000) -> tuple[float, float]:
    """(net bytes per tick, transient peak bytes) of the closed loop (sensor read, compiled tick,
    command delay, physics, capture) with a contact check, on the hardware profile."""
    rig = walk_rig(description, gait, sample_gap(load_reality_gap("hardware"), 0))
    controller = CompiledController(gait, description, ControllerConfig())
    controller.reset(rig.data.time)
    ground = GroundContactCheck(rig.model, description)

    def control(reading):
        controller.tick(reading)
        return controller.torques

    def after_tick(_reading):
        ground.touching_body(rig.model, rig.data)
        return False

    run_closed_loop(rig, control, after_tick, 200)  # warm up: compile, bind, first noise batch
    tracemalloc.start()
    before, _ = tracemalloc.get_traced_memory()
    tracemalloc.reset_peak()
    run_closed_loop(rig, control, after_tick, ticks)
    after, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return (after - before) / ticks, float(peak - before)


def tick_pieces(description, gait, calls: int = 20000) -> dict[str, float]:
    """Each piece of a tick of ours timed alone [µs per call] on a robot standing in the gait's
    initial pose (ideal profile): where the loop's time goes."""
    from exostab.control import kernel

    rig = walk_rig(description, gait, sample_gap(load_reality_gap("ideal"), 0))
    model, data, plant, reader, sensors = rig.model, rig.data, rig.plant, rig.foot_reader, rig.sensors
    controller = CompiledController(gait, description, ControllerConfig())
    ground = GroundContactCheck(model, description)
    fall_rule = FallRule(model, description, WalkSettings())
    reading = sensors.read(model, data, plant, reader)
    # The controller pieces run on a recorded walk's readings in order: the same reading over and
    # over is a stale, repeated packet to the fault monitor (its slow path, not the hot one).
    recorded = [
        r.buffer
        for r in logged_readings(
            simulate_walk(
                description,
                gait,
                ControllerConfig(),
                sample_gap(load_reality_gap("ideal"), 0),
                WalkSettings(steps=2, log=True),
            ).log,
            description,
        )
    ]
    replay = recorded[0].copy()
    replay_reading = type(reading).on_buffer(reading.layout, replay)
    position = [0]

    def next_reading():
        k = position[0] % len(recorded)
        if k == 0:
            controller.reset(recorded[0][0])
        replay[:] = recorded[k]
        position[0] += 1

    def wrapper_tick():
        next_reading()
        controller.tick(replay_reading)

    def kernel_tick():
        next_reading()
        # has_last is False on the first reading after a reset (as the wrapper passes it):
        # True there would compare with the last walk's final reading, fail the fast check and
        # return at once, timing only the check.
        has_last = position[0] % len(recorded) != 1
        code = kernel.controller_tick(replay, *head, True, has_last, 0.001, *tail)
        assert code == kernel.TICK_OK

    controller.tick(replay_reading)
    # The kernel's arguments as the controller gathers them (bound at its first tick).
    head, tail = controller._head, controller._tail
    pieces = {
        "sensor read (in place)": lambda: sensors.read(model, data, plant, reader, out=reading),
        "controller tick (wrapper + kernel; incl. 1 buffer copy)": wrapper_tick,
        "controller kernel alone (incl. 1 buffer copy)": kernel_tick,
        "sole-wrench capture": lambda: reader.capture(data),
        "contact check": lambda: ground.touching_body(model, data),
        "fall rule (walker: state + contacts)": lambda: fall_rule.reason(data, reader.contact_pairs),
        "mj_step1 + mj_step2": lambda: (mujoco.mj_step1(model, data), mujoco.mj_step2(model, data)),
    }
    times = {}
    for name, piece in pieces.items():
        n = calls if "mj_step" not in name else calls // 5
        piece()
        start = time.perf_counter()
        for _ in range(n):
            piece()
        times[name] = (time.perf_counter() - start) / n * 1e6
    # The kernel's own arithmetic: every recorded reading in one compiled loop (no Python, no
    # dispatch, no buffer copy); the gap to the kernel-alone row is the cost of calling it.
    # The best of five passes: one pass lasts ≈ 5 ms, which a busy moment of the machine doubles.
    buffers = np.array(recorded)
    controller.reset(recorded[0][0])
    _kernel_loop(buffers, head, tail)
    elapsed = math.inf
    for _ in range(5):
        controller.reset(recorded[0][0])
        start = time.perf_counter()
        _kernel_loop(buffers, head, tail)
        elapsed = min(elapsed, time.perf_counter() - start)
    times["controller kernel in a compiled loop (no call)"] = elapsed / len(recorded) * 1e6
    return times


@njit
def _kernel_loop(buffers, head, tail):
    """controller_tick over every row of ``buffers`` in order (has_last after the first)."""
    for k in range(buffers.shape[0]):
        controller_tick(buffers[k], *head, True, k > 0, 0.001, *tail)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--gait", default="default", help="a shipped gait's name (default, paper) or a file")
    parser.add_argument("--loop-only", action="store_true", help="only the closed-loop rows (about 30 s)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    description = load_description()
    gait = load_gait(gait_path(args.gait), description.joint_names)
    rows: dict[str, object] = {"gait": args.gait}

    # Warm up numba's compiled kernels (cached on disk after the first run ever).
    simulate_walk(
        description, gait, ControllerConfig(), sample_gap(load_reality_gap("ideal"), 0), WalkSettings(steps=1)
    )
    # The repeats interleave ours (ideal, hardware) and the peer: a burst of load from other
    # processes on the shared cores then slows one repeat of each, not every repeat of one side.
    walks: dict = {}
    peer = None
    paired: dict[str, list[float]] = {"ideal": [], "hardware": []}
    for _ in range(args.repeats):
        factors = {}
        for profile in ("ideal", "peer", "hardware"):
            if profile == "peer":
                run = peer_loop(description, gait, walks["ideal"].time)  # the ideal walk's seconds
                factors["peer"] = run[0] / run[1]
                if peer is None or run[1] < peer[1]:
                    peer = run
                continue
            walk = simulate_walk(
                description,
                gait,
                ControllerConfig(),
                sample_gap(load_reality_gap(profile), 0),
                WalkSettings(steps=args.steps),
            )
            factors[profile] = walk.time / walk.wall_time
            if profile not in walks or walk.wall_time < walks[profile].wall_time:
                walks[profile] = walk
        for profile in paired:
            paired[profile].append(factors[profile] / factors["peer"])
    peer_factor = peer[0] / peer[1]
    targets = "(targets: ideal >= 0.9, hardware >= 0.5)"
    print(f"{'closed loop':34s} sim [s]  wall [s]  RT factor  vs peer   {targets}")
    print(f"{'peer: plain joint PD, rigid':34s} {peer[0]:7.2f}  {peer[1]:8.2f}  {peer_factor:8.1f}x")
    rows["peer"] = {"sim_s": peer[0], "wall_s": peer[1], "rt_factor": peer_factor}
    for profile, walk in walks.items():
        factor = walk.time / walk.wall_time
        ratio = factor / peer_factor
        pairs = paired[profile]
        print(
            f"{'ours: ' + profile + ', compensation on':34s} {walk.time:7.2f}  {walk.wall_time:8.2f}  "
            f"{factor:8.1f}x  {ratio:6.2f}   ({walk.steps_walked} steps; paired repeats: median "
            f"{float(np.median(pairs)):.2f}, {min(pairs):.2f}–{max(pairs):.2f})"
        )
        rows[f"ours_{profile}"] = {
            "sim_s": walk.time,
            "wall_s": walk.wall_time,
            "rt_factor": factor,
            "ratio_to_peer": ratio,
            "paired_ratios": pairs,
            "steps": walk.steps_walked,
        }

    if args.loop_only:
        if args.json:
            print(json.dumps(rows))
        return
    readings = recorded_readings(description, gait, min(args.steps, 4))
    print(f"{'controller tick':34s} p50 [µs]  p99 [µs]  p99 own [µs]  (target p99 <= 20 µs, compiled)")
    stacks = [
        (label, ControllerConfig.from_components("on", hips, **(overrides[0] if overrides else {})))
        for label, hips, *overrides in (
            ("ankle on", "off"),
            ("ankle on + hip regulator", "on"),
            ("ankle on + feedforward", "feedforward"),
            ("ankle on + reach + phase lock", "swing_reach,phase_lock"),
            ("ankle on + reach + phase lock + heading", "swing_reach,phase_lock,heading"),
            ("ankle on + hips + foot placement", "hip_roll,hip_pitch,foot_placement"),
            ("ankle on + placement, kinematic v", "foot_placement", {"com_velocity": "kinematic"}),
            ("ankle on + posture trim", "posture_trim"),
            (
                "ankle on + csr + phase lock + level",
                "standing_calibration,calibration_shift,swing_reach,phase_lock,swing_level",
            ),
            ("ankle on + every hip part", EVERY_HIP_PART),
        )
    ]
    # The shipped controller files (configs/controllers/): the stacks users walk.
    stacks += [(f"file {path.stem}", load_controller_file(path).config()) for path in SHIPPED_CONTROLLERS]
    for label, config in stacks:
        kinds = (("compiled", CompiledController), ("reference", AnkleCompensationController))
        for kind, cls in kinds:
            p50, p99, own = tick_percentiles(
                lambda cls=cls, config=config: cls(gait, description, config), readings, max(args.repeats, 3)
            )
            print(f"{kind + ', ' + label:34s} {p50:8.1f}  {p99:8.1f}  {own:12.1f}")
            rows[f"tick_{kind}_{label.replace(' ', '_').replace('+', 'plus')}"] = {
                "p50_us": p50,
                "p99_us": p99,
                "p99_own_us": own,
            }
    # The machine's share of a wall-clock p99: a spin of the every-hip-part tick's cost.
    own_all = rows["tick_compiled_ankle_on_plus_every_hip_part"]["p50_us"]
    floor = machine_floor(own_all)
    print(
        f"{'machine: a fixed spin of that p50':34s} {floor[0]:8.1f}  {floor[1]:8.1f}"
        f"  ({100 * floor[2]:.1f} % of calls > 8 µs late)"
    )
    rows["machine_floor"] = {"p50_us": floor[0], "p99_us": floor[1], "late_fraction": floor[2]}
    print(f"{'pieces of a tick (each alone)':34s} µs per call")
    pieces = tick_pieces(description, gait)
    for name, value in pieces.items():
        print(f"  {name:32s} {value:8.1f}")
    rows["pieces_us"] = pieces
    net, peak = hot_path_allocations(description, gait)
    print(f"{'allocations (1000 ticks, hardware)':34s} net {net:.2f} B/tick, transient peak {peak:.0f} B")
    rows["allocations"] = {"net_bytes_per_tick": net, "peak_bytes": peak}
    if args.json:
        print(json.dumps(rows))


if __name__ == "__main__":
    main()
