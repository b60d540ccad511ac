"""The controller tick over flat arrays, compiled with numba.

:func:`controller_tick` is :meth:`exostab.control.controller.AnkleCompensationController.step`
line for line, with the gait's polynomials, the ankle geometry, the COP windows and the hip
regulator's rates as precomputed tables (packed by :class:`exostab.control.compiled.CompiledController`) and
the reading as the flat buffer of a :class:`~exostab.control.sensors.SensorLayout`. The
readable controller stays the reference: tests replay recorded walks through both and require
equal torques to 1e-9 N·m. What the kernel leaves to Python: a reading that fails the
fault check's fast path (the reference's slow path cleans it, then the kernel runs on the
clean copy). The phase lock and the foot placement are compiled: their COM estimate is the
reference's forward kinematics (:class:`~exostab.control.com_estimator.BodyKinematics`), and the
swing-leg IK the reference's (:class:`~exostab.control.leg_kinematics.SwingLegIK`, its 5 × 5
solve :func:`~exostab.control.leg_kinematics.solve_linear`), in the reference's operations and
order; the posture trim too.

numba compiles on first call and caches the machine code on disk (:mod:`exostab.jit`); without
numba installed the same functions run as plain Python, correct but slow. Every function here
is compiled without numba's reference counting (:func:`~exostab.jit.njit_unmanaged`: the
kernel allocates nothing, it views its arguments) and builds its views with
:func:`~exostab.jit.c_view` instead of ``reshape``: the two took half of its arithmetic's time.
Python calls :func:`controller_tick` with every float array in one arena, every int in one array.
"""

from __future__ import annotations

import math

import numpy as np

from exostab.control.fixed_order import (
    apply3_into,
    apply_rows_into,
    row_times3_into,
    row_times_into,
    times3_into,
)
from exostab.jit import c_view
from exostab.jit import njit_unmanaged as njit

# Indices into the reading offsets (``offsets``).
OFF_Q, OFF_V, OFF_PELVIS, OFF_IMU_LEFT, OFF_IMU_RIGHT, OFF_CELLS_LEFT, OFF_CELLS_RIGHT = range(7)
# The tables in the packed float array (see :func:`table_view`), in this order.
(
    T_PARAMS,
    T_DURATIONS,
    T_JOINTS,
    T_JOINT_RATES,
    T_PELVIS,
    T_PELVIS_RATES,
    T_SWING_UP,
    T_KP,
    T_KD,
    T_TORQUE_LIMIT,
    T_IMU_TO_SHANK,
    T_MOUNT,
    T_AXIS_SAGITTAL,
    T_AXIS_HENKE,
    T_SKEW_SAGITTAL,
    T_SKEW_SAGITTAL2,
    T_ANKLE_RANGES,
    T_COP,
    T_COP_SKEW_HENKE,
    T_COP_SKEW_HENKE2,
    T_IMU_TO_PELVIS,
    T_HIP_RATE,
    T_HIP_RANGE,
    T_CHAIN_FIXED,
    T_CHAIN_AXIS,
    T_IMU_MOUNTS,
    T_FF_TAU,
    T_FEEDFORWARD,
    T_SWING_REACH_TIME,
    # The phase lock (PhaseLock): every body's fixed rotation (nb - 1, 3, 3), offset (1, nb - 1,
    # 3), joint-axis skews (nb - 1, 3, 3) ×2, masses (1, 1, nb), COMs (1, nb, 3); the stance
    # soles in their feet (1, 2, 3); the COM estimator's pelvis-IMU mount (1, 3, 3); the
    # gait's COM x over a step per stance (1, 2, m) and its τ (1, 1, m); the toe-outs (1, 1, 2);
    # per swing side, 1.0 at that leg's joints (1, 2, n).
    T_BODY_FIXED,
    T_BODY_OFFSET,
    T_BODY_SKEW,
    T_BODY_SKEW2,
    T_BODY_MASS,
    T_BODY_COM,
    T_SOLE,
    T_LOCK_IMU,
    T_LOCK_X,
    T_LOCK_TAU,
    T_TOE_OUT,
    T_LEG_MASK,
    # The foot placement (HlipPlacement, SwingLegIK): each leg's chain (LegKinematics), fixed
    # rotations (2L, 3, 3), offsets (2, L, 3), axes (2, L, 3), axis skews (2L, 3, 3) ×2, and
    # sole in foot (1, 2, 3); the IK joints' ranges (2, 5, 2); the gait's COM position and
    # velocity over τ per stance (2, m, 3) ×2; per stance, walking axes → sole (2, 3, 3) and sole
    # → walking axes (2, 3, 3). The posture trim (PostureTrim): the nominal COP's τ (1, 1, k)
    # and (x, y) (1, 2, k), and each foot's cell positions in its sole (2, 4, 3).
    T_LEG_FIXED,
    T_LEG_OFFSET,
    T_LEG_AXIS,
    T_LEG_SKEW,
    T_LEG_SKEW2,
    T_LEG_SOLE,
    T_LEG_RANGE,
    T_PLACE_POSITION,
    T_PLACE_VELOCITY,
    T_WALK_IN_SOLE,
    T_SOLE_IN_WALK,
    T_TRIM_TAU,
    T_TRIM_COP,
    T_TRIM_CELLS,
) = (np.int64(k) for k in range(55))
# np.int64, not int: numba types a global int as a literal and compiles table_view once per
# table number (25 times, about 6 s of the first call); int64 globals share one compile.
N_TABLES = 55
# Integer tables, after the 4 × N_TABLES descriptors (offset, shape) in the packed int array:
# ankle (sagittal, Henke) and hip (frontal, sagittal) joint indices, (2, 2) each; the length L
# of the pelvis → tibia chains, then their joint indices (left, then right, MAX_CHAIN each).
I_ANKLE_INDEX = 4 * N_TABLES
I_HIP_INDEX = I_ANKLE_INDEX + 4
I_CHAIN_LENGTH = I_HIP_INDEX + 4
I_CHAIN_INDEX = I_CHAIN_LENGTH + 1
MAX_CHAIN = 8
# The phase lock's bodies: their count nb, then each body's parent and joint index (-1: none),
# MAX_BODIES each; then the two feet's body indices (left, right).
I_BODY_COUNT = I_CHAIN_INDEX + 2 * MAX_CHAIN
I_BODY_PARENT = I_BODY_COUNT + 1
MAX_BODIES = 32
I_BODY_JOINT = I_BODY_PARENT + MAX_BODIES
I_FOOT_BODY = I_BODY_JOINT + MAX_BODIES
# The heading loop's hip yaw joints (left, right).
I_YAW_INDEX = I_FOOT_BODY + 2
# The foot placement's legs: the chain length L, each leg's chain joint indices (MAX_LEG
# each), the swing-leg IK's five joints (model indices, 5 per leg) and their places in the chain.
I_LEG_LENGTH = I_YAW_INDEX + 2
I_LEG_JOINT = I_LEG_LENGTH + 1
MAX_LEG = 8
I_LEG_IK = I_LEG_JOINT + 2 * MAX_LEG
I_LEG_COLUMN = I_LEG_IK + 10
N_INTS = I_LEG_COLUMN + 10
# controller_tick's packed arguments: one int array holds the N_INTS above, then where each of
# the float arena's N_SEGMENTS segments starts (and the last one's end), then the reading's
# field offsets (N_OFFSETS, ``OFF_*``). The float arena: the tables, the state, the work
# scratch, the matrices (4 × 3 × 3), the torques, the requested torques, the status.
N_SEGMENTS = 7
I_SEGMENTS = N_INTS
I_OFFSETS = I_SEGMENTS + N_SEGMENTS + 1
N_OFFSETS = 7
N_PACKED_INTS = I_OFFSETS + N_OFFSETS
# Indices into ``params``.
(
    P_SWING_IK,
    P_PELVIS_LOOP,
    P_COP_FILTER,
    P_BLEND_TIME,
    P_IMPACT_THRESHOLD,
    P_IMPACT_MIN_PHASE,
    P_IMPACT_MAX_PHASE,
    P_IK_TOLERANCE,
    P_IK_MAX_ITERATIONS,
    P_PELVIS_KP,
    P_PELVIS_KD,
    P_HIP_ROLL,
    P_HIP_PITCH,
    P_HIP_ROLL_GAIN,
    P_HIP_PITCH_GAIN,
    # The fault monitor's thresholds (FaultConfig), for the fast check.
    P_TIME_GAP,
    P_Q_LIMIT,
    P_SPEED_LIMIT,
    P_GYRO_LIMIT,
    P_ACCEL_LIMIT,
    P_JUMP_MARGIN,
    P_QUAT_LOW,
    P_QUAT_HIGH,
    P_CELL_FULL_SCALE,
    P_CELL_NEGATIVE,
    P_CELL_TENSION,
    P_SHEAR_FRICTION,
    P_FOOT_LIMIT,
    P_DEAD_LOAD,
    P_COS_IMU_ENCODER,
    P_FEEDFORWARD,
    P_SWING_REACH,
    P_LEG_ROLL_SHIFT,
    # The phase lock (PhaseLockGains) and the bodies' total mass [kg].
    P_PHASE_LOCK,
    P_LOCK_GAIN,
    P_LOCK_BIAS_TIME,
    P_LOCK_RATE_LOW,
    P_LOCK_RATE_HIGH,
    P_LOCK_DEADBAND,
    P_TOTAL_MASS,
    # The heading loop (HeadingLoop): on, gain, max offset [rad], then the hip yaw joints'
    # ranges (left low, left high, right low, right high).
    P_HEADING,
    P_HEADING_GAIN,
    P_HEADING_MAX,
    P_YAW_RANGE,
) = range(44)
# The foot placement (HlipPlacement): on, gain, max offset (along, across) [m], ramp [τ],
# deadband [m], the deadbeat gain's velocity term [s]; the COM velocity filter's time constant
# [s]; the swing-leg IK's tolerance and iteration bound. The posture trim (PostureTrim): on,
# gain, limit [rad], COM height [m], min normal force [N].
(
    P_PLACEMENT,
    P_PLACE_GAIN,
    P_PLACE_MAX_ALONG,
    P_PLACE_MAX_ACROSS,
    P_PLACE_RAMP,
    P_PLACE_DEADBAND,
    P_PLACE_VELOCITY_GAIN,
    P_COM_TIME_CONSTANT,
    P_LEG_IK_TOLERANCE,
    P_LEG_IK_MAX_ITERATIONS,
    P_TRIM,
    P_TRIM_GAIN,
    P_TRIM_LIMIT,
    P_TRIM_HEIGHT,
    P_TRIM_MIN_FORCE,
) = range(47, 62)
# The swing level (HipRegulator's level terms): on, the roll and pitch gains, the ramp and the
# fade [τ].
P_SWING_LEVEL, P_LEVEL_ROLL_GAIN, P_LEVEL_PITCH_GAIN, P_LEVEL_RAMP, P_LEVEL_FADE = range(62, 67)
# The swing foot flattened before the landing (controller.swing_flat_weight): on, the window's
# start and end [τ].
P_SWING_FLAT, P_FLAT_START, P_FLAT_END = range(67, 70)
# The foot placement's COM velocity: 1.0 for ComEstimator's "kinematic" (from the encoder
# velocities and the pelvis gyro), 0.0 for its "difference".
P_COM_KINEMATIC = 70
# The foot placement's across clip towards the stance foot [m] (HlipPlacement.max_inward).
P_PLACE_MAX_INWARD = 71
# The phase lock's lateral timing (PhaseLockGains.lateral_gain [1/m], lateral_deadband [m],
# lateral_inward_gain [1/m]).
P_LOCK_LATERAL_GAIN, P_LOCK_LATERAL_DEADBAND, P_LOCK_LATERAL_INWARD_GAIN = 72, 73, 74
# The foot placement's along axis (HlipPlacement.along_gain, along_deadband [m]); P_PLACE_GAIN and
# P_PLACE_DEADBAND are the across axis's.
P_PLACE_ALONG_GAIN, P_PLACE_ALONG_DEADBAND = 75, 76
# The lateral wait's floor on the rate (PhaseLockGains.lateral_floor [-]).
P_LOCK_LATERAL_FLOOR = 77
N_PARAMS = 78
# Indices into ``state``: stance (0 left, 1 right), step start [s], last switch [s], steps, the
# swing-foot IK warm starts (q_sa, q_ha) of the left and right ankles; then, read only on a tick
# without the fast check (set by the caller from the fault monitor): impact detection off (safe
# state), and the load cells the impact sum ignores (left 0-3, right 0-3; 1.0 = ignored); then
# the phase lock's (PhaseLock): whether it has a bias, the bias, whether it has a last time,
# that time [s], and its last rate, error and difference (reported, not read); then the heading
# loop's (HeadingLoop): whether it has its reference, the reference [rad], this step's error sum
# and tick count, how many step means it has (at most 2), the last and the previous step mean,
# the command and the held offset [rad].
S_STANCE, S_STEP_START, S_SWITCH_TIME, S_STEPS, S_IK = 0, 1, 2, 3, 4
S_IMPACT_OFF = 8
S_EXCLUDED = 9
S_LOCK_HAS_BIAS, S_LOCK_BIAS, S_LOCK_HAS_LAST, S_LOCK_LAST_TIME = 17, 18, 19, 20
S_LOCK_RATE, S_LOCK_ERROR, S_LOCK_DIFFERENCE = 21, 22, 23
S_HEADING_HAS_REF, S_HEADING_REF, S_HEADING_SUM, S_HEADING_COUNT = 24, 25, 26, 27
S_HEADING_MEANS, S_HEADING_MEAN_LAST, S_HEADING_MEAN_PREV = 28, 29, 30
S_HEADING_COMMAND, S_HEADING_HELD = 31, 32
# The foot placement's: the swing and the stance leg's IK offsets (5 each) [rad], the landing
# shift (3) [m], the last Δu (2) [m]; the COM estimator's (ComEstimator; the position and the
# stance are read by "difference" only): whether
# it has a last tick, its time [s], position (3) [m] and stance, the filtered velocity (3)
# [m/s] and the last heading [rad]. The posture trim's: roll, pitch [rad], this step's COP
# error sum (2) [m] and count, the last step's mean error (2) [m], whether it has one.
S_PLACE_SWING, S_PLACE_STANCE, S_PLACE_SHIFT, S_PLACE_OFFSET = 33, 38, 43, 46
S_COM_HAS_LAST, S_COM_LAST_TIME, S_COM_LAST_POSITION, S_COM_LAST_STANCE = 48, 49, 50, 53
S_COM_VELOCITY, S_COM_HEADING = 54, 57
S_TRIM_ROLL, S_TRIM_PITCH, S_TRIM_SUM, S_TRIM_COUNT, S_TRIM_LAST, S_TRIM_HAS_LAST = 58, 59, 60, 62, 63, 65
# The swing level's: its roll and pitch terms at the last tick (the swing leg's), and those the
# landed leg fades out [rad of leg].
S_LEVEL_LAST, S_LEVEL_HELD = 66, 68
# The lateral timing's e_out [m] (the placement law's across error at the last tick, positive
# towards the swing foot; 0 at a step's first tick).
S_LOCK_OUTWARD = 70
N_STATE = 71
# Indices into ``status``.
(
    ST_PHASE,
    ST_IMPACT,
    ST_CONVERGED,
    ST_ITERATIONS,
    ST_SATURATED,
    ST_RPY,
) = range(6)
N_STATUS = 8
TICK_OK, TICK_NEEDS_SLOW_PATH = 0, 1
WORK_POWERS = 128
"""Offset of τ's powers in the scratch ``work`` (which needs WORK_POWERS + degree + 1 floats)."""
WORK_SCRATCH = 49
"""Floats of ``work`` after the setpoint (2n + 8) that a tick uses for its intermediate values;
the torque feedforward's n values follow them (so a tick needs 3n + 8 + WORK_SCRATCH floats
below :data:`WORK_POWERS`)."""
LOCK_SCRATCH = 66
"""Floats of the COM estimate's scratch ``lock_work`` beyond its bodies' poses and COMs (15 per body) and
the n joints: five 3×3 matrices and seven 3-vectors."""
# The foot placement's scratch ``place_work`` (PLACE_SCRATCH floats; n <= MAX_PLACE_JOINTS),
# viewed once per tick (a reshape costs ≈ 80 ms of the first call's
# compile per call site): four slots of three 3×3 matrices (a leg pose's rotation and two of
# its scratch; the fourth: the walking-axes product), three leg poses' vectors (the sole, a
# scratch vector, then the chain's axes and origins, MAX_LEG each), the IK's Jacobian and its
# elimination copy, 30 floats of vectors, two joint vectors.
MAX_PLACE_JOINTS = 64
POSE_VECTORS = 2 + 2 * MAX_LEG
PLACE_MATS = 0
PLACE_POSES = PLACE_MATS + 4 * 27
PLACE_SYSTEM = PLACE_POSES + 3 * POSE_VECTORS * 3
PLACE_VECTORS = PLACE_SYSTEM + 50
PLACE_JOINTS = PLACE_VECTORS + 30
PLACE_JOINTS2 = PLACE_JOINTS + MAX_PLACE_JOINTS
PLACE_SCRATCH = PLACE_JOINTS2 + MAX_PLACE_JOINTS
COP_SINGULAR = 1e-12
"""exostab.control.cop_filter.SINGULAR (a copy: numba freezes globals into its disk cache;
CompiledController checks that they agree)."""
PELVIS_SINGULAR = 1e-9
"""exostab.control.pelvis_loop.SINGULAR (a copy, checked likewise)."""
COM_VELOCITY_STEP = 1e-4
"""exostab.control.com_estimator's step of the kinematic velocity's central difference [s] (a
copy, checked likewise)."""
QUAT_NORM_SLACK = 1e-9
"""The fast check's quaternion-norm window is this much narrower than the monitor's, and its
IMU/encoder angle 10 % tighter: a reading near a threshold goes to the monitor, which decides
(the two computations may round differently)."""


