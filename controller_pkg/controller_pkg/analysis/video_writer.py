"""Frames to a video file: MP4 (H.264, imageio-ffmpeg's ffmpeg) or an animated GIF (Pillow).

The GIF is written where no MP4 encoder is installed.

A GIF stores frame durations in hundredths of a second, so its frame rate is rounded to
100 / n frames per second (30 becomes 33.3); :attr:`VideoWriter.fps` is the rate written, and
the caller takes its frame times from it, so the file's duration stays the run's.
"""

from pathlib import Path

import numpy as np

from controller_pkg.analysis.offscreen_renderer import RenderError

FORMATS = ("auto", "mp4", "gif")


def mp4_encoder_available() -> bool:
    """Whether imageio-ffmpeg (with its ffmpeg binary) is installed."""
    try:
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError):
        return False
    return True


class VideoWriter:
    """Write RGB frames of one size to ``stem.mp4`` or ``stem.gif``.

    Args:
        stem: output path without suffix.
        fps: wanted frame rate in [1/s].
        width: frame width in [px] (even for MP4). height: frame height in [px] (even for MP4).
        video_format: "mp4", "gif" or "auto" (MP4 when the encoder is installed, else GIF).

    Raises:
        RenderError: MP4 asked but no encoder, an odd size for MP4, or a bad frame rate.
    """

    def __init__(self, stem: Path, fps: float, width: int, height: int,
                 video_format: str = "auto"):
        if video_format not in FORMATS:
            raise RenderError(f"video format '{video_format}' not in {', '.join(FORMATS)}")
        if not 1.0 <= fps <= 120.0:
            raise RenderError(f"frame rate {fps} outside [1, 120] frames/s")
        has_mp4 = mp4_encoder_available()
        if video_format == "mp4" and not has_mp4:
            raise RenderError("MP4 needs imageio-ffmpeg (pip install imageio-ffmpeg); "
                              "use the GIF format instead")
        self.format = "mp4" if video_format == "mp4" or (video_format == "auto" and has_mp4) \
            else "gif"
        self.size = (int(width), int(height))
        self.path = Path(stem).with_suffix("." + self.format)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.frames_written = 0
        if self.format == "mp4":
            if width % 2 or height % 2:
                raise RenderError(f"MP4 (H.264, yuv420p) needs an even size, got {width}x{height}")
            import imageio_ffmpeg

            self.fps = float(fps)
            self._mp4 = imageio_ffmpeg.write_frames(
                str(self.path), self.size, fps=self.fps, codec="libx264", quality=7,
                macro_block_size=1, ffmpeg_log_level="error")
            self._mp4.send(None)
        else:
            self._centiseconds = max(2, round(100.0 / fps))  # browsers clamp 1 cs to 10
            self.fps = 100.0 / self._centiseconds
            self._gif: list = []

    def append(self, frame: np.ndarray) -> None:
        """Add one frame, shape (height, width, 3), uint8."""
        if frame.shape != (self.size[1], self.size[0], 3) or frame.dtype != np.uint8:
            raise RenderError(f"frame of shape {frame.shape} {frame.dtype}, expected "
                              f"({self.size[1]}, {self.size[0]}, 3) uint8")
        if self.format == "mp4":
            self._mp4.send(np.ascontiguousarray(frame))
        else:
            from PIL import Image

            self._gif.append(Image.fromarray(frame).quantize(colors=255))
        self.frames_written += 1

    def close(self) -> Path:
        """Finish the file; returns its path."""
        if self.format == "mp4":
            self._mp4.close()
        elif self._gif:
            self._gif[0].save(self.path, save_all=True, append_images=self._gif[1:],
                              duration=self._centiseconds * 10, loop=0, optimize=False)
            self._gif = []
        return self.path
