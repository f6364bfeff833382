"""Errors of the controller library: one base class, typed subclasses that carry what failed."""

from collections.abc import Iterable


class ControllerError(Exception):
    """Base class of every error the library raises on purpose."""


class ModelLoadError(ControllerError):
    """The robot description could not be loaded (missing file, bad URDF, bad joint list)."""


class NameNotFound(ControllerError):
    """A frame, joint, body or geometry was looked up by a name the model does not have.

    Attributes:
        kind: what was looked up ("frame", "joint", "geometry", ...).
        name: the name asked for.
        available: the names that exist, sorted.
    """

    def __init__(self, kind: str, name: str, available: Iterable[str]):
        self.kind = kind
        self.name = name
        self.available = sorted(available)
        super().__init__(
            f"unknown {kind} '{name}'; available {kind}s: {', '.join(self.available)}"
        )


class FrameNotFound(NameNotFound):
    """A frame name that the model does not have."""

    def __init__(self, name: str, available: Iterable[str]):
        super().__init__("frame", name, available)


class JointNotFound(NameNotFound):
    """A joint name that the model does not have (or that is locked)."""

    def __init__(self, name: str, available: Iterable[str]):
        super().__init__("joint", name, available)


class ConfigurationError(ControllerError):
    """A configuration value is missing or out of its allowed range.

    Attributes:
        parameter: dotted name of the offending parameter.
    """

    def __init__(self, parameter: str, message: str):
        self.parameter = parameter
        super().__init__(f"{parameter}: {message}")


class ConstraintDefinitionError(ConfigurationError):
    """A constraint (geometry or formulation) is ill-defined."""


class TaskDefinitionError(ConfigurationError):
    """A task is ill-defined (unknown frame, bad gains, wrong target shape)."""


class EstimationError(ControllerError):
    """The state estimator got an input it cannot use (NaN, wrong size, no contact)."""


class InfeasibleQp(ControllerError):
    """The QP solver did not return a solution.

    Attributes:
        problem: the QP that failed (a ``QpProblem``), for inspection or logging.
        status: the solver's status text.
    """

    def __init__(self, problem, status: str):
        self.problem = problem
        self.status = status
        super().__init__(f"QP not solved: {status}")


class ParamsFileError(ControllerError):
    """A params file a node was given is unreadable, malformed or not meant for the node.

    Attributes:
        path: the file.
        line: 1-based line of the problem, or None.
    """

    def __init__(self, path: str, message: str, line: int | None = None):
        self.path, self.line = path, line
        super().__init__(f"{path}{f':{line}' if line else ''}: {message}")


class SolveBudgetExhausted(InfeasibleQp):
    """The cycle's QP solve budget ran out before a command was found (``qp.time_budget``).

    Not a QP without a solution: the time to find one was spent. The caller holds, as for a
    failure; a node counts it as a missed deadline.
    """