@njit
def _quat_to_matrix(buffer, start, out):
    w, x, y, z = buffer[start], buffer[start + 1], buffer[start + 2], buffer[start + 3]
    norm = math.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / norm, x / norm, y / norm, z / norm
    out[0, 0] = 1 - 2 * (y * y + z * z)
    out[0, 1] = 2 * (x * y - w * z)
    out[0, 2] = 2 * (x * z + w * y)
    out[1, 0] = 2 * (x * y + w * z)
    out[1, 1] = 1 - 2 * (x * x + z * z)
    out[1, 2] = 2 * (y * z - w * x)
    out[2, 0] = 2 * (x * z - w * y)
    out[2, 1] = 2 * (y * z + w * x)
    out[2, 2] = 1 - 2 * (x * x + y * y)


@njit
def _axis_rotation(skew_a, skew_a2, angle, out):
    s, c1 = math.sin(angle), 1.0 - math.cos(angle)
    for i in range(3):
        for j in range(3):
            out[i, j] = (1.0 if i == j else 0.0) + s * skew_a[i, j] + c1 * skew_a2[i, j]


@njit
def _rpy(rotation, out, start):
    out[start] = math.atan2(rotation[2, 1], rotation[2, 2])
    out[start + 1] = math.atan2(-rotation[2, 0], math.hypot(rotation[0, 0], rotation[1, 0]))
    out[start + 2] = math.atan2(rotation[1, 0], rotation[0, 0])


@njit
def _smoothstep(x):
    x = min(max(x, 0.0), 1.0)
    return x * x * (3.0 - 2.0 * x)


@njit
def _remainder_tau(x):
    # math.remainder(x, 2π): exact (x itself) for |x| <= π, which is every walk that stands.
    tau = 2.0 * math.pi
    if abs(x) <= math.pi:
        return x
    return x - np.round(x / tau) * tau


@njit
def _fast_check(buffer, offsets, n_joints, params, floats, ints, has_last, last, dt, matrices):
    # True when the reading certainly passes every rule of the fault monitor
    # (exostab.control.fault_monitor.FaultMonitor.check); False sends it to the monitor.
    time = buffer[0]
    if not math.isfinite(time):
        return False
    elapsed = 0.0
    if has_last:
        elapsed = time - last[0]
        if not (elapsed > 0.0 and elapsed <= params[P_TIME_GAP] * dt):
            return False
        stale = True
        for k in range(1, buffer.size):
            if buffer[k] != last[k]:
                stale = False
                break
        if stale:
            return False
    q0, v0 = offsets[OFF_Q], offsets[OFF_V]
    q_limit, speed_limit = params[P_Q_LIMIT], params[P_SPEED_LIMIT]
    jump = speed_limit * elapsed + params[P_JUMP_MARGIN]
    for k in range(n_joints):
        if not abs(buffer[q0 + k]) <= q_limit:
            return False
        if not abs(buffer[v0 + k]) <= speed_limit:
            return False
        if has_last and not abs(buffer[q0 + k] - last[q0 + k]) <= jump:
            return False
    low, high = params[P_QUAT_LOW] + QUAT_NORM_SLACK, params[P_QUAT_HIGH] - QUAT_NORM_SLACK
    for which in (OFF_PELVIS, OFF_IMU_LEFT, OFF_IMU_RIGHT):
        start = offsets[which]
        for k in range(4):
            if not abs(buffer[start + k]) <= 10.0:
                return False
        w, x, y, z = buffer[start], buffer[start + 1], buffer[start + 2], buffer[start + 3]
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if not low <= norm <= high:
            return False
        for k in range(3):
            if not abs(buffer[start + 4 + k]) <= params[P_GYRO_LIMIT]:
                return False
            if not abs(buffer[start + 7 + k]) <= params[P_ACCEL_LIMIT]:
                return False
    full_scale, negative = params[P_CELL_FULL_SCALE], params[P_CELL_NEGATIVE]
    for which in (OFF_CELLS_LEFT, OFF_CELLS_RIGHT):
        start = offsets[which]
        for k in range(12):
            if not abs(buffer[start + k]) < full_scale:
                return False
        total = buffer[start + 2]
        shear_x, shear_y = buffer[start], buffer[start + 1]
        for cell in range(1, 4):
            total += buffer[start + 3 * cell + 2]
            shear_x += buffer[start + 3 * cell]
            shear_y += buffer[start + 3 * cell + 1]
        shear = math.sqrt(shear_x * shear_x + shear_y * shear_y)
        # 1e-6 N of slack: the monitor's sums may round differently; it decides near the line.
        if not (
            total >= -negative - params[P_SHEAR_FRICTION] * shear + 1e-6 and total <= params[P_FOOT_LIMIT]
        ):
            return False
        floor = -negative - params[P_CELL_TENSION] * (abs(total) + shear) + 1e-6
        for cell in range(4):
            if not buffer[start + 3 * cell + 2] >= floor:
                return False
        if total > params[P_DEAD_LOAD]:
            for cell in range(4):
                c = start + 3 * cell
                if buffer[c] == 0.0 and buffer[c + 1] == 0.0 and buffer[c + 2] == 0.0:
                    return False
    for side in range(2):
        if _imu_encoder_cos(buffer, offsets, side, floats, ints, matrices) < params[P_COS_IMU_ENCODER]:
            return False
    return True


