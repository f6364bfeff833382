"""Field of view: the camera's cone of half-angle b(t), the sight line and the target, by h."""

import numpy as np

from controller_pkg.visualization.marker import (
    NEUTRAL,
    Marker,
    MarkerKind,
    h_colors,
    world_marker,
)

#: Rays drawn on the cone; line width [m]; target sphere diameter [m].
RAYS = 16
LINE_WIDTH = 0.004
TARGET_DIAMETER = 0.04


def _perpendicular(a: np.ndarray) -> np.ndarray:
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e = np.cross(a, helper)
    return e / np.linalg.norm(e)


def cone_points(apex: np.ndarray, axis: np.ndarray, half_angle: float, length: float,
                rays: int = RAYS) -> np.ndarray:
    """Line-list points of a cone: ``rays`` generatrices and the rim, shape (4 rays, 3)."""
    e1 = _perpendicular(axis)
    e2 = np.cross(axis, e1)
    phi = np.linspace(0.0, 2 * np.pi, rays, endpoint=False)
    radius = length * np.tan(min(half_angle, np.deg2rad(85.0)))  # a wide cone stays drawable
    rim = apex + length * axis + radius * (np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2))
    rays_pts = np.stack([np.broadcast_to(apex, rim.shape), rim], axis=1).reshape(-1, 3)
    rim_pts = np.stack([rim, np.roll(rim, -1, axis=0)], axis=1).reshape(-1, 3)
    return np.vstack([rays_pts, rim_pts])


def field_of_view_markers(geometry, state, kin, robot) -> list[Marker]:
    """The viewing cone up to the target's depth, the camera-target line and the target.

    Args:
        geometry: a ``FieldOfView`` (frame, axis, target).
        state: its ``ConstraintState`` (bound: the half-angle this cycle; h, h_d).
        kin: the kinematics state (the camera frame's placement).
        robot: the robot model (unused).
    """
    del robot
    M = kin.data.oMf[geometry.frame_id]
    apex = np.array(M.translation)
    axis = M.rotation @ geometry.axis
    target = np.asarray(geometry.target, dtype=float)
    length = max(float(np.linalg.norm(target - apex)), 0.05)
    color = tuple(h_colors(state.h, state.h_d)[0])
    return [
        world_marker(state.name, 0, MarkerKind.LINE_LIST, (LINE_WIDTH, 0, 0), color,
                     cone_points(apex, axis, float(state.bound[0]), length)),
        world_marker(state.name, 1, MarkerKind.LINE_LIST, (LINE_WIDTH, 0, 0), NEUTRAL,
                     np.array([apex, target])),
        world_marker(state.name, 2, MarkerKind.SPHERE_LIST, (TARGET_DIAMETER,) * 3, color,
                     target[None, :]),
    ]
