"""A recorded run as a MuJoCo scene: the robot at its true state, the constraints drawn on it.

The model is sim_bridge's, built from the run's robot (the same description the simulator
stepped), with a sky, a checkered floor and a light added; the pose at time t is the last
ground-truth sample at or before t. Overlays:

- each distance row's witness segment (true witness points), coloured by the row's h as the
  controller reported it in ``/controller/constraints`` (the bag's constraint states; the true
  h when the controller did not report the row): green while h >= h_d and inactive, orange
  while active or inside the margin, red once h < 0 (the bound is violated);
- a text block: time since control state 0, then per constraint row the true h, the
  controller's h and the bound b(t), in mm for lengths and degrees for angles.
"""

from dataclasses import dataclass

import numpy as np

from controller_pkg.analysis.constraint_replay import ConstraintTrace
from controller_pkg.analysis.controller_log import ControllerRowLog, message_row_name
from controller_pkg.analysis.offscreen_renderer import Camera, add_segment, add_sphere
from controller_pkg.analysis.run_analysis import RunAnalysis
from controller_pkg.analysis.text_overlay import draw_text

GREEN, ORANGE, RED = (0.1, 0.8, 0.2, 1.0), (1.0, 0.55, 0.0, 1.0), (0.9, 0.05, 0.05, 1.0)
#: Display scale and unit per unit of h.
DISPLAY_UNITS = {"m": (1e3, "mm"), "m/s": (1e3, "mm/s"), "rad": (np.degrees(1.0), "deg"),
                 "rad/s": (np.degrees(1.0), "deg/s")}
#: Text rows at most (the rest are left out, counted).
MAX_TEXT_ROWS = 8


def default_camera(q: np.ndarray) -> Camera:
    """Looking at the mean base position of the configurations ``q`` (N, nq), from the front."""
    base = np.mean(q[:, :3], axis=0)
    return Camera(lookat=(float(base[0]), float(base[1]), float(base[2])))


def render_model(robot):
    """sim_bridge's MuJoCo model of ``robot``, with sky, floor texture and light for video.

    Returns:
        (MujocoRobot of the bare model for its index maps, the styled ``mujoco.MjModel``).
    """
    import mujoco

    from sim_bridge.mujoco_model import ModelOptions, build_mujoco_model

    n = robot.n_joints
    bare = build_mujoco_model(robot, ModelOptions(
        timestep=0.001, kp=np.ones(n), kv=np.zeros(n), armature=np.zeros(n), foot_joints=()))
    spec = bare.spec
    spec.add_texture(name="video_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, rgb1=[0.55, 0.7, 0.9],
                     rgb2=[0.1, 0.15, 0.25], width=256, height=256)
    spec.add_texture(name="video_floor", type=mujoco.mjtTexture.mjTEXTURE_2D,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, rgb1=[0.82, 0.82, 0.8],
                     rgb2=[0.62, 0.64, 0.66], width=512, height=512)
    material = spec.add_material(name="video_floor")
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "video_floor"
    material.texrepeat = [4, 4]
    material.texuniform = True
    floor = spec.geom("floor")
    floor.material, floor.rgba = "video_floor", [1.0, 1.0, 1.0, 1.0]
    spec.worldbody.add_light(pos=[1.5, -1.0, 3.0], dir=[-0.4, 0.3, -1.0],
                             diffuse=[0.6, 0.6, 0.6])
    model = spec.compile()
    model.vis.headlight.ambient = [0.35] * 3
    model.vis.headlight.diffuse = [0.5] * 3
    model.vis.quality.offsamples = 2  # 4 (MuJoCo's default) costs 1.5x the frame in software
    return bare, model


def _at(t: np.ndarray, time: float) -> int:
    """Index of the last sample at or before ``time`` (the first one before the start)."""
    return max(int(np.searchsorted(t, time + 1e-9, side="right")) - 1, 0)


def _colour(h: float, active: bool, h_d: float | None):
    if h < 0.0:
        return RED
    if active or (h_d is not None and h < h_d):
        return ORANGE
    return GREEN


