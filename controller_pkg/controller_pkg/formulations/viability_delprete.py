r"""Del Prete's viability bounds (RA-L 2018) as TSID's ``TaskJointPosVelAccBounds`` computes them.

The paper's ``viability`` (eq. 21, :mod:`.viability`) is a simplification that acts only inside
its margin; this is the original: at every cycle, for a row :math:`h \geq 0` with the largest
deceleration the robot can produce on it, :math:`a` (``max_deceleration``), the lower bound on
:math:`\ddot h` for the next step is the tighter of two conditions.

Position at the next step (``computeAccLimitsFromPosLimits``, the lower side, bound 0):

.. math:: \ddot h_{q3} = \frac{2}{dt^2}\left(-h - dt\, \dot h\right), \qquad
    \ddot h_{pos} = \begin{cases}
      \ddot h_{q3} & \dot h > 0 \text{ or } \ddot h_{q3} < -\dot h / dt \\
      \max\left(\dot h^2 / (2 h),\ -\dot h / dt\right) & \text{otherwise, } h \neq 0 \\
      0 & \text{otherwise}
    \end{cases}

Viability of the next state (``computeAccLimitsFromViability``): the state after one step at
:math:`\ddot h` can still stop at the bound decelerating at :math:`a`,
:math:`(\dot h + dt \ddot h)^2 \leq 2 a (h + dt \dot h + \tfrac12 dt^2 \ddot h)`; the smaller
root of that quadratic in :math:`\ddot h`, with :math:`b = 2 dt \dot h - a dt^2`,
:math:`c = \dot h^2 - 2 a (h + dt \dot h)`, :math:`\Delta = b^2 - 4 dt^2 c`:

.. math:: \ddot h_{via} = \min\left(\frac{-b - \sqrt{\Delta}}{2 dt^2},\ -\frac{\dot h}{dt}\right)
    \quad (\Delta \geq 0; \text{ else } -\dot h / dt)

and the QP row is :math:`J \dot v \geq \max(\ddot h_{pos}, \ddot h_{via}) - \text{drift}`, at
every cycle (TSID imposes it whatever h).

Departures from TSID, argued:

- TSID's constructor stores ``m_dt = 2 dt`` (the bounds then look two control periods ahead,
  a conservative margin that is nowhere documented); this class uses the intended ``dt``, the
  control period the controller passes, so the bound is exactly "the next state".
- TSID bounds joint accelerations from both sides of a joint range; here a geometry row is
  one side (``h >= 0``, the other side being another row of the geometry), so only TSID's
  lower-side formulas apply, with :math:`q_{min} = 0` in h-space. TSID's own acceleration and
  velocity bounds (``setAccelerationBounds``, ``setVelocityBounds``) are not added: ``a`` is
  the deceleration viability assumes, not a limit the row enforces.
- ``h_d`` is only a reporting margin: the analysis counts the row active (time active,
  chattering) where :math:`h \leq h_d`, as for the other formulations; the bound is imposed
  at every cycle and the status reports the row active throughout.

VELOCITY rows (eq. 23) use gamma = 1 / dt, which is TSID's velocity bound
:math:`\dot h_{k+1} = h + dt\,\dot h \geq 0` for the next step.
"""

from collections.abc import Mapping

import numpy as np

from controller_pkg.constraints.constraint import ConstraintKind, ConstraintRows
from controller_pkg.constraints.validation import check_keys, get_float
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.formulations.formulation import Formulation, FormulationRows, velocity_rows
from controller_pkg.formulations.odi_rows import delprete_bounds


def delprete_lower_bound(h: np.ndarray, hd: np.ndarray, a: float, dt: float) -> np.ndarray:
    r"""The lower bound on :math:`\ddot h` of Del Prete's position and viability conditions.

    Args:
        h: row values, shape (m,) (>= 0 feasible).
        hd: their rates in [unit/s], shape (m,).
        a: the deceleration viability assumes in [unit/s^2], > 0.
        dt: the step the bounds look ahead in [s] (the control period), > 0.

    Returns:
        The bound in [unit/s^2], shape (m,) (module docstring).
    """
    h = np.asarray(h, dtype=float)
    hd = np.asarray(hd, dtype=float)
    return delprete_bounds(h, hd, a, dt)


class ViabilityDelPrete(Formulation):
    r"""Del Prete's viability bounds, every cycle (see the module docstring for the equations).

    .. math:: J \dot v \geq \max(\ddot h_{pos}, \ddot h_{via})(h, \dot h, a, dt) - \text{drift}

    Args:
        max_deceleration: the deceleration a viability assumes in [unit/s^2], > 0.
        h_d: reporting margin in the geometry's unit, > 0 (module docstring); None: none.
    """

    formulation_name = "viability_delprete"

    def __init__(self, max_deceleration: float, h_d: float | None = None):
        if not (np.isfinite(max_deceleration) and max_deceleration > 0.0):
            raise ConstraintDefinitionError(
                "viability_delprete.max_deceleration",
                f"must be > 0 [unit/s^2], got {max_deceleration}")
        if h_d is not None and not (np.isfinite(h_d) and h_d > 0.0):
            raise ConstraintDefinitionError("viability_delprete.h_d", f"must be > 0, got {h_d}")
        self.max_deceleration = float(max_deceleration)
        self.h_d = None if h_d is None else float(h_d)

    @classmethod
    def from_config(cls, cfg: Mapping, name: str = "viability_delprete") -> "ViabilityDelPrete":
        """Build from ``{max_deceleration [unit/s^2], h_d?}``."""
        check_keys(cfg, ("max_deceleration", "h_d"), name)
        return cls(get_float(cfg, "max_deceleration", name, low=0.0, low_open=True),
                   get_float(cfg, "h_d", name, None, low=0.0, low_open=True))

    def rows(self, c: ConstraintRows, dt: float) -> FormulationRows:
        """QP rows for ``c``; ``dt`` is the control period in [s], the step looked ahead."""
        if c.kind is ConstraintKind.VELOCITY:
            return velocity_rows(c, 1.0 / dt)
        m = c.h.size
        lower = delprete_lower_bound(c.h, c.hd, self.max_deceleration, dt) - c.drift
        return FormulationRows(active=np.ones(m, dtype=bool), lower=lower, kp=np.zeros(m),
                               kv=np.zeros(m))
