"""Headless video of a simulation (MuJoCo offscreen rendering, ``MUJOCO_GL=egl`` or osmesa)."""

from __future__ import annotations

import contextlib
from pathlib import Path

import mujoco
import numpy as np

from exostab.atomic_io import AtomicPath
from exostab.errors import ExostabError


def tracking_camera() -> mujoco.MjvCamera:
    """The camera of every exostab video: tracking the pelvis (body 1) from 3 m, from the front
    left (azimuth 135°), 15° above."""
    camera = mujoco.MjvCamera()
    camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
    camera.trackbodyid = 1
    camera.distance = 3.0
    camera.azimuth = 135.0
    camera.elevation = -15.0
    return camera


class VideoRecorder:
    """Renders frames at ``fps`` of simulated time with a camera tracking the pelvis and writes
    an MP4 (imageio-ffmpeg) when closed. width, height in pixels."""

    def __init__(self, path: str | Path, fps: int = 30, width: int = 960, height: int = 544) -> None:
        try:
            import imageio.v2 as imageio
        except ImportError as error:  # pragma: no cover - depends on the install
            raise ExostabError(
                "video needs imageio and imageio-ffmpeg: pip install 'exostab[video]'"
            ) from error
        self.path = Path(path)
        self._target: AtomicPath | None = None
        self.fps = fps
        self.width, self.height = width, height
        self._imageio = imageio
        self._writer = None
        self._renderer: mujoco.Renderer | None = None
        self._camera = tracking_camera()
        self._next_time = 0.0
        self.frames = 0

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Frame callback: renders when the next frame time is reached."""
        if data.time < self._next_time:
            return
        self._next_time += 1.0 / self.fps
        if self._renderer is None:
            self._renderer = mujoco.Renderer(model, self.height, self.width)
            self._target = AtomicPath(self.path)
            self._writer = self._imageio.get_writer(
                self._target.temporary, fps=self.fps, codec="libx264", quality=7, macro_block_size=8
            )
        self._renderer.update_scene(data, self._camera)
        frame = self._renderer.render()
        self._writer.append_data(np.asarray(frame))
        self.frames += 1

    def close(self) -> Path | None:
        """Finish the file (atomically renamed into place); returns its path, or None if no
        frame was rendered."""
        if self._writer is None or self._target is None:
            return None
        try:
            self._writer.close()
        except BaseException:
            self.discard()
            raise
        self._renderer.close()
        return self._target.commit()

    def discard(self) -> None:
        """Stop without writing the video (after a failed simulation): the partial file is
        removed, nothing appears at :attr:`path`."""
        if self._writer is not None:
            with contextlib.suppress(Exception):  # the encoder of a file being thrown away
                self._writer.close()
            self._writer = None
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._target is not None:
            self._target.discard()