@dataclass(frozen=True)
class _Row:
    """One constraint row as drawn: its trace, column and the controller's log of it."""

    trace: ConstraintTrace
    column: int
    log: ControllerRowLog | None

    def controller_state(self, time: float) -> tuple[float, bool] | None:
        """(h, active) the controller reported last at or before ``time``, or None."""
        if self.log is None or self.log.t.size == 0 or self.log.t[0] > time + 1e-9:
            return None
        k = _at(self.log.t, time)
        return float(self.log.h[k]), bool(self.log.active[k])


class VideoScene:
    """One run's robot and constraint overlays, posed at any time of the run.

    Args:
        analysis: the analysed run (ground truth, traces, controller rows).
        label: the title drawn in the top right corner (the formulation, the run).
    """

    def __init__(self, analysis: RunAnalysis, label: str):
        import mujoco

        self.analysis, self.label = analysis, label
        run = analysis.run
        self.truth = run.truth
        self.t_start = float(self.truth.t[0])
        self.duration = float(self.truth.t[-1] - self.truth.t[0])
        self.bare, self.model = render_model(run.robot)
        self.data = mujoco.MjData(self.model)
        self.rows = [
            _Row(tr, j, run.controller_rows.get(message_row_name(tr.name, row, tr.n_rows)))
            for tr in analysis.traces for j, row in enumerate(tr.row_names)]

    def pose(self, time: float) -> int:
        """Set the model to the last true state at or before ``time`` [s]; returns its index."""
        import mujoco

        i = _at(self.truth.t, time)
        q = self.truth.q[i]
        adr = self.bare.root_qpos_adr
        self.data.qpos[adr:adr + 3] = q[:3]
        self.data.qpos[adr + 3:adr + 7] = q[6], q[3], q[4], q[5]  # xyzw -> wxyz
        self.data.qpos[self.bare.qpos_adr] = q[7:]
        mujoco.mj_kinematics(self.model, self.data)
        return i

    def overlay(self, scene, i: int, time: float) -> None:
        """Append the witness segments of sample ``i`` to ``scene``."""
        for row in self.rows:
            tr = row.trace
            if tr.witness is None:
                continue
            state = row.controller_state(time)
            h, active = state if state is not None else (float(tr.h[i, row.column]), False)
            p1, p2 = tr.witness[i, row.column]
            rgba = _colour(h, active, tr.h_d)
            add_segment(scene, p1, p2, rgba, 0.012)
            for p in (p1, p2):
                add_sphere(scene, p, rgba, 0.016)

    def text(self, i: int, time: float) -> list[tuple[str, str]]:
        """(label, value) lines: the time since control state 0, then each row's h and bound."""
        lines = [("t", f"{time - self.analysis.run.t0:.2f} s")]
        for row in self.rows[:MAX_TEXT_ROWS]:
            tr = row.trace
            scale, unit = DISPLAY_UNITS.get(tr.unit, (1.0, tr.unit))
            name = tr.name
            if tr.n_rows > 1:
                name += " " + tr.row_names[row.column].split("/")[-1]
            state = row.controller_state(time)
            estimate = f" (ctl {state[0] * scale:.1f})" if state is not None else ""
            lines.append((name, f"h {tr.h[i, row.column] * scale:.1f}{estimate}  "
                          f"b {tr.bound[i, row.column] * scale:.1f} {unit}"))
        if len(self.rows) > MAX_TEXT_ROWS:
            lines.append((f"+{len(self.rows) - MAX_TEXT_ROWS} rows", ""))
        return lines

    def render(self, renderer, camera, time: float) -> np.ndarray:
        """The image of the run at ``time`` [s] (sim time): robot, segments and text."""
        i = self.pose(time)
        image = renderer.render(self.data, camera, lambda scene: self.overlay(scene, i, time))
        return draw_text(image, self.text(i, time), self.label,
                         size=max(8, round(renderer.height / 36)))
