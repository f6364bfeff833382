"""Markers of a controller's constraints this cycle, built from what the cycle computed."""

from collections.abc import Callable, Sequence

from controller_pkg.visualization.balance_markers import balance_markers
from controller_pkg.visualization.box_markers import box_markers
from controller_pkg.visualization.distance_markers import distance_markers
from controller_pkg.visualization.field_of_view_markers import field_of_view_markers
from controller_pkg.visualization.joint_limit_markers import joint_limit_markers
from controller_pkg.visualization.marker import Marker
from controller_pkg.visualization.polygon_markers import polygon_markers

#: Marker builder of each geometry kind (``geometry_name``); kinds not listed draw nothing.
#: A builder is ``f(geometry, state, kin, robot) -> list[Marker]``.
MARKER_BUILDERS: dict[str, Callable] = {
    "distance": distance_markers,
    "com_polygon": polygon_markers,
    "support_polygon": polygon_markers,
    "field_of_view": field_of_view_markers,
    "cartesian_box": box_markers,
    "joint_position": joint_limit_markers,
}


class ConstraintMarkers:
    """Builds the markers of one controller: its constraints, the CoM and the support polygon.

    Nothing is recomputed: the witness points, bounds and h values are those of the cycle
    (the geometries' last evaluation and ``StepResult.constraints``), the poses those of its
    kinematics state.

    Args:
        robot: the robot model.
        constraints: the QP's constraint pairs (``geometry``), in the builder's order.
        contacts: the foot contacts (for the support polygon).
    """

    def __init__(self, robot, constraints: Sequence, contacts: Sequence = ()):
        self.robot = robot
        self.geometries = [p.geometry for p in constraints]
        self.contacts = list(contacts)

    def build(self, kin, states: Sequence) -> list[Marker]:
        """The markers of this cycle.

        Args:
            kin: the cycle's kinematics state (the controller's estimated state).
            states: the cycle's ``ConstraintState`` of every constraint, in the same order.
        """
        out = balance_markers(self.contacts, kin)
        for geometry, state in zip(self.geometries, states, strict=True):
            builder = MARKER_BUILDERS.get(geometry.geometry_name)
            if builder is not None:
                out.extend(builder(geometry, state, kin, self.robot))
        return out
