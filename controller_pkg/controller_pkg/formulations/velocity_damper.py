"""Velocity damper (Faverjon & Tournassoud 1987; Vaillant et al. 2016), eq. 19."""

from collections.abc import Mapping

import numpy as np

from controller_pkg.constraints.constraint import ConstraintKind, ConstraintRows
from controller_pkg.constraints.validation import check_keys, get_bool, get_float
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.formulations.formulation import (
    Formulation,
    FormulationRows,
    empty_rows,
    velocity_rows,
)
from controller_pkg.formulations.odi_rows import damper_rows


class VelocityDamper(Formulation):
    r"""Velocity damper: :math:`\dot h_{i+1} + \alpha h_i \geq 0` written on accelerations.

    With Kp = alpha / dt and Kv = 1 / dt (eq. 19), a POSITION row is

    .. math:: J \dot v \geq -\frac{1}{dt} \dot h - \frac{\alpha}{dt} h - \text{drift}

    active when ``h <= h_d`` (or always). VELOCITY rows use eq. 23 with gamma = 1 / dt.

    Args:
        h_d: activation margin in the geometry's unit, > 0; may be None when always active.
        alpha: damper rate in [1/s], > 0.
        always_active: enforce the row at every cycle, whatever h.
    """

    formulation_name = "velocity_damper"

    def __init__(
        self, h_d: float | None = None, *, alpha: float = 5.0, always_active: bool = False,
    ):
        if h_d is None and not always_active:
            raise ConstraintDefinitionError(
                "velocity_damper.h_d", "required (> 0) unless always_active is true"
            )
        if h_d is not None and not (np.isfinite(h_d) and h_d > 0.0):
            raise ConstraintDefinitionError("velocity_damper.h_d", f"must be > 0, got {h_d}")
        if not (np.isfinite(alpha) and alpha > 0.0):
            raise ConstraintDefinitionError(
                "velocity_damper.alpha", f"must be > 0 [1/s], got {alpha}"
            )
        self.h_d = None if h_d is None else float(h_d)
        self.alpha = float(alpha)
        self.always_active = bool(always_active)

    @classmethod
    def from_config(cls, cfg: Mapping, name: str = "velocity_damper") -> "VelocityDamper":
        """Build from ``{h_d, alpha?: 5 [1/s], always_active?: false}``."""
        check_keys(cfg, ("h_d", "alpha", "always_active"), name)
        always = get_bool(cfg, "always_active", name, False)
        if always:
            h_d = get_float(cfg, "h_d", name, None, low=0.0, low_open=True)
        else:
            h_d = get_float(cfg, "h_d", name, low=0.0, low_open=True)
        return cls(h_d, alpha=get_float(cfg, "alpha", name, 5.0, low=0.0, low_open=True),
                   always_active=always)

    def rows(self, c: ConstraintRows, dt: float) -> FormulationRows:
        """QP rows for ``c``; ``dt`` is the control period in [s]."""
        if c.kind is ConstraintKind.VELOCITY:
            return velocity_rows(c, 1.0 / dt)
        rows = empty_rows(c.h.size)
        damper_rows(self.alpha / dt, 1.0 / dt, np.inf if self.h_d is None else self.h_d,
                    self.always_active, c.h, c.hd, c.drift, rows.active.view(np.uint8),
                    rows.lower, rows.kp, rows.kv)
        return rows
