"""MuJoCo's offscreen renderer, headless: an OpenGL context from EGL or OSMesa, no window.

The backend is the one ``MUJOCO_GL`` names (``egl`` or ``osmesa``), else EGL, then OSMesa (a
software rasteriser, slower). The context is made here rather than through ``mujoco.Renderer``,
whose backend is fixed when ``mujoco`` is first imported (``glfw`` by default, which needs a
display). Extra geoms (overlays) are appended to the scene after ``mjv_updateScene``.
"""

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controller_pkg.analysis.errors import AnalysisError

#: OpenGL backends tried in order when MUJOCO_GL does not name one.
BACKENDS = ("egl", "osmesa")


class RenderError(AnalysisError):
    """No OpenGL backend could render offscreen, or the renderer is misused."""

    def __init__(self, message: str):
        super().__init__("offscreen renderer", message)


@dataclass(frozen=True)
class Camera:
    """A free camera looking at a point.

    Attributes:
        lookat: point looked at in the world in [m], shape (3,).
        distance: from the point in [m].
        azimuth: in [deg] (180: looking along -x, at the front of a robot facing +x).
        elevation: in [deg] (negative: from above).
    """

    lookat: tuple[float, float, float]
    distance: float = 3.0
    azimuth: float = 155.0
    elevation: float = -10.0


def _gl_context(width: int, height: int):
    """An OpenGL context of the first backend that works, made current."""
    wanted = os.environ.get("MUJOCO_GL", "").strip().lower()
    backends = (wanted,) if wanted in BACKENDS else BACKENDS
    failures = []
    for name in backends:
        try:
            if name == "egl":
                from mujoco.egl import GLContext
            else:
                from mujoco.osmesa import GLContext
            context = GLContext(width, height)
            context.make_current()
            return name, context
        except Exception as exc:  # a missing library raises ImportError, OSError, GLError...
            failures.append(f"{name}: {type(exc).__name__}: {exc}")
    hint = ("" if wanted in BACKENDS or not wanted else
            f" (MUJOCO_GL={wanted!r} is not a headless backend: use egl or osmesa)")
    raise RenderError("no headless OpenGL backend works" + hint + "; tried " +
                      "; ".join(failures) + ". Install libegl1 (EGL, with Mesa's llvmpipe "
                      "when there is no GPU) or libosmesa6, or set MUJOCO_GL")


class OffscreenRenderer:
    """Render a MuJoCo model's state into RGB images of a fixed size.

    Args:
        model: the ``mujoco.MjModel`` (its offscreen buffer is enlarged when needed).
        width: image width in [px]. height: image height in [px].
        max_geom: room in the scene for the model's geoms plus the overlays.
    """

    def __init__(self, model, width: int, height: int, max_geom: int = 2000):
        import mujoco

        if width < 16 or height < 16:
            raise RenderError(f"image size {width}x{height} is too small (16x16 at least)")
        self.model, self.width, self.height = model, int(width), int(height)
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, self.width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, self.height)
        self.backend, self._gl = _gl_context(self.width, self.height)
        self._context = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100.value)
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN.value, self._context)
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        # shadows and reflections cost 2x the frame on a software rasteriser (llvmpipe)
        self._scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self._rect = mujoco.MjrRect(0, 0, self.width, self.height)
        self._pixels = np.empty((self.height, self.width, 3), dtype=np.uint8)

    def render(self, data, camera: Camera, overlay: Callable | None = None) -> np.ndarray:
        """One image of ``data`` (kinematics already computed).

        Args:
            data: ``mujoco.MjData`` after ``mj_kinematics`` (or ``mj_forward``).
            camera: where to look from.
            overlay: ``overlay(scene)`` appends geoms to the ``mujoco.MjvScene``.

        Returns:
            the image, shape (height, width, 3), uint8, top row first (a new array).
        """
        import mujoco

        if self._gl is None:
            raise RenderError("render() after close()")
        self._gl.make_current()
        cam = self._camera
        cam.lookat[:] = camera.lookat
        cam.distance, cam.azimuth, cam.elevation = (camera.distance, camera.azimuth,
                                                    camera.elevation)
        mujoco.mjv_updateScene(self.model, data, self._option, None, cam,
                               mujoco.mjtCatBit.mjCAT_ALL.value, self._scene)
        if overlay is not None:
            overlay(self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._context)
        mujoco.mjr_readPixels(self._pixels, None, self._rect, self._context)
        return np.flipud(self._pixels).copy()

    def close(self) -> None:
        """Free the OpenGL resources (the renderer cannot render afterwards)."""
        if self._gl is not None:
            self._context.free()
            self._gl.free()
            self._gl = None


def add_segment(scene, p1, p2, rgba, width: float) -> None:
    """Append a capsule from ``p1`` to ``p2`` (world, [m]) of diameter ``width`` [m]."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    geom = scene.geoms[scene.ngeom]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                        np.eye(3).ravel(), np.asarray(rgba, dtype=np.float32))
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, width / 2,
                         np.asarray(p1, dtype=float), np.asarray(p2, dtype=float))
    scene.ngeom += 1


def add_sphere(scene, p, rgba, radius: float) -> None:
    """Append a sphere at ``p`` (world, [m]) of ``radius`` [m]."""
    import mujoco

    if scene.ngeom >= scene.maxgeom:
        return
    mujoco.mjv_initGeom(scene.geoms[scene.ngeom], mujoco.mjtGeom.mjGEOM_SPHERE,
                        np.array([radius, 0, 0]), np.asarray(p, dtype=float), np.eye(3).ravel(),
                        np.asarray(rgba, dtype=np.float32))
    scene.ngeom += 1
