"""Offscreen video of a MuJoCo hopper run (``stack --plant mujoco --video FILE``).

Frames come from MuJoCo's own renderer (``mujoco.Renderer``, offscreen OpenGL: set
``MUJOCO_GL=egl`` on a machine without a display; Debian's ``libegl-mesa0`` renders on the
CPU) through the model's ``track`` camera, which follows the body.  They are taken in sim
time, one every ``1/fps`` s, so a lockstep run gives the same video however fast the machine
is.  The writer is imageio: its ffmpeg plugin (``imageio-ffmpeg``, a pinned ffmpeg binary
in the wheel, no system ffmpeg needed) encodes MP4 (H.264, yuv420p, plays everywhere), and
imageio's Pillow plugin writes an animated GIF from the same frames; both are maintained
and on PyPI, and one API covers both formats.
"""
from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import imageio.v2 as imageio  # noqa: E402
import mujoco  # noqa: E402


class VideoWriter:
    """Render ``fps`` frames per second of sim time of ``width`` x ``height`` to ``path``."""

    def __init__(self, path: str, fps: int = 30, width: int = 640, height: int = 360):
        if not path.lower().endswith((".mp4", ".gif")):
            raise ValueError(f"video file must end in .mp4 or .gif, got {path!r}")
        if width % 16 or height % 8:
            raise ValueError("video width must be a multiple of 16 and height of 8 (H.264)")
        self.path, self.fps, self.size = path, fps, (width, height)
        self.period_ns = round(1e9 / fps)
        self.next_ns, self.frames = 0, 0
        self.renderer, self.model = None, None
        gif = path.lower().endswith(".gif")
        self.writer = (imageio.get_writer(path, mode="I", duration=1000.0 / fps, loop=0) if gif
                       else imageio.get_writer(path, fps=fps, codec="libx264",
                                               pixelformat="yuv420p", macro_block_size=8))

    def prepare(self, hopper):
        """Open the renderer now (the first OpenGL context takes a while: not mid-run)."""
        self.model = hopper.model
        self.renderer = mujoco.Renderer(self.model, height=self.size[1], width=self.size[0])

    def frame(self, hopper, ns: int):
        """Called after every control tick: render if a frame is due at sim time ``ns``."""
        if ns < self.next_ns:
            return
        self.next_ns = ns + self.period_ns
        if hopper.model is not self.model:  # a new terrain rebuilt the model
            if self.renderer is not None:
                self.renderer.close()
            self.prepare(hopper)
        self.renderer.update_scene(hopper.data, camera="track")
        self.writer.append_data(self.renderer.render())
        self.frames += 1

    def close(self) -> str:
        """Finish the file; a one-line summary."""
        self.writer.close()
        if self.renderer is not None:
            self.renderer.close()
        w, h = self.size
        return f"video: {self.frames} frames {w}x{h} at {self.fps} fps -> {self.path}"