@njit
def interp_increasing(x, xp, fp):
    """``np.interp(x, xp, fp)`` for a scalar ``x`` and a strictly increasing ``xp``, in numpy's
    operations and order (``arr_interp`` in numpy's ``compiled_base.c``): numba's own
    ``np.interp`` costs ≈ 2 s of the first call's compile."""
    n = xp.size
    if math.isnan(x):
        return x
    if x < xp[0]:
        return fp[0]
    if x >= xp[n - 1]:  # beyond: the right value; on the last node: its value
        return fp[n - 1]
    low, high = 0, n - 1  # xp[low] <= x < xp[high]
    while high - low > 1:
        middle = (low + high) // 2
        if xp[middle] <= x:
            low = middle
        else:
            high = middle
    if xp[low] == x:
        return fp[low]
    slope = (fp[low + 1] - fp[low]) / (xp[low + 1] - xp[low])
    result = slope * (x - xp[low]) + fp[low]
    if math.isnan(result):
        result = slope * (x - xp[low + 1]) + fp[low + 1]
        if math.isnan(result) and fp[low] == fp[low + 1]:
            result = fp[low]
    return result


@njit
def _imu_encoder_cos(buffer, offsets, side, floats, ints, matrices):
    """cos of the angle between the tibia IMU's measured orientation relative to the pelvis IMU
    and the one the hip and knee encoders predict (ImuEncoderCheck.angle)."""
    length = ints[I_CHAIN_LENGTH]
    fixed = table_view(floats, ints, T_CHAIN_FIXED)
    axes = table_view(floats, ints, T_CHAIN_AXIS)[side]
    mounts = table_view(floats, ints, T_IMU_MOUNTS)
    a, b, c, d = matrices[0], matrices[1], matrices[2], matrices[3]
    # Copies are loops, not slice assignments, in this module: numba's slice assignment compiles
    # its shape-mismatch message (string formatting, about 3 s of the first call).
    for i in range(3):
        for j in range(3):
            a[i, j] = mounts[0, i, j]
    q0 = offsets[OFF_Q]
    for k in range(length):
        times3_into(a, fixed[side * length + k], b)
        axis = axes[k]
        angle = buffer[q0 + ints[I_CHAIN_INDEX + side * MAX_CHAIN + k]]
        x, y, z = axis[0], axis[1], axis[2]
        co, si = math.cos(angle), math.sin(angle)
        t = 1.0 - co
        c[0, 0], c[0, 1], c[0, 2] = co + x * x * t, x * y * t - z * si, x * z * t + y * si
        c[1, 0], c[1, 1], c[1, 2] = y * x * t + z * si, co + y * y * t, y * z * t - x * si
        c[2, 0], c[2, 1], c[2, 2] = z * x * t - y * si, z * y * t + x * si, co + z * z * t
        times3_into(b, c, a)
    times3_into(a, mounts[1 + side], b)  # predicted tibia IMU → pelvis IMU
    _quat_to_matrix(buffer, offsets[OFF_PELVIS], c)
    _quat_to_matrix(buffer, offsets[OFF_IMU_LEFT + side], d)
    times3_into(c.T, d, a)  # measured
    trace = 0.0
    for i in range(3):
        for j in range(3):
            trace += a[i, j] * b[i, j]
    return (trace - 1.0) / 2.0


@njit
def _ik_residual(row, q_sagittal, q_henke, henke, out):
    c, s_ = math.cos(q_sagittal), math.sin(q_sagittal)
    w0 = row[0] * c - row[2] * s_
    w1 = row[1]
    w2 = row[0] * s_ + row[2] * c
    d0, d1, d2 = -w2, 0.0, w0
    ax, ay, az = henke[0], henke[1], henke[2]
    ch, sh = math.cos(q_henke), math.sin(q_henke)
    t = 1.0 - ch
    m00, m10, m20 = ch + ax * ax * t, az * sh + ay * ax * t, -ay * sh + az * ax * t
    m01, m11, m21 = -az * sh + ax * ay * t, ch + ay * ay * t, ax * sh + az * ay * t
    m02, m12, m22 = ay * sh + ax * az * t, -ax * sh + ay * az * t, ch + az * az * t
    v0 = w0 * m00 + w1 * m10 + w2 * m20
    v1 = w0 * m01 + w1 * m11 + w2 * m21
    v2 = w0 * m02 + w1 * m12 + w2 * m22
    out[0] = v0
    out[1] = v1
    out[2] = d0 * m00 + d1 * m10 + d2 * m20
    out[3] = v1 * az - v2 * ay
    out[4] = d0 * m01 + d1 * m11 + d2 * m21
    out[5] = v2 * ax - v0 * az


@njit
def _swing_ik(state, side, row, henke, ranges, t0, t1, tolerance, max_iterations, scratch, result):
    """SwingFootIK.solve: result = (q_sa, q_ha, converged, iterations)."""
    ik = S_IK + 2 * side
    q_sa, q_h = state[ik], state[ik + 1]
    iterations = 0
    _ik_residual(row, q_sa, q_h, henke, scratch)
    r0, r1 = scratch[0] - t0, scratch[1] - t1
    residual_norm = max(abs(r0), abs(r1))
    while residual_norm >= tolerance and iterations < max_iterations:
        j00, j01, j10, j11 = scratch[2], scratch[3], scratch[4], scratch[5]
        determinant = j00 * j11 - j01 * j10
        if not abs(determinant) > 1e-9:
            break
        q_sa -= (j11 * r0 - j01 * r1) / determinant
        q_h -= (-j10 * r0 + j00 * r1) / determinant
        iterations += 1
        _ik_residual(row, q_sa, q_h, henke, scratch)
        r0, r1 = scratch[0] - t0, scratch[1] - t1
        residual_norm = max(abs(r0), abs(r1))
    finite = math.isfinite(q_sa) and math.isfinite(q_h)
    inside = ranges[0, 0] <= q_sa <= ranges[0, 1] and ranges[1, 0] <= q_h <= ranges[1, 1]
    converged = finite and residual_norm < tolerance and inside
    if not finite:
        q_sa, q_h = state[ik], state[ik + 1]
    q_sa = min(max(q_sa, ranges[0, 0]), ranges[0, 1])
    q_h = min(max(q_h, ranges[1, 0]), ranges[1, 1])
    state[ik], state[ik + 1] = q_sa, q_h
    result[0], result[1] = q_sa, q_h
    result[2] = 1.0 if converged else 0.0
    result[3] = iterations


@njit
def _cop_filter(t_sa, t_h, force, cop, axes, rows, clipped, moments, out):
    """CopFilter.filter → out = (torque_sa, torque_h, saturated).

    cop: (x0, x1, y0, y1, z_sole, min_normal_force); axes: (6,) the sagittal axis seen from the
    foot and the Henke axis; rows (2, 2), clipped (2,), moments (2,): scratch."""
    if not (force[2] >= cop[5] and math.isfinite(t_sa) and math.isfinite(t_h)):
        out[0], out[1], out[2] = 0.0, 0.0, 1.0
        return
    fx, fy, fz = force[0], force[1], force[2]
    z = cop[4]
    # (p × F)·axis = x (sz Fy − sy Fz) + y (sx Fz − sz Fx) + z (sy Fx − sx Fy)
    for k in range(2):
        sx, sy, sz = axes[3 * k], axes[3 * k + 1], axes[3 * k + 2]
        rows[k, 0] = sz * fy - sy * fz
        rows[k, 1] = sx * fz - sz * fx
        moments[k] = z * (sy * fx - sx * fy)  # the offsets, for now
    offset_sa, offset_h = moments[0], moments[1]
    a, b, c, d = rows[0, 0], rows[0, 1], rows[1, 0], rows[1, 1]
    right0, right1 = -t_sa - offset_sa, -t_h - offset_h
    determinant = a * d - b * c
    if not abs(determinant) > COP_SINGULAR * (fx * fx + fy * fy + fz * fz):
        out[0], out[1], out[2] = 0.0, 0.0, 1.0
        return
    x = (d * right0 - b * right1) / determinant
    y = (a * right1 - c * right0) / determinant
    if cop[0] - 1e-9 <= x <= cop[1] + 1e-9 and cop[2] - 1e-9 <= y <= cop[3] + 1e-9:
        out[0], out[1], out[2] = t_sa, t_h, 0.0
        return
    clipped[0] = min(max(x, cop[0]), cop[1])
    clipped[1] = min(max(y, cop[2]), cop[3])
    apply_rows_into(rows, clipped, moments)  # fixed_order.apply2
    out[0] = -(moments[0] + offset_sa)
    out[1] = -(moments[1] + offset_h)
    out[2] = 1.0


@njit
def _body_poses(joints, floats, ints, rotations, positions, m_parent, m_axis, v_tmp):
    """BodyKinematics.poses at ``joints``: every body's rotation and position in the pelvis."""
    nb = ints[I_BODY_COUNT]
    fixed = table_view(floats, ints, T_BODY_FIXED)
    body_offset = table_view(floats, ints, T_BODY_OFFSET)[0]
    skew = table_view(floats, ints, T_BODY_SKEW)
    skew2 = table_view(floats, ints, T_BODY_SKEW2)
    for i in range(3):
        for j in range(3):
            rotations[0, i, j] = 1.0 if i == j else 0.0
        positions[0, i] = 0.0
    for k in range(1, nb):
        parent = ints[I_BODY_PARENT + k]
        joint = ints[I_BODY_JOINT + k]
        if joint >= 0:
            times3_into(rotations[parent], fixed[k - 1], m_parent)
            _axis_rotation(skew[k - 1], skew2[k - 1], joints[joint], m_axis)
            times3_into(m_parent, m_axis, rotations[k])
        else:
            times3_into(rotations[parent], fixed[k - 1], rotations[k])
        apply3_into(rotations[parent], body_offset[k - 1], v_tmp)
        for i in range(3):
            positions[k, i] = positions[parent, i] + v_tmp[i]


