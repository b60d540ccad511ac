"""Replaying a recorded walk (``exostab walk --log LOG.npz``): in MuJoCo's interactive viewer with
pause, scrub and speed keys (:func:`show_replay`), or headless into an MP4 (:func:`replay_video`).

A log holds the true ``qpos`` at every control tick; the replay sets it (``mj_forward``, no
physics) on the model of the walk. The model must be the one that was walked: the reality gap
changes the joints (flexibility adds some) and the floor (terrain tiles), so the profile and
seed are part of the replay (``exostab walk --log`` stores them in the log, as ``meta_*``
entries).

Keys in the viewer (:class:`ReplayClock`): space pause/play; → / ← 0.1 s forward / back
(paused or not); . / , one tick forward / back; ↑ / ↓ speed × 2 / ÷ 2 (1/16 to 16); Home / End
the first / last tick; R play from the start at speed 1.
"""

from __future__ import annotations

import logging
import math
import stat
import time as wallclock
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from exostab.errors import ConfigError, ExostabError
from exostab.model.description import ExoDescription
from exostab.model.mjcf import build_mujoco_model
from exostab.sim.reality_gap import SampledGap

logger = logging.getLogger(__name__)

KEY_SPACE, KEY_RIGHT, KEY_LEFT, KEY_DOWN, KEY_UP = 32, 262, 263, 264, 265
"""GLFW key codes (what ``mujoco.viewer``'s key callback receives)."""
KEY_HOME, KEY_END, KEY_PERIOD, KEY_COMMA, KEY_R = 268, 269, 46, 44, 82

SCRUB_SECONDS = 0.1
"""[s] of recorded time per ← / → press."""
SPEEDS = (1 / 16, 16.0)
"""Slowest and fastest replay speed (× real time)."""

TIME_TOLERANCE = 1e-9
"""[s] a time this close to a tick's counts as that tick's."""

META_KEYS = ("model", "user_mass", "user_height", "profile", "seed", "gait")
"""What ``exostab walk --log`` stores about the walk, as ``meta_<key>`` entries of the log."""

MAX_LOG_BYTES = 2**30
"""Largest walk log read, on disk and unpacked (a 1 kHz log is ≈ 2 MB per simulated second)."""


def _meta_value(key: str, array: np.ndarray) -> str | float | int:
    """A ``meta_<key>`` entry, checked: text for model/profile/gait, a finite number for the
    user's mass [kg] and height [m], an integer in 0..10⁷ for the seed."""
    if array.shape != ():
        raise ConfigError(f"log.meta_{key}: expected a single value, got shape {array.shape}")
    value = array.item()
    if key in ("model", "profile", "gait"):
        if not isinstance(value, str) or len(value) > 4096:
            raise ConfigError(f"log.meta_{key}: expected text, got {type(value).__name__}")
        return value
    if key == "seed":
        if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 10**7:
            raise ConfigError(f"log.meta_seed: expected an integer in 0..10000000, got {value!r}")
        return value
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not math.isfinite(value)
        or value <= 0
    ):
        raise ConfigError(f"log.meta_{key}: expected a positive number, got {value!r}")
    return float(value)


