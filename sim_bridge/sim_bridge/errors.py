"""Errors of the simulator library: one base class, typed subclasses that carry what failed."""


class SimulatorError(Exception):
    """Base class of every error the simulator library raises on purpose."""


class ModelBuildError(SimulatorError):
    """The MuJoCo model could not be built from the robot description."""


class SimulatorConfigurationError(SimulatorError):
    """A configuration value is missing, inconsistent or out of its allowed range.

    Attributes:
        parameter: name of the offending parameter (the node's parameter name).
    """

    def __init__(self, parameter: str, message: str):
        self.parameter = parameter
        super().__init__(f"parameter '{parameter}': {message}")


class CommandRejected(SimulatorError):
    """A joint command was refused as a whole; the simulator keeps the last valid one.

    Attributes:
        reason: short text naming the problem (unknown joint, NaN, wrong length, ...).
        kind: the class of the problem, one of ``command_guard.REJECTION_KINDS``
            (``no_names``, ``unknown_name``, ``repeated_name``, ``length``, ``non_finite``).
    """

    def __init__(self, reason: str, kind: str = "invalid"):
        self.reason = reason
        self.kind = kind
        super().__init__(reason)
