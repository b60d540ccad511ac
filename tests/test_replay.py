"""``exostab replay``: the playback clock's keys, the log and model checks, the viewer loop (on a
stand-in viewer; the real one only with a display) and the headless MP4."""

from __future__ import annotations

import json
import os
from contextlib import nullcontext

import numpy as np
import pytest

from exostab.cli.main import main
from exostab.errors import ConfigError
from exostab.sim import replay
from exostab.sim.reality_gap import load_reality_gap, sample_gap
from exostab.sim.replay import ReplayClock, WalkLog, replay_model, show_replay

HAS_DISPLAY = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


@pytest.fixture(scope="module")
def walk_log(tmp_path_factory):
    """A one-step ideal walk's log, written by the walk command (with its stored settings)."""
    path = tmp_path_factory.mktemp("replay") / "walk.npz"
    assert main(["walk", "--profile", "ideal", "--steps", "1", "--seed", "4", "--log", str(path)]) == 0
    return path


def _log(ticks: int = 1001) -> WalkLog:
    return WalkLog(np.arange(ticks) * 0.001, np.zeros((ticks, 3)))


def test_clock_keys_pause_scrub_and_speed():
    clock = ReplayClock(_log(), speed=1.0)
    assert clock.advance(0.25) == 250
    clock.key(replay.KEY_SPACE)
    assert clock.paused and clock.advance(0.5) == 250  # paused: wall time does not move it
    clock.key(replay.KEY_RIGHT)
    assert clock.index == 350  # scrubbing works while paused
    clock.key(replay.KEY_LEFT)
    clock.key(replay.KEY_LEFT)
    assert clock.index == 150
    clock.key(replay.KEY_PERIOD)
    assert clock.index == 151
    clock.key(replay.KEY_COMMA)
    clock.key(replay.KEY_COMMA)
    assert clock.index == 149
    clock.key(replay.KEY_SPACE)
    for _ in range(10):
        clock.key(replay.KEY_UP)
    assert clock.speed == replay.SPEEDS[1]
    assert clock.advance(0.01) == 149 + 160
    clock.key(replay.KEY_END)
    assert clock.finished and clock.advance(1.0) == 1000  # stops at the end
    clock.key(replay.KEY_HOME)
    assert clock.index == 0
    for _ in range(10):
        clock.key(replay.KEY_DOWN)
    assert clock.speed == replay.SPEEDS[0]
    clock.key(replay.KEY_R)
    assert clock.speed == 1.0 and not clock.paused and clock.index == 0
    clock.key(replay.KEY_LEFT)
    assert clock.index == 0  # clamped to the log


def test_log_keeps_the_walk_settings_and_the_model_must_fit(walk_log, description):
    log = WalkLog.load(walk_log)
    assert log.meta["profile"] == "ideal" and log.meta["seed"] == 4 and log.meta["model"] == "atalante_loaded"
    model = replay_model(description, sample_gap(load_reality_gap("ideal"), 4), log)
    assert model.nq == log.qpos.shape[1]
    flexible = sample_gap(load_reality_gap("configs/reality_gap/only_flexibility.toml"), 4)
    with pytest.raises(ConfigError, match="--profile"):
        replay_model(description, flexible, log)


def test_a_file_that_is_not_a_walk_log_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    np.savez(path, values=np.zeros(3))
    with pytest.raises(ConfigError, match="not a walk log"):
        WalkLog.load(path)


class _FakeViewer:
    """``mujoco.viewer``'s passive handle without a window: runs ``frames`` loop iterations and
    presses the given keys on the way."""

    def __init__(self, model, data, key_callback, frames, keys):
        self.data, self.key_callback, self.frames, self.keys = data, key_callback, frames, dict(keys)
        self.cam = type("Camera", (), {})()
        self.shown_x: list[float] = []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def is_running(self):
        return len(self.shown_x) < self.frames

    def lock(self):
        return nullcontext()

    def sync(self):
        self.shown_x.append(float(self.data.qpos[0]))
        if len(self.shown_x) in self.keys:
            self.key_callback(self.keys[len(self.shown_x)])


def test_viewer_loop_shows_the_log_and_obeys_keys(walk_log, description, monkeypatch):
    import mujoco.viewer

    log = WalkLog.load(walk_log)
    model = replay_model(description, sample_gap(load_reality_gap("ideal"), 4), log)
    viewers = []

    def launch_passive(model, data, key_callback):
        viewers.append(
            _FakeViewer(model, data, key_callback, frames=40, keys={1: replay.KEY_SPACE, 20: replay.KEY_END})
        )
        return viewers[0]

    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    show_replay(model, log)
    shown = viewers[0].shown_x
    assert shown[:20] == [log.qpos[0, 0]] * 20  # paused at the first frame
    assert shown[20:] == [log.qpos[-1, 0]] * 20  # End: the last tick, shown from then on


@pytest.mark.skipif(not HAS_DISPLAY, reason="no display for mujoco.viewer")
def test_real_viewer_opens_and_closes(walk_log, description, monkeypatch):  # pragma: no cover
    import mujoco.viewer

    log = WalkLog.load(walk_log)
    model = replay_model(description, sample_gap(load_reality_gap("ideal"), 4), log)
    real = mujoco.viewer.launch_passive

    def launch_passive(model, data, key_callback):
        handle = real(model, data, key_callback=key_callback)
        syncs = [0]
        sync = handle.sync

        def counted_sync():
            sync()
            syncs[0] += 1
            if syncs[0] == 30:
                handle.close()

        handle.sync = counted_sync
        return handle

    monkeypatch.setattr(mujoco.viewer, "launch_passive", launch_passive)
    show_replay(model, log, speed=4.0)


@pytest.mark.skipif(HAS_DISPLAY, reason="a display is there")
def test_viewer_without_a_display_says_use_video(walk_log, capsys):
    assert main(["replay", str(walk_log)]) == 2
    assert "--video" in capsys.readouterr().err


def test_headless_replay_writes_the_video(walk_log, tmp_path, capsys):
    pytest.importorskip("imageio")
    out = tmp_path / "replay.mp4"
    assert main(["replay", str(walk_log), "--video", str(out), "--speed", "16", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    log = WalkLog.load(walk_log)
    duration = log.time[-1] - log.time[0]
    assert payload["frames"] == int(np.floor(duration / 16 * 30)) + 1
    assert payload["profile"] == "ideal" and payload["seed"] == 4
    import imageio.v2 as imageio

    with imageio.get_reader(out, format="FFMPEG") as reader:
        frames = [np.asarray(frame) for frame in reader]
    assert len(frames) == payload["frames"]
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1.0  # the robot moved