@dataclass
class WalkLog:
    """The part of a walk log a replay needs: time (T,) [s], qpos (T, nq), and the walk's
    settings (``META_KEYS``; empty for a log written before they were stored)."""

    time: np.ndarray
    qpos: np.ndarray
    meta: dict[str, str | float | int] = field(default_factory=dict)

    @classmethod
    def load(cls, path: str | Path) -> WalkLog:
        """Read ``path`` (an ``.npz`` of ``exostab walk --log``). Anything else, a log larger than
        :data:`MAX_LOG_BYTES` (on disk or unpacked), non-finite or decreasing times, non-finite
        qpos or meta entries of the wrong type is a one-line :class:`ConfigError`; object
        arrays are never unpickled."""
        path = Path(path)
        name = str(path)
        try:
            status = path.stat()
        except OSError as error:
            raise ConfigError(f"log: cannot read {name!r} ({error.strerror or error})") from None
        if not stat.S_ISREG(status.st_mode):
            raise ConfigError(f"log: expected a file, got {name!r} (not a regular file)")
        if status.st_size > MAX_LOG_BYTES:
            raise ConfigError(f"log: {name!r} is larger than {MAX_LOG_BYTES // 2**30} GiB")
        try:
            with zipfile.ZipFile(path) as archive:
                unpacked = sum(info.file_size for info in archive.infolist())
            if unpacked > MAX_LOG_BYTES:
                raise ConfigError(f"log: {name!r} unpacks to more than {MAX_LOG_BYTES // 2**30} GiB")
            with np.load(path, allow_pickle=False) as archive:
                if "time" not in archive or "qpos" not in archive:
                    raise ConfigError(f"log: {name!r} is not a walk log (no 'time' and 'qpos' arrays)")
                meta = {key: archive[f"meta_{key}"] for key in META_KEYS if f"meta_{key}" in archive}
                time = np.asarray(archive["time"], dtype=float)
                qpos = np.asarray(archive["qpos"], dtype=float)
        except ConfigError:
            raise
        except (OSError, ValueError, TypeError, EOFError, KeyError, zipfile.BadZipFile) as error:
            reason = str(error).splitlines()[0] if str(error) else type(error).__name__
            raise ConfigError(f"log: {name!r} is not a readable walk log (.npz): {reason}") from None
        if time.ndim != 1 or qpos.ndim != 2 or qpos.shape[0] != time.size or time.size == 0:
            raise ConfigError(f"log: time (T,) and qpos (T, nq) expected, got {time.shape}, {qpos.shape}")
        if not (np.all(np.isfinite(time)) and np.all(np.diff(time) >= 0.0)):
            raise ConfigError("log.time: expected finite, non-decreasing times [s]")
        if not np.all(np.isfinite(qpos)):
            raise ConfigError("log.qpos: expected finite numbers")
        return cls(time, qpos, {key: _meta_value(key, value) for key, value in meta.items()})

    def index_at(self, time: float) -> int:
        """The last tick at or before ``time`` [s] (within 1 ns: ticks are sums of 1 ms steps;
        clamped to the log)."""
        index = np.searchsorted(self.time, time + TIME_TOLERANCE, side="right") - 1
        return int(np.clip(index, 0, self.time.size - 1))


def replay_model(description: ExoDescription, realisation: SampledGap, log: WalkLog) -> mujoco.MjModel:
    """The walk's MuJoCo model (as :func:`~exostab.sim.walker.walk_rig` builds it); refuses a log
    whose qpos does not fit it (another profile or model)."""
    simulated = realisation.description(description)
    model = build_mujoco_model(simulated, options=realisation.simulation_options(collision_links=True))
    if model.nq != log.qpos.shape[1]:
        raise ConfigError(
            f"log: qpos has {log.qpos.shape[1]} entries, the model of profile {realisation.gap.name} "
            f"(seed {realisation.seed}) has {model.nq}: replay with the walk's --model, --profile and --seed"
        )
    return model