@njit
def _com_in_pelvis(floats, ints, params, rotations, positions, coms, com):
    """BodyKinematics.com_in_pelvis from :func:`_body_poses` into ``com`` (3,)."""
    nb = ints[I_BODY_COUNT]
    masses = table_view(floats, ints, T_BODY_MASS)[0, 0]
    coms_in_body = table_view(floats, ints, T_BODY_COM)[0]
    total = params[P_TOTAL_MASS]
    for b in range(nb):
        c = coms_in_body[b]
        r = rotations[b]
        for i in range(3):
            # numpy's einsum("nij,nj->ni") sums its three products as (0 + 2) + 1 (two SIMD lanes).
            coms[b, i] = positions[b, i] + ((r[i, 0] * c[0] + r[i, 2] * c[2]) + r[i, 1] * c[1])
    row_times_into(masses, coms[:nb], com)
    for i in range(3):
        com[i] = com[i] / total


@njit
def _stance_offset_in_pelvis(floats, ints, params, stance, joints, body, out):
    """ComEstimator._offset_in_pelvis at ``joints``: the COM − ``stance`` sole [m] in the pelvis
    frame, into ``out`` (``body``: :func:`_body_views`; its poses are overwritten)."""
    rotations, positions, positions_com, _, mats, vectors = body
    v_tmp, com = vectors[0], vectors[1]
    _body_poses(joints, floats, ints, rotations, positions, mats[0], mats[1], v_tmp)
    _com_in_pelvis(floats, ints, params, rotations, positions, positions_com, com)
    foot = ints[I_FOOT_BODY + stance]
    apply3_into(rotations[foot], table_view(floats, ints, T_SOLE)[0, stance], v_tmp)
    for i in range(3):
        out[i] = com[i] - (positions[foot, i] + v_tmp[i])


@njit
def _com_over_stance(buffer, offsets, floats, ints, params, stance, q, qd, body):
    """ComEstimator._position_and_heading (axes "stance_heading") on the measured joints with
    the swing leg's at the gait's posture ``qd`` (it does not chase its own leg): writes the COM
    − stance sole offset in world axes into ``body``'s offset vector and returns the stance
    sole's yaw less its toe-out [rad]. ``body``: the views of :func:`_body_views`."""
    n = q.size
    rotations, _, _, joints, mats, vectors = body
    swing = 1 - stance
    m_imu, m_pelvis, m_sole = mats[2], mats[3], mats[4]
    offset_in_pelvis, offset = vectors[2], vectors[3]
    leg_mask = table_view(floats, ints, T_LEG_MASK)[0, swing]
    for k in range(n):
        joints[k] = qd[k] if leg_mask[k] > 0.0 else q[k]
    _stance_offset_in_pelvis(floats, ints, params, stance, joints, body, offset_in_pelvis)
    foot = ints[I_FOOT_BODY + stance]
    _quat_to_matrix(buffer, offsets[OFF_PELVIS], m_imu)
    times3_into(m_imu, table_view(floats, ints, T_LOCK_IMU)[0].T, m_pelvis)
    apply3_into(m_pelvis, offset_in_pelvis, offset)
    times3_into(m_pelvis, rotations[foot], m_sole)
    return math.atan2(m_sole[1, 0], m_sole[0, 0]) - table_view(floats, ints, T_TOE_OUT)[0, 0, stance]


@njit(inline=True)
def _body_views(lock_work, nb, n):
    """The COM estimate's views on ``lock_work``: every body's rotation (nb, 3, 3), position and
    COM (nb, 3), a joint vector (n,), five 3×3 matrices and seven 3-vectors (the fourth: the COM
    offset that :func:`_com_over_stance` writes; the seventh: the raw velocity that
    :func:`_kinematic_com_velocity` writes)."""
    rest = lock_work[15 * nb + n : 15 * nb + n + LOCK_SCRATCH]
    return (
        c_view(lock_work, 0, (nb, 3, 3)),
        c_view(lock_work, 9 * nb, (nb, 3)),
        c_view(lock_work, 12 * nb, (nb, 3)),
        lock_work[15 * nb : 15 * nb + n],
        c_view(rest, 0, (5, 3, 3)),
        c_view(rest, 45, (7, 3)),
    )


@njit
def _kinematic_com_velocity(buffer, offsets, floats, ints, params, stance, q, v, qd, vd, yaw, body):
    """ComEstimator.kinematic_velocity (axes "stance_heading") after :func:`_com_over_stance`
    (its COM offset in the pelvis frame, its pelvis rotation and its joints, the measured ones
    with the swing leg's at the gait's ``qd``, are read from ``body``) with the joint rates the
    reference uses, the measured ``v`` with the swing leg's at ``vd``: writes the raw velocity
    [m/s] in the stance heading axes into ``body``'s seventh vector. The bodies' poses and the
    joint vector are overwritten; the world COM offset (fourth vector) is not."""
    n = q.size
    _, _, _, joints, mats, vectors = body
    offset_in_pelvis, ahead, behind, raw = vectors[2], vectors[4], vectors[5], vectors[6]
    m_pelvis, m_imu = mats[3], mats[2]
    leg_mask = table_view(floats, ints, T_LEG_MASK)[0, 1 - stance]
    step = COM_VELOCITY_STEP
    for k in range(n):
        joints[k] = qd[k] + step * vd[k] if leg_mask[k] > 0.0 else q[k] + step * v[k]
    _stance_offset_in_pelvis(floats, ints, params, stance, joints, body, ahead)
    for k in range(n):
        joints[k] = qd[k] - step * vd[k] if leg_mask[k] > 0.0 else q[k] - step * v[k]
    _stance_offset_in_pelvis(floats, ints, params, stance, joints, body, behind)
    # ω_pelvis = R_imu_in_pelvis · gyro (into m_imu's first row as a scratch 3-vector).
    gyro = offsets[OFF_PELVIS] + 4
    rotation_imu = table_view(floats, ints, T_LOCK_IMU)[0]
    omega = m_imu[0]
    for i in range(3):
        omega[i] = (
            rotation_imu[i, 0] * buffer[gyro]
            + rotation_imu[i, 1] * buffer[gyro + 1]
            + (rotation_imu[i, 2] * buffer[gyro + 2])
        )
    w0, w1, w2 = omega[0], omega[1], omega[2]
    o0, o1, o2 = offset_in_pelvis[0], offset_in_pelvis[1], offset_in_pelvis[2]
    two_step = 2.0 * step
    # (ω × r) + ∂r/∂q·q̇, the latter a central difference (the reference's order).
    ahead[0] = (w1 * o2 - w2 * o1) + (ahead[0] - behind[0]) / two_step
    ahead[1] = (w2 * o0 - w0 * o2) + (ahead[1] - behind[1]) / two_step
    ahead[2] = (w0 * o1 - w1 * o0) + (ahead[2] - behind[2]) / two_step
    apply3_into(m_pelvis, ahead, behind)
    c, s_ = math.cos(-yaw), math.sin(-yaw)
    raw[0] = c * behind[0] - s_ * behind[1]
    raw[1] = s_ * behind[0] + c * behind[1]
    raw[2] = behind[2]


@njit
def _phase_lock(floats, ints, params, state, stance, phase, duration, time, offset, yaw):
    """PhaseLock.update (its module docstring) from :func:`_com_over_stance`'s ``offset`` and
    ``yaw``: returns the rate r and updates the bias, the last time and the reported values in
    ``state``; the caller moves the step's start back by (r - 1)·dt and scales the joint
    velocities by r. ``duration`` [s]: the step's, as the reference reads it (before a leg swap
    at this tick)."""
    x = math.cos(-yaw) * offset[0] - math.sin(-yaw) * offset[1]
    tau_state = interp_increasing(
        x, table_view(floats, ints, T_LOCK_X)[0, stance], table_view(floats, ints, T_LOCK_TAU)[0, 0]
    )
    difference = tau_state - min(max(phase, 0.0), 1.0)
    dt = 0.0 if state[S_LOCK_HAS_LAST] == 0.0 else max(time - state[S_LOCK_LAST_TIME], 0.0)
    state[S_LOCK_HAS_LAST] = 1.0
    state[S_LOCK_LAST_TIME] = time
    if state[S_LOCK_HAS_BIAS] == 0.0:
        state[S_LOCK_HAS_BIAS] = 1.0
        state[S_LOCK_BIAS] = difference
    else:
        bias = state[S_LOCK_BIAS]
        state[S_LOCK_BIAS] = bias + dt / (params[P_LOCK_BIAS_TIME] + dt) * (difference - bias)
    error = difference - state[S_LOCK_BIAS]
    band = params[P_LOCK_DEADBAND]
    if band != 0.0:
        error = math.copysign(max(abs(error) - band, 0.0), error)
    rate = min(
        max(1.0 + params[P_LOCK_GAIN] * duration * error, params[P_LOCK_RATE_LOW]), params[P_LOCK_RATE_HIGH]
    )
    outward_gain, inward_gain = params[P_LOCK_LATERAL_GAIN], params[P_LOCK_LATERAL_INWARD_GAIN]
    if outward_gain > 0.0 or inward_gain != 0.0:
        band = params[P_LOCK_LATERAL_DEADBAND]
        beyond = max(state[S_LOCK_OUTWARD] - band, 0.0)
        within = max(-state[S_LOCK_OUTWARD] - band, 0.0)
        floor = min(rate, params[P_LOCK_LATERAL_FLOOR])
        rate = max(min(rate + outward_gain * beyond + inward_gain * within, params[P_LOCK_RATE_HIGH]), floor)
    state[S_LOCK_RATE] = rate
    state[S_LOCK_ERROR] = error
    state[S_LOCK_DIFFERENCE] = difference
    return rate, (rate - 1.0) * dt


@njit
def _clip(x, low, high):
    # np.clip's result, NaN kept (np.minimum(np.maximum(x, low), high)).
    if x < low:
        return low
    if x > high:
        return high
    return x


@njit(inline=True)
def _leg_tables(floats, ints):
    """The legs' chain tables, viewed once per tick (a view costs ≈ 0.1 µs)."""
    return (
        table_view(floats, ints, T_LEG_FIXED),
        table_view(floats, ints, T_LEG_OFFSET),
        table_view(floats, ints, T_LEG_AXIS),
        table_view(floats, ints, T_LEG_SKEW),
        table_view(floats, ints, T_LEG_SKEW2),
        table_view(floats, ints, T_LEG_SOLE)[0],
    )


