"""Balance, drawn whatever the constraints: the CoM and the support polygon of the feet."""

import numpy as np

from controller_pkg.constraints.support_polygon import support_hull
from controller_pkg.visualization.marker import NEUTRAL, Marker, MarkerKind, world_marker

#: CoM sphere diameter [m]; line width [m]; polygon height above the ground [m].
COM_DIAMETER = 0.05
LINE_WIDTH = 0.004
GROUND_Z = 0.001
SUPPORT_COLOR = (0.9, 0.9, 0.9, 1.0)


def balance_markers(contacts, kin) -> list[Marker]:
    """The CoM, its ground projection joined to it, and the support polygon of ``contacts``.

    Args:
        contacts: foot contacts (``joint_id``, ``joint_to_sole``, ``corners``); may be empty.
        kin: the kinematics state (``data.com[0]`` and the joint placements).
    """
    com = np.array(kin.data.com[0])
    ground = np.array([com[0], com[1], GROUND_Z])
    out = [
        world_marker("com", 0, MarkerKind.SPHERE_LIST, (COM_DIAMETER,) * 3, NEUTRAL,
                     np.array([com, ground])),
        world_marker("com", 1, MarkerKind.LINE_LIST, (LINE_WIDTH / 2, 0, 0), NEUTRAL,
                     np.array([com, ground])),
    ]
    if contacts:
        hull = support_hull(contacts, kin)
        V = np.column_stack([hull, np.full(len(hull), GROUND_Z)])
        out.append(world_marker("support_polygon", 0, MarkerKind.LINE_STRIP,
                                (LINE_WIDTH, 0, 0), SUPPORT_COLOR, np.vstack([V, V[:1]])))
    return out
