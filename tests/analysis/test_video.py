"""``analyze --video`` on a real bag of a short closed loop: the file read back has the run's
duration and frame rate, and its frames show the robot (not a blank or empty image)."""

import dataclasses
import os
import subprocess
import sys

import numpy as np
import pytest
from bag_factory import make_run
from PIL import Image

from controller_pkg.analysis import analyze_run
from controller_pkg.analysis.analyze import main
from controller_pkg.analysis.offscreen_renderer import OffscreenRenderer
from controller_pkg.analysis.video_scene import VideoScene, default_camera

FPS, W, H = 10, 160, 120


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("video") / "run")


@pytest.fixture(scope="module")
def analysis(run_dir):
    return analyze_run(run_dir)


def read_video(path) -> tuple[float, list[np.ndarray]]:
    """(frame rate [1/s], frames) of an MP4 (imageio-ffmpeg) or a GIF (Pillow)."""
    if path.suffix == ".gif":
        with Image.open(path) as gif:
            frames, durations = [], []
            for k in range(gif.n_frames):
                gif.seek(k)
                durations.append(gif.info["duration"])
                frames.append(np.asarray(gif.convert("RGB")))
        assert len(set(durations)) == 1, durations
        return 1000.0 / durations[0], frames
    import imageio_ffmpeg

    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    w, h = meta["size"]
    frames = [np.frombuffer(f, dtype=np.uint8).reshape(h, w, 3) for f in reader]
    assert meta["duration"] == pytest.approx(len(frames) / meta["fps"], abs=1.0 / meta["fps"])
    return float(meta["fps"]), frames


def without_robot(analysis):
    """The same run with the robot 100 m away: what the camera sees of the scene alone."""
    truth = analysis.run.truth
    q = truth.q.copy()
    q[:, 1] += 100.0
    run = dataclasses.replace(analysis.run, truth=dataclasses.replace(truth, q=q))
    return dataclasses.replace(analysis, run=run)


def assert_frames_show_the_robot(analysis, frames, fps):
    duration = analysis.run.truth.t[-1] - analysis.run.truth.t[0]
    assert len(frames) == round(duration * fps)
    assert len(frames) / fps == pytest.approx(duration, abs=1.0 / fps)
    assert all(f.shape == (H, W, 3) for f in frames)
    for k, frame in enumerate(frames):
        assert frame.std() > 15.0, f"frame {k} is blank (std {frame.std():.1f})"
    # the robot: the pixels that differ from the scene rendered without it, at the same time
    empty = VideoScene(without_robot(analysis), f"run ({analysis.metrics.formulation})")
    camera = default_camera(analysis.run.truth.q)
    renderer = OffscreenRenderer(empty.model, W, H)
    try:
        for k in (0, len(frames) - 1):
            background = empty.render(renderer, camera, empty.t_start + k / fps)
            diff = np.abs(frames[k].astype(int) - background.astype(int)).sum(axis=2)
            robot = np.mean(diff > 60)
            assert 0.01 < robot < 0.6, f"frame {k}: robot on {robot:.1%} of the image"
    finally:
        renderer.close()


def test_mp4_has_duration_frame_rate_and_the_robot(run_dir, analysis, tmp_path, capsys):
    pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "out"
    assert main([str(run_dir), "--out", str(out), "--no-plots", "--video", "--video-fps",
                 str(FPS), "--video-size", f"{W}x{H}"]) == 0
    assert "[video]" in capsys.readouterr().err  # progress on stderr
    fps, frames = read_video(out / "run.mp4")
    assert fps == FPS
    assert_frames_show_the_robot(analysis, frames, fps)


def test_gif_and_side_by_side(run_dir, analysis, tmp_path):
    """Two runs (the run and its bag folder): one GIF each and one side by side, in step."""
    out = tmp_path / "out"
    assert main([str(run_dir), str(run_dir / "bag"), "--out", str(out), "--no-plots",
                 "--video", "--video-fps", str(FPS), "--video-size", f"{W}x{H}",
                 "--video-format", "gif"]) == 0
    fps, frames = read_video(out / "run.gif")
    assert fps == FPS
    assert_frames_show_the_robot(analysis, frames, fps)
    fps2, both = read_video(out / "side_by_side.gif")
    assert fps2 == FPS and len(both) == len(frames)
    assert both[0].shape == (H, 2 * W, 3)
    # the same run twice: both halves alike (up to the palette of the GIF and the titles)
    left, right = both[-1][H // 3:, :W].astype(int), both[-1][H // 3:, W:].astype(int)
    assert np.mean(np.abs(left - right)) < 3.0


def test_bad_video_options_exit_2(run_dir, tmp_path, capsys):
    assert main([str(run_dir), "--out", str(tmp_path), "--no-plots", "--video",
                 "--video-fps", "500"]) == 2
    assert "frame rate 500" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([str(run_dir), "--video", "--video-size", "big"])


def test_a_missing_backend_is_a_clear_error():
    """MUJOCO_GL=osmesa where OSMesa is absent: an error naming it and what to install (where
    it is installed, it renders)."""
    code = (
        "import mujoco, numpy as np\n"
        "from controller_pkg.analysis.offscreen_renderer import OffscreenRenderer, RenderError\n"
        "m = mujoco.MjModel.from_xml_string('<mujoco><worldbody><geom size=\".1\"/>"
        "</worldbody></mujoco>')\n"
        "try:\n"
        "    r = OffscreenRenderer(m, 32, 32)\n"
        "except RenderError as exc:\n"
        "    print('ERROR', exc)\n"
        "else:\n"
        "    print('RENDERED', r.backend)\n")
    env = {**os.environ, "MUJOCO_GL": "osmesa"}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, check=False,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    if done.stdout.startswith("RENDERED"):
        assert "osmesa" in done.stdout
    else:
        assert "ERROR" in done.stdout and "osmesa:" in done.stdout
        assert "libosmesa6" in done.stdout and "egl:" not in done.stdout
