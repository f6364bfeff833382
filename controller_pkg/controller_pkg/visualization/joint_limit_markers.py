"""Joint-limit margins: a sphere at each bounded joint, coloured by its nearer limit's h."""

import numpy as np

from controller_pkg.visualization.marker import Marker, MarkerKind, h_colors, world_marker

#: Sphere diameter [m].
DIAMETER = 0.04


def joint_limit_markers(geometry, state, kin, robot) -> list[Marker]:
    """One sphere per joint at its origin, coloured by min(h_lower, h_upper).

    Args:
        geometry: a ``JointPositionBounds`` (joints; rows: lower per joint, then upper).
        state: its ``ConstraintState`` (h, h_d per row).
        kin: the kinematics state (joint placements).
        robot: the robot model (joint ids by name).
    """
    n = len(geometry.joints)
    h = np.minimum(state.h[:n], state.h[n:])
    margin = np.fmin(state.h_d[:n], state.h_d[n:])
    ids = [robot.model.getJointId(j) for j in geometry.joints]
    points = np.array([kin.data.oMi[i].translation for i in ids])
    colors = h_colors(h, margin)
    return [world_marker(state.name, 0, MarkerKind.SPHERE_LIST, (DIAMETER,) * 3, colors[0],
                         points, colors)]
