r"""Safety stages composed by the controller around each cycle, whatever the input.

A measurement gate before the estimator (encoder samples no motion within the robot's limits
explains are replaced by a prediction and counted), a command guard after the QP (the command
sent is finite, within the joint limits, no faster than the velocity limits, no jump and on a
leash of the measured position):

.. math:: q_{min} \le q^*_k \le q_{max}, \quad |\dot q^*_k| \le \dot q_{max}, \quad
    |q^*_k - q^*_{k-1}| \le \dot q_{max}\,dt
"""

from controller_pkg.safety.command_guard import GUARD_KINDS, CommandGuard, GuardedCommand
from controller_pkg.safety.measurement_gate import GatedJoints, JointMeasurementGate

__all__ = ["GUARD_KINDS", "CommandGuard", "GatedJoints", "GuardedCommand",
           "JointMeasurementGate"]