@njit
def _leg_pose(legs, ints, side, joints, mats, vectors):
    """LegKinematics.pose of leg ``side`` at ``joints``: the foot's rotation into ``mats[0]``
    (``mats[1:3]``: scratch), the sole into ``vectors[0]`` (``vectors[1]``: scratch), the
    chain's axes into ``vectors[2 + k]`` and origins into ``vectors[2 + MAX_LEG + k]``;
    ``legs``: :func:`_leg_tables`."""
    length = ints[I_LEG_LENGTH]
    fixed, offsets, axes, skew, skew2, soles = legs
    offsets, axes = offsets[side], axes[side]
    rotation, m_fixed, m_axis = mats[0], mats[1], mats[2]
    sole, v_tmp = vectors[0], vectors[1]
    for i in range(3):
        for j in range(3):
            rotation[i, j] = 1.0 if i == j else 0.0
        sole[i] = 0.0  # the running position until the end
    for k in range(length):
        apply3_into(rotation, offsets[k], v_tmp)
        for i in range(3):
            sole[i] = sole[i] + v_tmp[i]
        times3_into(rotation, fixed[side * length + k], m_fixed)
        apply3_into(m_fixed, axes[k], vectors[2 + k])
        for i in range(3):
            vectors[2 + MAX_LEG + k, i] = sole[i]
        link = side * length + k
        _axis_rotation(skew[link], skew2[link], joints[ints[I_LEG_JOINT + side * MAX_LEG + k]], m_axis)
        times3_into(m_fixed, m_axis, rotation)
    apply3_into(rotation, soles[side], v_tmp)
    for i in range(3):
        sole[i] = sole[i] + v_tmp[i]


@njit
def _leg_residual(legs, ints, side, joints, target, up, target_up, mats, vectors, residual, jacobian):
    """SwingLegIK.residual: ``residual`` (5,) and ``jacobian`` (5, 5) at ``joints`` (``mats``,
    ``vectors``: a pose's, :func:`_leg_pose`)."""
    _leg_pose(legs, ints, side, joints, mats, vectors)
    rotation, sole = mats[0], vectors[0]
    for i in range(3):
        residual[i] = sole[i] - target[i]
    for i in range(2):
        # (Rᵀ u)[i] in apply3's order.
        residual[3 + i] = (
            (rotation[0, i] * up[0] + rotation[1, i] * up[1]) + rotation[2, i] * up[2]
        ) - target_up[i]
    for j in range(5):
        c = ints[I_LEG_COLUMN + 5 * side + j]
        axis, origin = vectors[2 + c], vectors[2 + MAX_LEG + c]
        a0, a1, a2 = axis[0], axis[1], axis[2]
        d0, d1, d2 = sole[0] - origin[0], sole[1] - origin[1], sole[2] - origin[2]
        jacobian[0, j] = a1 * d2 - a2 * d1
        jacobian[1, j] = a2 * d0 - a0 * d2
        jacobian[2, j] = a0 * d1 - a1 * d0
        c0 = up[1] * a2 - up[2] * a1
        c1 = up[2] * a0 - up[0] * a2
        c2 = up[0] * a1 - up[1] * a0
        for i in range(2):
            jacobian[3 + i, j] = (rotation[0, i] * c0 + rotation[1, i] * c1) + rotation[2, i] * c2


@njit
def _max_abs(values):
    # np.abs(values).max(), NaN propagated.
    worst = 0.0
    for k in range(values.size):
        if math.isnan(values[k]):
            return values[k]
        worst = max(worst, abs(values[k]))
    return worst


@njit
def solve_linear(matrix, rhs, a, x):
    """leg_kinematics.solve_linear into ``x`` (``a``: the elimination's copy of ``matrix``);
    False when a pivot is exactly zero."""
    n = x.size
    for i in range(n):
        x[i] = rhs[i]
        for j in range(n):
            a[i, j] = matrix[i, j]
    for k in range(n):
        pivot, best = k, abs(a[k, k])
        if not math.isnan(best):
            for i in range(k + 1, n):
                value = abs(a[i, k])
                if math.isnan(value):
                    pivot = i
                    break
                if value > best:
                    pivot, best = i, value
        if a[pivot, k] == 0.0:
            return False
        if pivot != k:
            for j in range(n):
                a[k, j], a[pivot, j] = a[pivot, j], a[k, j]
            x[k], x[pivot] = x[pivot], x[k]
        for i in range(k + 1, n):
            factor = a[i, k] / a[k, k]
            for j in range(k + 1, n):
                a[i, j] = a[i, j] - factor * a[k, j]
            x[i] = x[i] - factor * x[k]
    for i in range(n - 1, -1, -1):
        total = x[i]
        for j in range(i + 1, n):
            total = total - a[i, j] * x[j]
        x[i] = total / a[i, i]
    return True


@njit
def _com_in_stance_sole(floats, ints, params, stance, joints, body, legs, mats, vectors, out):
    """ComReference.com_in_stance_sole: the COM − ``stance`` sole [m] in walking axes at
    ``joints``, into ``out`` (``body``: :func:`_body_views`; ``mats``, ``vectors``: a pose's)."""
    rotations, positions, positions_com, _, body_mats, body_vectors = body
    v_tmp, com, in_sole = body_vectors[0], body_vectors[1], body_vectors[2]
    _body_poses(joints, floats, ints, rotations, positions, body_mats[0], body_mats[1], v_tmp)
    _com_in_pelvis(floats, ints, params, rotations, positions, positions_com, com)
    _leg_pose(legs, ints, stance, joints, mats, vectors)
    rotation, sole = mats[0], vectors[0]
    for i in range(3):
        v_tmp[i] = com[i] - sole[i]
    for i in range(3):
        in_sole[i] = (rotation[0, i] * v_tmp[0] + rotation[1, i] * v_tmp[1]) + rotation[2, i] * v_tmp[2]
    apply3_into(table_view(floats, ints, T_SOLE_IN_WALK)[stance], in_sole, out)


@njit
def _landing_shift(floats, ints, params, state, stance, qd, body, place, mats, poses):
    """At an impact: HlipPlacement.landing_shift of the new ``stance`` leg landed with its IK
    offset, from the gait's posture at τ = 0 (``qd``), into ``state``."""
    n = qd.size
    landed = place[PLACE_JOINTS2 : PLACE_JOINTS2 + n]
    for k in range(n):
        landed[k] = qd[k]
    for j in range(5):
        index = ints[I_LEG_IK + 5 * stance + j]
        landed[index] = landed[index] + state[S_PLACE_STANCE + j]
    shifted = place[PLACE_VECTORS : PLACE_VECTORS + 3]
    nominal = place[PLACE_VECTORS + 3 : PLACE_VECTORS + 6]
    legs = _leg_tables(floats, ints)
    _com_in_stance_sole(floats, ints, params, stance, landed, body, legs, mats[0], poses[0], shifted)
    _com_in_stance_sole(floats, ints, params, stance, qd, body, legs, mats[0], poses[0], nominal)
    for i in range(3):
        state[S_PLACE_SHIFT + i] = shifted[i] - nominal[i]


@njit(inline=True)
def _place_views(place):
    """The foot placement's views on its scratch ``place``: (4, 3, 3, 3) matrices, (3,
    POSE_VECTORS, 3) pose vectors, the IK's (2, 5, 5) system (see PLACE_SCRATCH)."""
    return (
        c_view(place, PLACE_MATS, (4, 3, 3, 3)),
        c_view(place, PLACE_POSES, (3, POSE_VECTORS, 3)),
        c_view(place, PLACE_SYSTEM, (2, 5, 5)),
    )