class ReplayClock:
    """Playback position over a log: the recorded time [s] shown, ``speed`` (× real time),
    ``paused``; :meth:`key` applies a viewer key, :meth:`advance` moves by wall time."""

    def __init__(self, log: WalkLog, speed: float = 1.0) -> None:
        self.log = log
        self.speed = float(np.clip(speed, *SPEEDS))
        self.paused = False
        self.time = float(log.time[0])

    @property
    def index(self) -> int:
        """The tick shown."""
        return self.log.index_at(self.time)

    @property
    def finished(self) -> bool:
        """At the last tick."""
        return self.time >= self.log.time[-1]

    def advance(self, wall_seconds: float) -> int:
        """Move by ``wall_seconds`` × speed unless paused (stops at the end); returns the index."""
        if not self.paused:
            self.time = min(self.time + wall_seconds * self.speed, float(self.log.time[-1]))
        return self.index

    def _seek(self, time: float) -> None:
        self.time = float(np.clip(time, self.log.time[0], self.log.time[-1]))

    def _step_ticks(self, ticks: int) -> None:
        index = int(np.clip(self.index + ticks, 0, self.log.time.size - 1))
        self.time = float(self.log.time[index])

    def key(self, keycode: int) -> None:
        """Apply one key press (module docstring)."""
        if keycode == KEY_SPACE:
            self.paused = not self.paused
        elif keycode == KEY_RIGHT:
            self._seek(self.time + SCRUB_SECONDS)
        elif keycode == KEY_LEFT:
            self._seek(self.time - SCRUB_SECONDS)
        elif keycode == KEY_PERIOD:
            self._step_ticks(1)
        elif keycode == KEY_COMMA:
            self._step_ticks(-1)
        elif keycode == KEY_UP:
            self.speed = min(self.speed * 2.0, SPEEDS[1])
        elif keycode == KEY_DOWN:
            self.speed = max(self.speed / 2.0, SPEEDS[0])
        elif keycode == KEY_HOME:
            self._seek(self.log.time[0])
        elif keycode == KEY_END:
            self._seek(self.log.time[-1])
        elif keycode == KEY_R:
            self._seek(self.log.time[0])
            self.speed, self.paused = 1.0, False

    def status(self) -> str:
        """One line: time, tick, speed, paused."""
        state = "paused" if self.paused else "playing"
        tick = f"tick {self.index + 1}/{self.log.time.size}"
        return f"t = {self.time:.3f} s  {tick}  speed {self.speed:g}x  {state}"


def _show_tick(model: mujoco.MjModel, data: mujoco.MjData, log: WalkLog, index: int) -> None:
    data.qpos[:] = log.qpos[index]
    data.qvel[:] = 0.0
    data.time = float(log.time[index])
    mujoco.mj_forward(model, data)


def replay_video(
    model: mujoco.MjModel, log: WalkLog, path: str | Path, speed: float = 1.0, fps: int = 30
) -> tuple[Path | None, int]:
    """Render the replay headless into an MP4 at ``fps`` frames per second of video (``speed``:
    recorded seconds per video second); returns the path and the frame count."""
    from exostab.sim.video import VideoRecorder

    if not speed > 0:
        raise ConfigError(f"speed: expected a number > 0, got {speed!r}")
    recorder = VideoRecorder(path, fps=fps)
    data = mujoco.MjData(model)
    start, end = float(log.time[0]), float(log.time[-1])
    frames = max(1, int(np.floor((end - start) / speed * fps)) + 1)
    for frame in range(frames):
        recorded = start + frame * speed / fps
        _show_tick(model, data, log, log.index_at(recorded))
        data.time = (frame + 1e-6) / fps  # the recorder's clock is video time (just past each frame's)
        recorder(model, data)
    return recorder.close(), recorder.frames


def show_replay(model: mujoco.MjModel, log: WalkLog, speed: float = 1.0) -> None:
    """Open ``mujoco.viewer`` on the replay (keys: module docstring) until the window closes.
    Raises :class:`~exostab.errors.ExostabError` when no window can be opened."""
    try:
        import mujoco.viewer
    except Exception as error:  # pragma: no cover - depends on the display
        raise ExostabError(f"replay: the MuJoCo viewer is not available ({error}); use --video") from error
    data = mujoco.MjData(model)
    clock = ReplayClock(log, speed)
    _show_tick(model, data, log, clock.index)
    try:
        viewer = mujoco.viewer.launch_passive(model, data, key_callback=clock.key)
    except Exception as error:  # pragma: no cover - needs a display
        raise ExostabError(
            f"replay: cannot open the viewer ({error}); use --video for a headless replay"
        ) from error
    with viewer:
        viewer.cam.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        viewer.cam.trackbodyid = 1
        viewer.cam.distance = 3.0
        shown = -1
        last = wallclock.perf_counter()
        while viewer.is_running():
            now = wallclock.perf_counter()
            index = clock.advance(now - last)
            last = now
            if index != shown:
                with viewer.lock():
                    _show_tick(model, data, log, index)
                shown = index
            if hasattr(viewer, "set_texts"):
                viewer.set_texts((None, mujoco.mjtGridPos.mjGRID_TOPLEFT, "replay", clock.status()))
            viewer.sync()
            wallclock.sleep(1.0 / 60.0)
