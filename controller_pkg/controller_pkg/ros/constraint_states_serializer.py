"""/controller/constraints as CDR bytes patched into a template, one template per row layout.

rclpy's conversion of a ConstraintStateArray (a ConstraintState, three strings and nine numbers,
per row) cost more than the rest of the cycle's extras together (about 250 us a cycle with two
distance rows, under load), right after the command, while the simulator steps: the next state
found the controller still busy. The rows' names and kinds change only when the constraint set
does; the template is rebuilt then (:class:`~controller_pkg.ros.typed_field_template.
TypedFieldTemplate`), and the bytes equal, decoded, those of
:func:`~controller_pkg.ros.conversions.constraint_states`.
"""

import numpy as np
from builtin_interfaces.msg import Time

from controller_pkg.ros.conversions import constraint_states
from controller_pkg.ros.typed_field_template import TypedFieldTemplate

#: The fields of one ConstraintState patched per message, in the order of :func:`_row_values`.
ROW_FIELDS = ("active", "h", "hd", "bound", "bound_rate", "kp", "kv", "safety_margin",
              "relaxation")


def _layout(states) -> tuple:
    return tuple((s.name, s.geometry, s.formulation, tuple(s.row_names)) for s in states)


def _row_values(states) -> np.ndarray:
    """Every row's values in ROW_FIELDS order, flattened; non-finite values as NaN."""
    if not states:
        return np.empty(0)
    values = np.concatenate([np.column_stack(np.broadcast_arrays(
        s.active, s.h, s.hd, s.bound, s.bound_rate, s.kp, s.kv, s.h_d, s.relaxation))
        for s in states]).astype(float)
    values[~np.isfinite(values)] = np.nan  # as conversions._f: inf reads as NaN
    return values.ravel()


class ConstraintStatesSerializer:
    """ConstraintStateArray bytes of a step's constraint states (see the module docstring).

    Attributes:
        unpatched: layouts no template could be built for; their messages are rclpy's (the
            same message, at rclpy's cost): a layout problem never stops the control loop.
    """

    def __init__(self):
        self._layout = None
        self._template = None
        self.unpatched = 0

    def serialize(self, stamp: Time, states):
        """CDR bytes of :func:`~controller_pkg.ros.conversions.constraint_states`.

        For a layout without a template, that message itself (both publish).
        """
        layout = _layout(states)
        if layout != self._layout:
            msg = constraint_states(stamp, states)
            fields = [f"states.{i}.{f}" for i in range(len(msg.states)) for f in ROW_FIELDS]
            self._layout = layout
            try:
                self._template = TypedFieldTemplate(msg, fields)
            except ValueError:
                self._template = None
                self.unpatched += 1
        if self._template is None:
            return constraint_states(stamp, states)
        return self._template.serialize(stamp.sec, stamp.nanosec, _row_values(states))