@njit
def _foot_placement(
    floats,
    ints,
    params,
    state,
    stance,
    phase,
    time,
    qd,
    durations,
    offset,
    yaw,
    raw,
    place,
    mats,
    poses,
    system,
):
    """ComEstimator.update, HlipPlacement.offset and the controller's ``_place_swing_foot`` on
    the joint targets ``qd`` (in place); ``offset`` and ``yaw``: from :func:`_com_over_stance`;
    ``raw``: the kinematic velocity from :func:`_kinematic_com_velocity` (read only with
    :data:`P_COM_KINEMATIC`); ``mats``, ``poses``, ``system``: the views of
    :func:`_place_views`. Returns whether the swing-leg IK converged."""
    n = qd.size
    swing = 1 - stance
    # ComEstimator: the position in the stance heading axes, the filtered difference velocity.
    c, s_ = math.cos(-yaw), math.sin(-yaw)
    p0, p1, p2 = c * offset[0] - s_ * offset[1], s_ * offset[0] + c * offset[1], offset[2]
    if params[P_COM_KINEMATIC] > 0.0:
        # "kinematic": the raw velocity low-passed; no carry-over at a leg swap (it is the
        # new stance's already).
        if state[S_COM_HAS_LAST] == 0.0 or time <= state[S_COM_LAST_TIME]:
            for i in range(3):
                state[S_COM_VELOCITY + i] = raw[i]
        else:
            dt = time - state[S_COM_LAST_TIME]
            blend = dt / (params[P_COM_TIME_CONSTANT] + dt)
            for i in range(3):
                velocity = state[S_COM_VELOCITY + i]
                state[S_COM_VELOCITY + i] = velocity + blend * (raw[i] - velocity)
    elif state[S_COM_HAS_LAST] > 0.0 and state[S_COM_LAST_STANCE] != stance:
        # New stance frame: the velocity carried over into its axes.
        turn = state[S_COM_HEADING] - yaw
        ct, st = math.cos(turn), math.sin(turn)
        w0, w1 = state[S_COM_VELOCITY], state[S_COM_VELOCITY + 1]
        state[S_COM_VELOCITY] = ct * w0 - st * w1
        state[S_COM_VELOCITY + 1] = st * w0 + ct * w1
    elif state[S_COM_HAS_LAST] > 0.0 and time > state[S_COM_LAST_TIME]:
        dt = time - state[S_COM_LAST_TIME]
        blend = dt / (params[P_COM_TIME_CONSTANT] + dt)
        for i, value in ((0, p0), (1, p1), (2, p2)):
            raw = (value - state[S_COM_LAST_POSITION + i]) / dt
            velocity = state[S_COM_VELOCITY + i]
            state[S_COM_VELOCITY + i] = velocity + blend * (raw - velocity)
    state[S_COM_HAS_LAST] = 1.0
    state[S_COM_LAST_TIME] = time
    state[S_COM_LAST_POSITION], state[S_COM_LAST_POSITION + 1], state[S_COM_LAST_POSITION + 2] = p0, p1, p2
    state[S_COM_LAST_STANCE] = stance
    state[S_COM_HEADING] = yaw
    # HlipPlacement.offset: the law against the gait's COM, moved by the fading landing shift.
    positions = table_view(floats, ints, T_PLACE_POSITION)[stance]
    velocities = table_view(floats, ints, T_PLACE_VELOCITY)[stance]
    samples = positions.shape[0]
    x = min(max(phase, 0.0), 1.0) * (samples - 1)
    k = min(int(x), samples - 2)
    w = x - k
    ramp = params[P_PLACE_RAMP]
    weight = 1.0 - _smoothstep(phase / ramp)
    ramp_x = phase / ramp
    rate = 0.0 if not 0.0 < ramp_x < 1.0 else -6.0 * ramp_x * (1.0 - ramp_x) / ramp
    rate = rate / durations[stance]
    position_now = (p0, p1)
    for axis in range(2):
        reference_position = (1 - w) * positions[k, axis] + w * positions[k + 1, axis]
        reference_velocity = (1 - w) * velocities[k, axis] + w * velocities[k + 1, axis]
        reference_position = reference_position + weight * state[S_PLACE_SHIFT + axis]
        reference_velocity = reference_velocity + rate * state[S_PLACE_SHIFT + axis]
        error = (position_now[axis] - reference_position) + params[P_PLACE_VELOCITY_GAIN] * (
            state[S_COM_VELOCITY + axis] - reference_velocity
        )
        if axis == 0:
            gain, deadband = params[P_PLACE_ALONG_GAIN], params[P_PLACE_ALONG_DEADBAND]
        else:
            gain, deadband = params[P_PLACE_GAIN], params[P_PLACE_DEADBAND]
        if deadband > 0.0:
            sign = 1.0 if error > 0.0 else (-1.0 if error < 0.0 else error)
            error = sign * max(abs(error) - deadband, 0.0)
        if axis == 1:
            # The lateral timing's e_out: a left stance's swing foot is on the right (−y).
            state[S_LOCK_OUTWARD] = -error if stance == 0 else error
        # HlipPlacement's clip: the across one towards the stance foot (+y for a left stance,
        # whose swing foot is on the right) is its own.
        low = high = params[P_PLACE_MAX_ALONG + axis]
        if axis == 1:
            if stance == 0:
                high = params[P_PLACE_MAX_INWARD]
            else:
                low = params[P_PLACE_MAX_INWARD]
        state[S_PLACE_OFFSET + axis] = _clip(gain * error, -low, high)
    # _place_swing_foot: the poses at the gait's posture, before the targets move.
    swing_weight = _smoothstep(phase / ramp)
    converged = True
    if swing_weight > 0.0:
        legs = _leg_tables(floats, ints)
        _leg_pose(legs, ints, stance, qd, mats[1], poses[1])
        _leg_pose(legs, ints, swing, qd, mats[2], poses[2])
        r_stance, r_swing, swing_sole = mats[1, 0], mats[2, 0], poses[2, 0]
        vectors = place[PLACE_VECTORS : PLACE_VECTORS + 30]
        shift, target, up, target_up, step_in = (
            vectors[0:3],
            vectors[3:6],
            vectors[6:9],
            vectors[9:11],
            vectors[11:14],
        )
        m_walk = mats[3, 0]
        times3_into(r_stance, table_view(floats, ints, T_WALK_IN_SOLE)[stance], m_walk)
        step_in[0] = swing_weight * state[S_PLACE_OFFSET]
        step_in[1] = swing_weight * state[S_PLACE_OFFSET + 1]
        step_in[2] = 0.0
        apply3_into(m_walk, step_in, shift)
        for i in range(3):
            up[i] = r_stance[i, 2]
            target[i] = swing_sole[i] + shift[i]
        for i in range(2):
            target_up[i] = (r_swing[0, i] * up[0] + r_swing[1, i] * up[1]) + r_swing[2, i] * up[2]
        # SwingLegIK.solve from the last solution's offset.
        joints = place[PLACE_JOINTS : PLACE_JOINTS + n]
        for j in range(n):
            joints[j] = qd[j]
        ik = ints[I_LEG_IK + 5 * swing : I_LEG_IK + 5 * swing + 5]
        for j in range(5):
            joints[ik[j]] = qd[ik[j]] + state[S_PLACE_SWING + j]
        residual, step, jacobian, a = vectors[14:19], vectors[19:24], system[0], system[1]
        _leg_residual(legs, ints, swing, joints, target, up, target_up, mats[0], poses[0], residual, jacobian)
        tolerance = params[P_LEG_IK_TOLERANCE]
        iterations = 0
        while _max_abs(residual) > tolerance and iterations < params[P_LEG_IK_MAX_ITERATIONS]:
            if not solve_linear(jacobian, residual, a, step):
                break
            for j in range(5):
                joints[ik[j]] = joints[ik[j]] - step[j]
            iterations += 1
            _leg_residual(
                legs, ints, swing, joints, target, up, target_up, mats[0], poses[0], residual, jacobian
            )
        error = _max_abs(residual)
        ranges = table_view(floats, ints, T_LEG_RANGE)[swing]
        inside = True
        for j in range(5):
            value = joints[ik[j]]
            if not (value >= ranges[j, 0] and value <= ranges[j, 1]):
                inside = False
        converged = error <= tolerance and inside
        for j in range(5):
            value = _clip(joints[ik[j]], ranges[j, 0], ranges[j, 1])
            state[S_PLACE_SWING + j] = value - qd[ik[j]]
            joints[ik[j]] = value
    else:
        for j in range(5):
            state[S_PLACE_SWING + j] = 0.0
    # The targets: the stance leg's fading landing offset, the swing leg's IK solution.
    stance_ik = ints[I_LEG_IK + 5 * stance : I_LEG_IK + 5 * stance + 5]
    for j in range(5):
        qd[stance_ik[j]] = qd[stance_ik[j]] + weight * state[S_PLACE_STANCE + j]
    if swing_weight > 0.0:
        joints = place[PLACE_JOINTS : PLACE_JOINTS + n]
        swing_ik = ints[I_LEG_IK + 5 * swing : I_LEG_IK + 5 * swing + 5]
        for j in range(5):
            qd[swing_ik[j]] = joints[swing_ik[j]]
    return converged


@njit(inline=True)
def table_view(floats, ints, table):
    """Table number ``table`` of the packed arrays as a (d0, d1, d2) C-contiguous view."""
    k = 4 * table
    return c_view(floats, ints[k], (ints[k + 1], ints[k + 2], ints[k + 3]))


