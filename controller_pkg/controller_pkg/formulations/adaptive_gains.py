"""Adaptive gains (Djeha, Tanguy, Kheddar 2020, eqs. 22-30)."""

from collections.abc import Mapping

import numpy as np

from controller_pkg.constraints.constraint import ConstraintKind, ConstraintRows
from controller_pkg.constraints.validation import check_keys, get_float
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.formulations.formulation import (
    Formulation,
    FormulationRows,
    idle_rows,
    velocity_rows,
)


def activation_gains(
    h0: np.ndarray, hd0: np.ndarray, h_d: float, xi: float, rate_min: float,
) -> tuple[np.ndarray, np.ndarray]:
    r"""Gains (Kp, Kv) latched at activation from the state (h0, hd0), eq. 27.

    The slope of the fast eigenvector is set to the activation state's slope,

    .. math:: \lambda_2 = \min(\dot h_0 / h_0, -r_{min}), \quad
        K_v = \frac{-2 \lambda_2}{1 + \sqrt{1 - \xi^{-2}}}, \quad K_p = (K_v / 2\xi)^2

    which is exactly eq. 27 whenever the approach is faster than ``rate_min`` (hd0/h0 <=
    -rate_min). Otherwise (slow approach, rest or moving away: hd0/h0 > -rate_min) eq. 27 would
    give gains near 0 or negative; the paper's viability condition is the inequality
    hd0/h0 >= lambda_2, and with lambda_2 = -rate_min it still holds, so the ODE solution from
    the activation state stays >= 0 (for hd0 >= 0: y(t) >= h0 exp(lambda_2 t) > 0).

    When the bound is already violated (h0 <= 0, e.g. a bound moved past the state, the paper's
    Fig. 6), the slope is meaningless; the gains are those of an activation at the margin with
    the same approach speed, lambda_2 = -max(max(-hd0, 0) / h_d, rate_min): never larger than
    any regular activation at that speed would give, so the row asks for a moderate (feasible)
    acceleration and drives h back towards 0 from below.

    Args:
        h0: h at activation, shape (k,).
        hd0: hd at activation, shape (k,).
        h_d: activation margin in the geometry's unit, > 0.
        xi: damping coefficient, >= 1.
        rate_min: smallest |lambda_2| in [1/s], > 0.

    Returns:
        (Kp in [1/s^2], Kv in [1/s]), each of shape (k,).
    """
    h0 = np.asarray(h0, dtype=float)
    hd0 = np.asarray(hd0, dtype=float)
    positive = h0 > 0.0
    slope = np.where(positive, hd0 / np.where(positive, h0, 1.0), 0.0)
    lam2 = np.where(
        positive,
        np.minimum(slope, -rate_min),
        -np.maximum(np.maximum(-hd0, 0.0) / h_d, rate_min),
    )
    kv = -2.0 * lam2 / (1.0 + np.sqrt(1.0 - xi**-2))
    kp = (kv / (2.0 * xi)) ** 2
    return kp, kv


