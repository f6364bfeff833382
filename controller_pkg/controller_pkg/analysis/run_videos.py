r"""Videos of analysed runs: one per run and, for several runs, one side by side.

Frame k shows time :math:`t_k = t_{start} + k / f` for :math:`k = 0 \dots n - 1`,
:math:`n = \max(1, \mathrm{round}(T f))` with T the run's ground-truth duration, so the file
lasts the run (to one frame). Side by side, every run is drawn at the same :math:`t_k` from
the same camera (looking at the first run's mean base position), over the longest duration;
a shorter run holds its last state. The runs are rendered once: each image goes to its own
file and into the side-by-side frame. Progress goes to stderr.
"""

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controller_pkg.analysis.offscreen_renderer import Camera, OffscreenRenderer
from controller_pkg.analysis.run_analysis import RunAnalysis
from controller_pkg.analysis.video_scene import VideoScene, default_camera
from controller_pkg.analysis.video_writer import VideoWriter

SIDE_BY_SIDE = "side_by_side"


@dataclass(frozen=True)
class VideoOptions:
    """How to render.

    Attributes:
        fps: frame rate in [1/s].
        width: width of one run's image in [px]. height: its height in [px].
        video_format: "auto", "mp4" or "gif" (:class:`VideoWriter`).
        camera: None: :func:`default_camera` of the first run.
    """

    fps: float = 30.0
    width: int = 640
    height: int = 480
    video_format: str = "auto"
    camera: Camera | None = None


class _Progress:
    """``[video] frame k/n`` on stderr: in place on a terminal, every 10 % otherwise."""

    def __init__(self, total: int, what: str, stream=None):
        self.total, self.what = total, what
        self.stream = stream or sys.stderr
        self.tty = self.stream.isatty()
        self.t0 = time.monotonic()
        self._next = 0.0

    def update(self, done: int) -> None:
        fraction = done / self.total
        if not self.tty and fraction < self._next and done != self.total:
            return
        self._next = fraction + 0.1
        elapsed = time.monotonic() - self.t0
        eta = elapsed / done * (self.total - done) if done else 0.0
        end = "\r" if self.tty and done != self.total else "\n"
        print(f"[video] {self.what}: frame {done}/{self.total} ({100 * fraction:3.0f} %), "
              f"{elapsed:5.1f} s, {eta:5.1f} s left", end=end, file=self.stream, flush=True)


def frame_times(t_start: float, duration: float, fps: float) -> np.ndarray:
    """The frame times [s] of a video of ``duration`` [s] at ``fps`` (module docstring)."""
    n = max(1, round(duration * fps))
    return t_start + np.arange(n) / fps


def write_videos(analyses: Sequence[RunAnalysis], labels: Sequence[str], out: Path,
                 options: VideoOptions = VideoOptions()) -> list[Path]:
    """Render every run to ``out/<label>.mp4`` (or .gif), plus ``out/side_by_side`` for several.

    Args:
        analyses: the analysed runs.
        labels: one file name per run (also drawn in its corner with the formulation).
        out: output folder.
        options: frame rate, size, format, camera.

    Returns:
        the paths written (the runs' in order, then the side-by-side one).

    Raises:
        RenderError: no OpenGL backend, bad size, frame rate or format.
    """
    scenes = [VideoScene(a, f"{lab} ({a.metrics.formulation})")
              for a, lab in zip(analyses, labels, strict=True)]
    camera = options.camera or default_camera(scenes[0].truth.q)
    w, h = options.width, options.height
    writers = [VideoWriter(out / lab, options.fps, w, h, options.video_format) for lab in labels]
    if len(scenes) > 1:
        writers.append(VideoWriter(out / SIDE_BY_SIDE, options.fps, w * len(scenes), h,
                                   options.video_format))
    renderers: dict[int, OffscreenRenderer] = {}
    try:
        fps = writers[0].fps
        times = frame_times(0.0, max(s.duration for s in scenes), fps)
        progress = _Progress(times.size, f"{len(scenes)} run(s) to {out}, "
                                         f"{w}x{h} at {fps:g} frames/s ({writers[0].format})")
        for k, dt in enumerate(times):
            images = []
            for s, scene in enumerate(scenes):
                # one renderer per scene: its context holds that model's meshes
                renderer = renderers.get(s) or renderers.setdefault(
                    s, OffscreenRenderer(scene.model, w, h))
                images.append(scene.render(renderer, camera, scene.t_start + dt))
            for writer, image in zip(writers, images, strict=False):
                writer.append(image)
            if len(scenes) > 1:
                writers[-1].append(np.hstack(images))
            progress.update(k + 1)
    finally:
        for renderer in renderers.values():
            renderer.close()
        paths = [writer.close() for writer in writers]
    return paths
