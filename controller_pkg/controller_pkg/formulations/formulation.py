"""Base of formulations: how a geometry's rows become QP rows on vdot."""

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from controller_pkg.constraints.constraint import ConstraintRows
from controller_pkg.fast_init import fast_init


@fast_init
@dataclass(frozen=True)
class FormulationRows:
    r"""QP rows emitted by a formulation for one constraint, one entry per geometry row.

    .. math:: J \dot v \geq \text{lower}

    where ``lower`` already includes ``-drift``. Inactive rows have ``lower = -inf`` so that the
    QP keeps its shape (the solver is not re-initialised when a constraint (de)activates).

    Attributes:
        active: whether each row is enforced this cycle, shape (m,), bool.
        lower: lower bound on ``J vdot``, shape (m,); -inf where inactive.
        kp: stiffness Kp of the ODI this cycle in [1/s^2], shape (m,) (0 for velocity kind).
        kv: damping Kv in [1/s] (gamma for velocity kind), shape (m,).
    """

    active: np.ndarray
    lower: np.ndarray
    kp: np.ndarray
    kv: np.ndarray


class Formulation(ABC):
    """Turns (h, hd) into a lower bound on the second-level quantity. Stateful, one per constraint.

    Subclasses set ``formulation_name``, validate their parameters in the constructor
    (``ConstraintDefinitionError`` naming the parameter and its allowed range) and handle both
    kinds: POSITION rows (eq. 15 -> a 2nd-order ODI) and VELOCITY rows (eq. 16 -> eq. 23,
    hdd + gamma hd >= 0, with the formulation's own gamma).
    """

    formulation_name: str = ""
    #: whether :meth:`rows` reads ``c.a_max`` (the builder computes it only then)
    reads_achievable_deceleration: bool = False

    @abstractmethod
    def rows(self, c: ConstraintRows, dt: float) -> FormulationRows:
        """QP rows for the geometry rows ``c``; ``dt`` is the control period in [s]."""

    def reset(self) -> None:
        """Forget any state (activation gains, switching mode): called after a hold/restart."""
        return None  # stateless formulations have nothing to forget

    def suit(self, geometry) -> None:
        """Take what ``geometry``, the one this formulation enforces, declares it needs.

        Called once, when the constraint is built (adaptive gains' ``activation: auto`` takes
        the geometry's rule); most formulations need nothing.
        """
        del geometry


def velocity_rows(c: ConstraintRows, gamma: float) -> FormulationRows:
    r"""Rows of a VELOCITY-kind geometry (eq. 23), always active.

    .. math:: J \dot v \geq -\gamma h - \text{drift}

    Args:
        c: the geometry's rows (VELOCITY kind: h is the velocity margin).
        gamma: first-order gain in [1/s].

    Returns:
        FormulationRows, every entry of shape (m,).
    """
    active, kp, kv = _constant_arrays(c.h.size, gamma)
    return FormulationRows(active=active, lower=-gamma * c.h - c.drift, kp=kp, kv=kv)


def empty_rows(m: int) -> FormulationRows:
    """New, uninitialised rows of m entries, for a kernel to write (``active`` as uint8)."""
    return FormulationRows(np.empty(m, dtype=bool), np.empty(m), np.empty(m), np.empty(m))


_VELOCITY: dict[tuple[int, float], tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _constant_arrays(m: int, gamma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(active, kp, kv) of m velocity rows of gain gamma, shared read-only (constant)."""
    arrays = _VELOCITY.get((m, gamma))
    if arrays is None:
        arrays = np.ones(m, dtype=bool), np.zeros(m), np.full(m, gamma)
        for a in arrays:
            a.flags.writeable = False
        _VELOCITY[(m, gamma)] = arrays
    return arrays


_IDLE: dict[int, FormulationRows] = {}


def idle_rows(m: int) -> FormulationRows:
    """Rows of a constraint with none of its m rows active (lower = -inf), shared read-only."""
    rows = _IDLE.get(m)
    if rows is None:
        arrays = np.zeros(m, dtype=bool), np.full(m, -np.inf), np.zeros(m), np.zeros(m)
        for a in arrays:
            a.flags.writeable = False
        rows = _IDLE[m] = FormulationRows(*arrays)
    return rows
