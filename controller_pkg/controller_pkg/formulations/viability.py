"""Viability formulation (A. Del Prete 2018) as simplified in the paper, eq. 21."""

from collections.abc import Mapping

import numpy as np

from controller_pkg.constraints.constraint import ConstraintKind, ConstraintRows
from controller_pkg.constraints.validation import check_keys, get_float
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.formulations.formulation import (
    Formulation,
    FormulationRows,
    empty_rows,
    velocity_rows,
)
from controller_pkg.formulations.odi_rows import viability_rows


class Viability(Formulation):
    r"""Constant-deceleration viability: :math:`\dot h_{i+1} + \sqrt{\alpha h} \geq 0`.

    At activation (first cycle with ``h <= h_d`` and ``hd < 0``) the constant deceleration is
    fixed as in the paper's IV-A, :math:`\ddot h_{const} = \dot h_{z0}^2 / (2 h_d)`,
    :math:`\alpha = 2 \ddot h_{const}`; then the switching logic of eq. 21 gives

    .. math:: J \dot v \geq -\frac{1}{dt}\left(\dot h + \sqrt{\alpha h}\right) - \text{drift}
        \ (h > 0), \qquad J \dot v \geq -\frac{1}{dt} \dot h - \text{drift} \ (h \leq 0)

    While inside the margin with ``hd >= 0`` (resting or moving away) the row stays inactive:
    alpha would be 0 and the row would forbid any approach, and h cannot decrease until hd < 0,
    the cycle at which alpha is computed. The row deactivates when ``h > h_d``. VELOCITY rows
    use eq. 23 with gamma = 1 / dt.

    Args:
        h_d: activation margin in the geometry's unit, > 0.
    """

    formulation_name = "viability"

    def __init__(self, h_d: float):
        if not (np.isfinite(h_d) and h_d > 0.0):
            raise ConstraintDefinitionError("viability.h_d", f"must be > 0, got {h_d}")
        self.h_d = float(h_d)
        self.reset()

    @classmethod
    def from_config(cls, cfg: Mapping, name: str = "viability") -> "Viability":
        """Build from ``{h_d}``."""
        check_keys(cfg, ("h_d",), name)
        return cls(get_float(cfg, "h_d", name, low=0.0, low_open=True))

    def reset(self) -> None:
        """Deactivate every row."""
        self._active = np.zeros(0, dtype=bool)
        self._alpha = np.zeros(0)

    @property
    def hdd_const(self) -> np.ndarray:
        """The constant deceleration per row in [unit/s^2] (0 where inactive)."""
        return self._alpha / 2.0

    def rows(self, c: ConstraintRows, dt: float) -> FormulationRows:
        """QP rows for ``c``; ``dt`` is the control period in [s]."""
        if c.kind is ConstraintKind.VELOCITY:
            return velocity_rows(c, 1.0 / dt)
        m = c.h.size
        if self._active.size != m:
            self._active = np.zeros(m, dtype=bool)
            self._alpha = np.zeros(m)
        rows = empty_rows(m)
        viability_rows(self.h_d, dt, c.h, c.hd, c.drift, self._active.view(np.uint8),
                       self._alpha, rows.active.view(np.uint8), rows.lower, rows.kp, rows.kv)
        return rows