class AdaptiveGains(Formulation):
    r"""The paper's formulation: a 2nd-order ODI with gains adapted at activation.

    A POSITION row activates when ``h <= h_d``; its gains (Kp, Kv) are computed once then by
    :func:`activation_gains` (eq. 27) and kept until the row deactivates (``h > h_d``). While
    active, the nonlinear gains of eqs. 28-29 apply:

    .. math:: J \dot v \geq -K_v [1 + \varphi_v (h_d - h)]\, \dot h
        - K_p [1 + \varphi_p (h_d - h)]\, h - \text{drift}

    VELOCITY rows use eq. 23 with this formulation's gamma, always active:
    :math:`J \dot v \geq -\gamma h - \text{drift}`.

    Args:
        h_d: activation margin (safety margin) in the geometry's unit, > 0.
        xi: damping coefficient, >= 1 (paper: 1.2).
        phi_p: spring density in [1/unit], >= 0; default 0.5 / h_d (paper IV-A).
        phi_v: damper density in [1/unit], >= 0; default 0.5 / h_d.
        gamma: velocity-constraint gain in [1/s], > 0 (paper IV-C: 10).
        rate_min: smallest slope |lambda_2| in [1/s], > 0 (see :func:`activation_gains`).
            It sets how fast a row activated at rest converges to its bound (slowest pole
            about 0.29 rate_min for xi = 1.2): 5 1/s reaches a bound 0.1 rad away in about
            2 s in closed loop on JVRC-1, where 1 1/s left it halfway after 3 s.
    """

    formulation_name = "adaptive_gains"

    def __init__(
        self, h_d: float, *, xi: float = 1.2, phi_p: float | None = None,
        phi_v: float | None = None, gamma: float = 10.0, rate_min: float = 5.0,
    ):
        for field, value, ok, rng in (
            ("h_d", h_d, h_d > 0.0, "> 0"),
            ("xi", xi, xi >= 1.0, ">= 1"),
            ("gamma", gamma, gamma > 0.0, "> 0 [1/s]"),
            ("rate_min", rate_min, rate_min > 0.0, "> 0 [1/s]"),
        ):
            if not (np.isfinite(value) and ok):
                raise ConstraintDefinitionError(f"adaptive_gains.{field}", f"must be {rng}, "
                                                f"got {value}")
        phi_p = 0.5 / h_d if phi_p is None else phi_p
        phi_v = 0.5 / h_d if phi_v is None else phi_v
        for field, value in (("phi_p", phi_p), ("phi_v", phi_v)):
            if not (np.isfinite(value) and value >= 0.0):
                raise ConstraintDefinitionError(
                    f"adaptive_gains.{field}", f"must be >= 0 [1/unit], got {value}"
                )
        self.h_d, self.xi, self.phi_p, self.phi_v = float(h_d), float(xi), phi_p, phi_v
        self.gamma, self.rate_min = float(gamma), float(rate_min)
        self.reset()

    @classmethod
    def from_config(cls, cfg: Mapping, name: str = "adaptive_gains") -> "AdaptiveGains":
        """Build from ``{h_d, xi?: 1.2, phi_p?, phi_v?, gamma?: 10, rate_min?: 5}``."""
        check_keys(cfg, ("h_d", "xi", "phi_p", "phi_v", "gamma", "rate_min"), name)
        h_d = get_float(cfg, "h_d", name, low=0.0, low_open=True)
        return cls(
            h_d,
            xi=get_float(cfg, "xi", name, 1.2, low=1.0),
            phi_p=get_float(cfg, "phi_p", name, None, low=0.0),
            phi_v=get_float(cfg, "phi_v", name, None, low=0.0),
            gamma=get_float(cfg, "gamma", name, 10.0, low=0.0, low_open=True),
            rate_min=get_float(cfg, "rate_min", name, 5.0, low=0.0, low_open=True),
        )

    def reset(self) -> None:
        """Deactivate every row (gains are recomputed at the next activation)."""
        self._active = np.zeros(0, dtype=bool)
        self._kp0 = np.zeros(0)
        self._kv0 = np.zeros(0)

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """The latched activation gains (Kp, Kv) per row (0 where inactive)."""
        return self._kp0.copy(), self._kv0.copy()

    def rows(self, c: ConstraintRows, dt: float) -> FormulationRows:
        """QP rows for ``c``; ``dt`` is the control period in [s] (unused: gains are adapted)."""
        if c.kind is ConstraintKind.VELOCITY:
            return velocity_rows(c, self.gamma)
        m = c.h.size
        if self._active.size != m:
            self._active = np.zeros(m, dtype=bool)
            self._kp0, self._kv0 = np.zeros(m), np.zeros(m)
        h, hd = c.h, c.hd
        inside = h <= self.h_d
        if not inside.any():  # the usual case far from the bounds: nothing to compute
            if self._active.any():
                self._kp0[:], self._kv0[:] = 0.0, 0.0
            self._active = inside
            return idle_rows(m)
        new = inside & ~self._active
        if new.any():
            self._kp0[new], self._kv0[new] = activation_gains(
                h[new], hd[new], self.h_d, self.xi, self.rate_min
            )
        outside = ~inside
        if outside.any():
            self._kp0[outside] = 0.0
            self._kv0[outside] = 0.0
        self._active = inside
        depth = self.h_d - h
        kp = self._kp0 * (1.0 + self.phi_p * depth)
        kv = self._kv0 * (1.0 + self.phi_v * depth)
        lower = -kv * hd - kp * h - c.drift
        lower[outside] = -np.inf
        return FormulationRows(active=inside.copy(), lower=lower, kp=kp, kv=kv)
