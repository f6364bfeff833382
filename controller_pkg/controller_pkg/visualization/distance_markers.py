"""Distance pairs: each pair's witness segment, coloured by its h."""

import numpy as np

from controller_pkg.visualization.marker import Marker, MarkerKind, h_colors, world_marker

#: Line width and witness-point diameter [m].
LINE_WIDTH = 0.005
POINT_DIAMETER = 0.015


def distance_markers(geometry, state, kin, robot) -> list[Marker]:
    """A line per pair between its witness points (the ones the QP row used) and the points.

    Args:
        geometry: a ``CollisionDistance`` evaluated this cycle (its ``last_distances``).
        state: its ``ConstraintState`` this cycle (h and h_d per pair).
        kin: the kinematics state (unused: the witness points are in the world already).
        robot: the robot model (unused).
    """
    del kin, robot
    dists = geometry.last_distances
    if len(dists) != len(state.h):
        return []  # not evaluated this cycle
    points = np.array([p for d in dists for p in (d.p1, d.p2)])
    colors = np.repeat(h_colors(state.h, state.h_d), 2, axis=0)
    return [
        world_marker(state.name, 0, MarkerKind.LINE_LIST, (LINE_WIDTH, 0, 0), colors[0],
                     points, colors),
        world_marker(state.name, 1, MarkerKind.SPHERE_LIST, (POINT_DIAMETER,) * 3, colors[0],
                     points, colors),
    ]