@njit
def controller_tick(buffer, arena, packed, check, has_last, dt, last, lock_work, place_work):
    """One tick; returns :data:`TICK_OK`, or :data:`TICK_NEEDS_SLOW_PATH` (nothing changed)
    when ``check`` is true and the reading fails the fault check's fast path (``has_last``:
    ``last`` holds the last valid reading; ``dt`` [s]: the control period).

    buffer: the reading (:class:`~exostab.control.sensors.SensorLayout`). ``arena`` holds every
    other float array and ``packed`` every int (:data:`N_PACKED_INTS`; one argument each
    instead of ten, ≈ 0.13 µs each at a call from Python), viewed here as: offsets, where the
    reading's fields start (``OFF_*``); floats, ints: the packed tables (``T_*``, ``I_*``; side
    and stance index 0 left, 1 right); state (:data:`N_STATE`,) in/out; work
    (:data:`WORK_POWERS` + d + 1,) and matrices (4, 3, 3): scratch; torques (n,), requested
    (n,: before the final guard and clip) and status (:data:`N_STATUS`,): out. last:
    receives a copy of ``buffer`` when it passes the check (the last valid reading);
    lock_work: the COM estimate's scratch (15 per body + n + :data:`LOCK_SCRATCH` floats), or
    None when neither the phase lock nor the placement is on (the estimate's code is then pruned
    as the placement's is);
    place_work: the foot placement's (:data:`PLACE_SCRATCH` floats), or None when it is off:
    numba then compiles this function without the placement's code (≈ 7 s less of the first
    call for a controller without it; the placement's specialisation compiles on its first use).
    Where the reference multiplies matrices per tick it uses :mod:`exostab.control.fixed_order`
    (no BLAS), and this does the same sums in plain loops in that order; elsewhere the scalar
    operations are the reference's, in its order.
    """
    segment = packed[I_SEGMENTS : I_SEGMENTS + N_SEGMENTS + 1]
    offsets = packed[I_OFFSETS : I_OFFSETS + N_OFFSETS]
    ints = packed[:N_INTS]
    floats = arena[segment[0] : segment[1]]
    state = arena[segment[1] : segment[2]]
    work = arena[segment[2] : segment[3]]
    matrices = c_view(arena, segment[3], (4, 3, 3))
    torques = arena[segment[4] : segment[5]]
    requested = arena[segment[5] : segment[6]]
    status = arena[segment[6] : segment[7]]
    params = table_view(floats, ints, T_PARAMS)[0, 0]
    kp = table_view(floats, ints, T_KP)[0, 0]
    kd = table_view(floats, ints, T_KD)[0, 0]
    n = kp.size
    if check:
        if not _fast_check(buffer, offsets, n, params, floats, ints, has_last, last, dt, matrices):
            return TICK_NEEDS_SLOW_PATH
        for k in range(buffer.size):  # a loop: see _imu_encoder_cos
            last[k] = buffer[k]
    durations = table_view(floats, ints, T_DURATIONS)[0, 0]
    ankle_index = c_view(ints, I_ANKLE_INDEX, (2, 2))
    hip_index = c_view(ints, I_HIP_INDEX, (2, 2))
    q0, v0 = offsets[OFF_Q], offsets[OFF_V]
    q = buffer[q0 : q0 + n]
    v = buffer[v0 : v0 + n]
    time = buffer[0]
    stance = int(state[S_STANCE])
    duration = durations[stance]  # the step's before a leg swap at this tick (the reference's)
    phase = (time - state[S_STEP_START]) / duration
    swing = 1 - stance
    cells_swing = offsets[OFF_CELLS_LEFT + swing]
    excluded = state[S_EXCLUDED + 4 * swing : S_EXCLUDED + 4 * swing + 4]
    if check or (excluded[0] == 0.0 and excluded[1] == 0.0 and excluded[2] == 0.0 and excluded[3] == 0.0):
        swing_force = buffer[cells_swing + 2]
        for cell in range(1, 4):
            swing_force += buffer[cells_swing + 3 * cell + 2]
    else:
        # The fault monitor's excluded cells do not count (the reference sums the others).
        swing_force = 0.0
        for cell in range(4):
            if excluded[cell] == 0.0:
                swing_force += buffer[cells_swing + 3 * cell + 2]
    placement = params[P_PLACEMENT] > 0.0
    trim = params[P_TRIM] > 0.0
    safe = not check and state[S_IMPACT_OFF] > 0.0  # the fault model's safe state
    if safe or phase < params[P_IMPACT_MIN_PHASE]:
        impact = False
    elif phase >= params[P_IMPACT_MAX_PHASE]:
        impact = True
    else:
        impact = swing_force > params[P_IMPACT_THRESHOLD]
    if impact:
        stance = swing
        swing = 1 - stance
        state[S_STANCE] = stance
        state[S_STEP_START] = time
        state[S_SWITCH_TIME] = time
        state[S_STEPS] += 1
        phase = 0.0
        state[S_IK + 2 * swing] = q[ankle_index[swing, 0]]
        state[S_IK + 2 * swing + 1] = q[ankle_index[swing, 1]]
        # HipRegulator.end_step: the landed leg keeps its level terms and fades them out.
        for axis in range(2):
            state[S_LEVEL_HELD + axis] = state[S_LEVEL_LAST + axis]
            state[S_LEVEL_LAST + axis] = 0.0
        if placement:
            # The leg that landed keeps its placement offset and fades it out.
            for j in range(5):
                state[S_PLACE_STANCE + j] = state[S_PLACE_SWING + j]
                state[S_PLACE_SWING + j] = 0.0
            state[S_LOCK_OUTWARD] = 0.0
        if trim:
            # PostureTrim.end_step.
            count = state[S_TRIM_COUNT]
            if count > 0.0:
                error0, error1 = state[S_TRIM_SUM] / count, state[S_TRIM_SUM + 1] / count
                if state[S_TRIM_HAS_LAST] > 0.0:
                    mean0 = 0.5 * (error0 + state[S_TRIM_LAST])
                    mean1 = 0.5 * (error1 + state[S_TRIM_LAST + 1])
                else:
                    mean0, mean1 = error0, error1
                state[S_TRIM_LAST], state[S_TRIM_LAST + 1] = error0, error1
                state[S_TRIM_HAS_LAST] = 1.0
                gain, height, limit = params[P_TRIM_GAIN], params[P_TRIM_HEIGHT], params[P_TRIM_LIMIT]
                state[S_TRIM_PITCH] = min(max(state[S_TRIM_PITCH] + gain * mean0 / height, -limit), limit)
                state[S_TRIM_ROLL] = min(max(state[S_TRIM_ROLL] - gain * mean1 / height, -limit), limit)
            state[S_TRIM_SUM] = 0.0
            state[S_TRIM_SUM + 1] = 0.0
            state[S_TRIM_COUNT] = 0.0
        if params[P_HEADING] > 0.0:
            # HeadingLoop.end_step.
            state[S_HEADING_HELD] = state[S_HEADING_COMMAND]
            mean = state[S_HEADING_SUM] / max(state[S_HEADING_COUNT], 1.0)
            state[S_HEADING_MEAN_PREV] = state[S_HEADING_MEAN_LAST]
            state[S_HEADING_MEAN_LAST] = mean
            state[S_HEADING_MEANS] = min(state[S_HEADING_MEANS] + 1.0, 2.0)
            state[S_HEADING_SUM] = 0.0
            state[S_HEADING_COUNT] = 0.0
            if state[S_HEADING_MEANS] == 2.0:
                stride = 0.5 * (state[S_HEADING_MEAN_LAST] + state[S_HEADING_MEAN_PREV])
                limit = params[P_HEADING_MAX]
                state[S_HEADING_COMMAND] = min(max(-params[P_HEADING_GAIN] * stride, -limit), limit)

    # Setpoint (GaitTrajectory.setpoint) into work[0 : 2n + 8]: q_d, v_d, rpy_d, rpy rate_d,
    # swing up; each polynomial as the reference evaluates it (monomials @ τ powers).
    rpy_d0, rate_d0, up0 = 2 * n, 2 * n + 3, 2 * n + 6
    held = phase >= 1.0
    tau = min(max(phase, 0.0), 1.0)
    scale = 0.0 if held else 1.0 / durations[stance]
    # Swing reach: past τ = 1 the swing leg's joints go on at their τ = 1 velocities, for at
    # most the reach time (GaitTrajectory.reach_time), which the table holds at the swing leg's
    # rows (0 elsewhere).
    reach = held and params[P_SWING_REACH] > 0.0
    # The table is read only when reaching (a table view per tick costs the fast path ≈ 0.1 µs;
    # ``durations`` stands in, same type, never read).
    reach_time = table_view(floats, ints, T_SWING_REACH_TIME)[0, stance] if reach else durations
    powers_all = work[WORK_POWERS:]
    for j in range(powers_all.size):
        powers_all[j] = tau ** float(j)
    out0 = 0
    for table, rows, scaled in (
        (T_JOINTS, n, 0),
        (T_JOINT_RATES, n, 1),
        (T_PELVIS, 3, 0),
        (T_PELVIS_RATES, 3, 1),
        (T_SWING_UP, 2, 0),
    ):
        coefficients = table_view(floats, ints, table)[stance]
        out = work[out0 : out0 + rows]
        apply_rows_into(coefficients, powers_all, out)
        if scaled:
            reaching = reach and table == T_JOINT_RATES
            for r in range(rows):
                if reaching and reach_time[r] > 0.0:
                    out[r] = out[r] * (1.0 / durations[stance])
                else:
                    out[r] = out[r] * scale
        out0 += rows
    if params[P_SWING_FLAT] > 0.0:
        # controller.swing_flat_weight: the gait's swing-foot tilt faded out (the reference's order).
        flat = 1.0 - _smoothstep((phase - params[P_FLAT_START]) / (params[P_FLAT_END] - params[P_FLAT_START]))
        work[up0] = work[up0] * flat
        work[up0 + 1] = work[up0 + 1] * flat
    qd = work[0:n]
    vd = work[n : 2 * n]
    if reach:
        elapsed = (phase - 1.0) * durations[stance]
        for k in range(n):
            if reach_time[k] > 0.0:
                qd[k] = qd[k] + vd[k] * min(elapsed, reach_time[k])
                if not elapsed < reach_time[k]:
                    vd[k] = 0.0
    lock = params[P_PHASE_LOCK] > 0.0
    yaw = 0.0
    placement_converged = True
    # ``lock_work is None``: neither the phase lock nor the placement is on; numba prunes this
    # branch at compile time then (≈ 6 s less of the first call).
    if lock_work is not None:
        if place_work is not None:
            place_mats, place_poses, place_system = _place_views(place_work)
        if placement or lock:
            body = _body_views(lock_work, ints[I_BODY_COUNT], n)
            com_offset = body[5][3]
            # ``place_work is not None``: pruned at compile time when it is None (the placement off).
            if place_work is not None and placement and impact:
                _landing_shift(
                    floats, ints, params, state, stance, qd, body, place_work, place_mats, place_poses
                )
            if placement or not safe:
                # One estimate for both: the reference's phase lock and placement compute the same.
                yaw = _com_over_stance(buffer, offsets, floats, ints, params, stance, q, qd, body)
        if lock:
            if safe:
                # The safe state (PhaseLock.hold): only the clock's time moves.
                state[S_LOCK_HAS_LAST] = 1.0
                state[S_LOCK_LAST_TIME] = time
            else:
                rate, lock_shift = _phase_lock(
                    floats, ints, params, state, stance, phase, duration, time, com_offset, yaw
                )
                state[S_STEP_START] -= lock_shift
                for k in range(n):
                    vd[k] = vd[k] * rate
        if place_work is not None and placement:
            if params[P_COM_KINEMATIC] > 0.0:
                _kinematic_com_velocity(
                    buffer, offsets, floats, ints, params, stance, q, v, qd, vd, yaw, body
                )
            placement_converged = _foot_placement(
                floats,
                ints,
                params,
                state,
                stance,
                phase,
                time,
                qd,
                durations,
                com_offset,
                yaw,
                body[5][6],
                place_work,
                place_mats,
                place_poses,
                place_system,
            )

    # The posture trim (PostureTrim.update) and the pelvis target it leans.
    if trim and time - state[S_SWITCH_TIME] >= params[P_BLEND_TIME]:
        cells = offsets[OFF_CELLS_LEFT + stance]
        n0, n1, n2, n3 = buffer[cells + 2], buffer[cells + 5], buffer[cells + 8], buffer[cells + 11]
        total = ((n0 + n1) + n2) + n3
        if total >= params[P_TRIM_MIN_FORCE]:
            at = table_view(floats, ints, T_TRIM_CELLS)[stance]
            x = ((n0 * at[0, 0] + n1 * at[1, 0]) + n2 * at[2, 0]) + n3 * at[3, 0]
            y = ((n0 * at[0, 1] + n1 * at[1, 1]) + n2 * at[2, 1]) + n3 * at[3, 1]
            trim_tau = table_view(floats, ints, T_TRIM_TAU)[0, 0]
            trim_cop = table_view(floats, ints, T_TRIM_COP)[0]
            x_nominal = interp_increasing(phase, trim_tau, trim_cop[0])
            y_nominal = interp_increasing(phase, trim_tau, trim_cop[1])
            if stance == 0:  # a left stance mirrors y
                y_nominal = -y_nominal
            state[S_TRIM_SUM] += x_nominal - x / total
            state[S_TRIM_SUM + 1] += y_nominal - y / total
            state[S_TRIM_COUNT] += 1.0
    target_roll, target_pitch = work[rpy_d0], work[rpy_d0 + 1]
    if trim:
        target_roll = target_roll + state[S_TRIM_ROLL]
        target_pitch = target_pitch + state[S_TRIM_PITCH]
    base = 2 * n + 8
    rpy, omega = work[base : base + 3], work[base + 3 : base + 6]
    result, residual = work[base + 6 : base + 10], work[base + 10 : base + 16]
    row, force = work[base + 16 : base + 19], work[base + 19 : base + 22]
    cop_axes, cop_out = work[base + 22 : base + 28], work[base + 28 : base + 31]
    values = work[base + 31 : base + 35]  # (new sa, new h, old sa, old h)
    rows2 = c_view(work, base + 35, (2, 2))
    clipped, moments = work[base + 39 : base + 41], work[base + 41 : base + 43]
    axis_s, axis_a = work[base + 43 : base + 46], work[base + 46 : base + 49]
    rot_imu, rot, shank, body = matrices[0], matrices[1], matrices[2], matrices[3]

    # Pelvis state (PelvisImu.state), for the hips and the pelvis loop.
    hip_roll, hip_pitch = params[P_HIP_ROLL] > 0.0, params[P_HIP_PITCH] > 0.0
    level = params[P_SWING_LEVEL] > 0.0
    pelvis_loop = params[P_PELVIS_LOOP] > 0.0
    heading = params[P_HEADING] > 0.0
    if pelvis_loop or hip_roll or hip_pitch or level or heading:
        pelvis = offsets[OFF_PELVIS]
        _quat_to_matrix(buffer, pelvis, rot_imu)
        times3_into(rot_imu, table_view(floats, ints, T_IMU_TO_PELVIS)[0], rot)
        _rpy(rot, rpy, 0)
        apply3_into(rot_imu, buffer[pelvis + 4 : pelvis + 7], omega)

    # Hip regulator (HipRegulator.correction + apply) on the joint targets, with the standing
    # calibration's leg turn (the reference's leg_roll: θ·τ during the first step, then θ).
    shift = params[P_LEG_ROLL_SHIFT]
    if hip_roll or hip_pitch or level or shift != 0.0:
        hip_rate = table_view(floats, ints, T_HIP_RATE)[0]
        hip_range = table_view(floats, ints, T_HIP_RANGE)
        error_roll = error_pitch = 0.0
        if hip_roll or hip_pitch or level:
            error_roll = _remainder_tau(target_roll - rpy[0])
            error_pitch = _remainder_tau(target_pitch - rpy[1])
        weight_stance = min(max(phase, 0.0), 1.0)
        leg_roll = shift * (weight_stance if state[S_STEPS] == 0.0 else 1.0)
        for side in range(2):
            is_stance = side == stance
            sign = -1.0 if is_stance else 1.0
            weight = weight_stance if is_stance else 1.0 - weight_stance
            for axis in range(2):
                on = params[P_HIP_ROLL + axis] > 0.0
                extra = leg_roll if axis == 0 else 0.0
                level_on = level and params[P_LEVEL_ROLL_GAIN + axis] > 0.0
                if on or extra != 0.0 or level_on:
                    error = error_roll if axis == 0 else error_pitch
                    index = hip_index[side, axis]
                    offset = 0.0
                    if on:
                        offset = sign * weight * params[P_HIP_ROLL_GAIN + axis] * error / hip_rate[side, axis]
                    offset = offset + extra / hip_rate[side, axis]
                    if level_on:
                        if is_stance:
                            fade = 1.0 - _smoothstep(weight_stance / params[P_LEVEL_FADE])
                            offset = offset + state[S_LEVEL_HELD + axis] * fade / hip_rate[side, axis]
                        else:
                            ramp = _smoothstep(weight_stance / params[P_LEVEL_RAMP])
                            term = ramp * params[P_LEVEL_ROLL_GAIN + axis] * error
                            state[S_LEVEL_LAST + axis] = term
                            offset = offset + term / hip_rate[side, axis]
                    qd[index] = min(
                        max(qd[index] + offset, hip_range[side, axis, 0]), hip_range[side, axis, 1]
                    )

    # Heading loop (HeadingLoop.update + apply) on the hip yaw targets.
    if heading:
        yaw, desired_yaw = rpy[2], work[rpy_d0 + 2]
        if state[S_HEADING_HAS_REF] == 0.0:
            state[S_HEADING_REF] = yaw - desired_yaw
            state[S_HEADING_HAS_REF] = 1.0
        state[S_HEADING_SUM] += _remainder_tau(yaw - desired_yaw - state[S_HEADING_REF])
        state[S_HEADING_COUNT] += 1.0
        blend = _smoothstep(phase)
        for side in range(2):
            if side == stance:
                offset = state[S_HEADING_HELD] * (1.0 - blend)
            else:
                offset = state[S_HEADING_COMMAND] * blend
            index = ints[I_YAW_INDEX + side]
            qd[index] = min(
                max(qd[index] + offset, params[P_YAW_RANGE + 2 * side]), params[P_YAW_RANGE + 2 * side + 1]
            )

    for k in range(n):
        torques[k] = kp[k] * (qd[k] - q[k]) + kd[k] * (vd[k] - v[k])

    # Torque feedforward (TorqueFeedforward.at, then added as the reference adds it).
    feedforward = params[P_FEEDFORWARD] > 0.0
    u_ff = work[base + WORK_SCRATCH : base + WORK_SCRATCH + n]
    if feedforward:
        ff_tau = table_view(floats, ints, T_FF_TAU)[0, 0]
        ff_table = table_view(floats, ints, T_FEEDFORWARD)[stance]
        last_sample = ff_tau.size - 1
        if phase <= ff_tau[0]:
            for k in range(n):
                u_ff[k] = ff_table[0, k]
        elif phase >= ff_tau[last_sample]:
            for k in range(n):
                u_ff[k] = ff_table[last_sample, k]
        else:
            # np.searchsorted(tau, phase, side="right") - 1, capped below the last sample.
            sample = 0
            while sample + 1 < ff_tau.size and ff_tau[sample + 1] <= phase:
                sample += 1
            sample = min(sample, last_sample - 1)
            ff_weight = (phase - ff_tau[sample]) / (ff_tau[sample + 1] - ff_tau[sample])
            for k in range(n):
                u_ff[k] = (1.0 - ff_weight) * ff_table[sample, k] + ff_weight * ff_table[sample + 1, k]
        for k in range(n):
            torques[k] = torques[k] + u_ff[k]

    converged, iterations, saturated = True, 0, False
    swing_ik = params[P_SWING_IK] > 0.0
    cop_filter = params[P_COP_FILTER] > 0.0
    if swing_ik or pelvis_loop or cop_filter:
        imu_to_shank = table_view(floats, ints, T_IMU_TO_SHANK)
        mount = table_view(floats, ints, T_MOUNT)
        axis_sagittal = table_view(floats, ints, T_AXIS_SAGITTAL)[0]
        axis_henke = table_view(floats, ints, T_AXIS_HENKE)[0]
        skew_sa = table_view(floats, ints, T_SKEW_SAGITTAL)
        skew_sa2 = table_view(floats, ints, T_SKEW_SAGITTAL2)
        ranges = table_view(floats, ints, T_ANKLE_RANGES)
        cop = table_view(floats, ints, T_COP)[0]
        cop_skew_h = table_view(floats, ints, T_COP_SKEW_HENKE)
        cop_skew_h2 = table_view(floats, ints, T_COP_SKEW_HENKE2)
        blend_time = params[P_BLEND_TIME]
        blend = _smoothstep((time - state[S_SWITCH_TIME]) / blend_time) if blend_time > 0 else 1.0
        for side in range(2):
            i_sa, i_h = ankle_index[side, 0], ankle_index[side, 1]
            q_sa, q_h = q[i_sa], q[i_h]
            v_sa, v_h = v[i_sa], v[i_h]
            is_stance = side == stance
            shank_done = False
            n_roles = 1 if blend >= 1.0 else 2
            for role in range(n_roles):
                role_stance = is_stance if role == 0 else not is_stance
                needs_shank = (role_stance and pelvis_loop) or (not role_stance and swing_ik)
                if needs_shank and not shank_done:
                    # AnkleKinematics.rotation_shank_from_imu, once per side and tick.
                    _quat_to_matrix(buffer, offsets[OFF_IMU_LEFT + side], rot_imu)
                    times3_into(rot_imu, imu_to_shank[side], shank)
                    shank_done = True
                if role_stance:
                    if pelvis_loop:
                        # AnkleKinematics.axes_in_world
                        times3_into(shank, mount[side], rot)
                        _axis_rotation(skew_sa[side], skew_sa2[side], q_sa, rot_imu)
                        times3_into(rot, rot_imu, body)
                        apply3_into(rot, axis_sagittal[side], axis_s)
                        apply3_into(body, axis_henke[side], axis_a)
                        # pelvis_loop_correction
                        yaw_c, yaw_s = math.cos(rpy[2]), math.sin(rpy[2])
                        e0 = target_roll - rpy[0]
                        e1 = target_pitch - rpy[1]
                        r0, r1 = work[rate_d0], work[rate_d0 + 1]
                        err0 = yaw_c * e0 - yaw_s * e1
                        err1 = yaw_s * e0 + yaw_c * e1
                        rate0 = (yaw_c * r0 - yaw_s * r1) - omega[0]
                        rate1 = (yaw_s * r0 + yaw_c * r1) - omega[1]
                        ja, jb, jc, jd = -axis_s[0], -axis_a[0], -axis_s[1], -axis_a[1]
                        determinant = ja * jd - jb * jc
                        if not abs(determinant) > PELVIS_SINGULAR:
                            # solve2's guard: no correction through a singular ankle map.
                            determinant, err0, err1, rate0, rate1 = 1.0, 0.0, 0.0, 0.0, 0.0
                        c0 = (jd * err0 - jb * err1) / determinant
                        c1 = (ja * err1 - jc * err0) / determinant
                        cr0 = (jd * rate0 - jb * rate1) / determinant
                        cr1 = (ja * rate1 - jc * rate0) / determinant
                        t_sa = params[P_PELVIS_KP] * kp[i_sa] * c0 + params[P_PELVIS_KD] * kd[i_sa] * cr0
                        t_h = params[P_PELVIS_KP] * kp[i_h] * c1 + params[P_PELVIS_KD] * kd[i_h] * cr1
                    else:
                        t_sa = kp[i_sa] * (qd[i_sa] - q_sa) + kd[i_sa] * (vd[i_sa] - v_sa)
                        t_h = kp[i_h] * (qd[i_h] - q_h) + kd[i_h] * (vd[i_h] - v_h)
                    if feedforward:
                        t_sa = t_sa + u_ff[i_sa]
                        t_h = t_h + u_ff[i_h]
                    saturated_here = False
                    if cop_filter:
                        cells = offsets[OFF_CELLS_LEFT + side]
                        for axis in range(3):
                            acc = buffer[cells + axis]
                            for cell in range(1, 4):
                                acc += buffer[cells + 3 * cell + axis]
                            force[axis] = acc
                        # The sagittal axis seen from the foot: R_h(q_h)ᵀ @ axis_sagittal.
                        _axis_rotation(cop_skew_h[side], cop_skew_h2[side], q_h, rot_imu)
                        row_times3_into(axis_sagittal[side], rot_imu, cop_axes[0:3])
                        for i in range(3):
                            cop_axes[3 + i] = axis_henke[side, i]
                        _cop_filter(t_sa, t_h, force, cop[side], cop_axes, rows2, clipped, moments, cop_out)
                        t_sa, t_h = cop_out[0], cop_out[1]
                        saturated_here = cop_out[2] > 0.0
                    saturated = saturated or (saturated_here and is_stance)
                else:
                    if not swing_ik:
                        target_sa, target_h, rate_sa, rate_h = qd[i_sa], qd[i_h], vd[i_sa], vd[i_h]
                        converged_here, iterations_here = True, 0
                    else:
                        # AnkleKinematics.flatness_row, then SwingFootIK.solve.
                        row_times3_into(shank[2], mount[side], row)
                        t0 = work[up0] if not is_stance else 0.0
                        t1 = work[up0 + 1] if not is_stance else 0.0
                        _swing_ik(
                            state,
                            side,
                            row,
                            axis_henke[side],
                            ranges[side],
                            t0,
                            t1,
                            params[P_IK_TOLERANCE],
                            int(params[P_IK_MAX_ITERATIONS]),
                            residual,
                            result,
                        )
                        target_sa, target_h, rate_sa, rate_h = result[0], result[1], 0.0, 0.0
                        converged_here, iterations_here = result[2] > 0.0, int(result[3])
                    t_sa = kp[i_sa] * (target_sa - q_sa) + kd[i_sa] * (rate_sa - v_sa)
                    t_h = kp[i_h] * (target_h - q_h) + kd[i_h] * (rate_h - v_h)
                    if feedforward:
                        t_sa = t_sa + u_ff[i_sa]
                        t_h = t_h + u_ff[i_h]
                    if not is_stance:
                        converged, iterations = converged_here, iterations_here
                values[2 * role] = t_sa
                values[2 * role + 1] = t_h
            if n_roles == 1:
                torques[i_sa], torques[i_h] = values[0], values[1]
            else:
                torques[i_sa] = blend * values[0] + (1.0 - blend) * values[2]
                torques[i_h] = blend * values[1] + (1.0 - blend) * values[3]

    torque_limit = table_view(floats, ints, T_TORQUE_LIMIT)[0, 0]
    for k in range(n):
        requested[k] = torques[k]
        value = torques[k] if math.isfinite(torques[k]) else 0.0
        torques[k] = min(max(value, -torque_limit[k]), torque_limit[k])
    status[ST_PHASE] = phase
    status[ST_IMPACT] = 1.0 if impact else 0.0
    status[ST_CONVERGED] = 1.0 if converged and placement_converged else 0.0
    status[ST_ITERATIONS] = iterations
    status[ST_SATURATED] = 1.0 if saturated else 0.0
    status[ST_RPY] = work[rpy_d0]
    status[ST_RPY + 1] = work[rpy_d0 + 1]
    status[ST_RPY + 2] = work[rpy_d0 + 2]
    return TICK_OK
