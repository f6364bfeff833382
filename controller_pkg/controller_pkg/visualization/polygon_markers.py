"""CoM polygons (and the balance support polygon): each edge where its bound puts it, by h."""

import numpy as np

from controller_pkg.visualization.marker import Marker, MarkerKind, h_colors, world_marker

#: Edge line width [m]; height of the drawn polygon above the ground [m].
LINE_WIDTH = 0.006
GROUND_Z = 0.002


def edge_vertices(normals: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    r"""Vertices of the polygon :math:`\{x : n_k^T x \geq b_k\}`, shape (k, 2).

    Vertex k starts edge k: the intersection of the lines of edges k - 1 and k, so a bound
    that moved (a margin, a time-varying bound) moves the drawn edge with it.
    """
    prev = np.roll(normals, 1, axis=0)
    prev_b = np.roll(offsets, 1)
    A = np.stack([prev, normals], axis=1)  # (k, 2, 2)
    return np.linalg.solve(A, np.stack([prev_b, offsets], axis=1)[..., None])[..., 0]


def polygon_markers(geometry, state, kin, robot) -> list[Marker]:
    """The polygon's edges on the ground, each coloured by its row's h.

    Args:
        geometry: a ``ComPolygon`` (``normals``).
        state: its ``ConstraintState`` (``bound``: each edge's offset this cycle; h, h_d).
        kin: the kinematics state (unused; the CoM has its own marker).
        robot: the robot model (unused).
    """
    del kin, robot
    V = edge_vertices(geometry.normals, np.asarray(state.bound, dtype=float))
    V3 = np.column_stack([V, np.full(len(V), GROUND_Z)])
    points = np.stack([V3, np.roll(V3, -1, axis=0)], axis=1).reshape(-1, 3)
    colors = np.repeat(h_colors(state.h, state.h_d), 2, axis=0)
    return [world_marker(state.name, 0, MarkerKind.LINE_LIST, (LINE_WIDTH, 0, 0), colors[0],
                         points, colors)]
