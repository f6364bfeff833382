"""Cartesian boxes: the box's edges where the bounds are now, and the frame's point, by h."""

import numpy as np

from controller_pkg.visualization.marker import Marker, MarkerKind, h_colors, world_marker

#: Half-extent drawn along an axis the box does not bound [m]; line width [m]; point [m].
UNBOUNDED_HALF_EXTENT = 0.5
LINE_WIDTH = 0.004
POINT_DIAMETER = 0.03

_CORNERS = np.array([[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)])
#: The 12 edges of a box as pairs of corner indices (corners differing in one bit).
_EDGES = np.array([(i, j) for i in range(8) for j in range(i + 1, 8)
                   if bin(i ^ j).count("1") == 1])


def box_edges(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Line-list points of the 12 edges of an axis-aligned box, shape (24, 3)."""
    corners = lower + _CORNERS * (upper - lower)
    return corners[_EDGES].reshape(-1, 3)


def box_markers(geometry, state, kin, robot) -> list[Marker]:
    """The box (axes it does not bound drawn around the frame) and the frame's origin.

    The box is coloured by its tightest row; the point by the same.

    Args:
        geometry: a ``CartesianBox`` (frame_id; rows ``frame:axis:lower`` per axis, then
            ``frame:axis:upper``).
        state: its ``ConstraintState`` (bound: the corners this cycle; h, h_d).
        kin: the kinematics state (the frame's position).
        robot: the robot model (unused).
    """
    del robot
    p = np.array(kin.data.oMf[geometry.frame_id].translation)
    n = len(state.h) // 2
    axes = ["xyz".index(row.rsplit(":", 2)[1]) for row in state.row_names[:n]]
    lower = p - UNBOUNDED_HALF_EXTENT
    upper = p + UNBOUNDED_HALF_EXTENT
    lower[axes] = state.bound[:n]
    upper[axes] = state.bound[n:]
    worst = int(np.argmin(np.where(np.isfinite(state.h), state.h, -np.inf)))
    color = tuple(h_colors(state.h[worst:worst + 1], state.h_d[worst:worst + 1])[0])
    return [
        world_marker(state.name, 0, MarkerKind.LINE_LIST, (LINE_WIDTH, 0, 0), color,
                     box_edges(lower, upper)),
        world_marker(state.name, 1, MarkerKind.SPHERE_LIST, (POINT_DIAMETER,) * 3, color,
                     p[None, :]),
    ]
