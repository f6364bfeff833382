"""Joint velocities by finite differences of encoder positions, optionally low-passed."""

import numpy as np

from controller_pkg.errors import ConfigurationError, EstimationError


class JointVelocityFilter:
    r"""Backward finite difference of positions, with an optional first-order low-pass.

    .. math:: \dot q_k^{fd} = \frac{q_k - q_{k-1}}{t_k - t_{k-1}}, \qquad
        \dot q_k = \dot q_{k-1} + \alpha (\dot q_k^{fd} - \dot q_{k-1}), \quad
        \alpha = \frac{\Delta t}{\Delta t + 1 / (2 \pi f_c)}

    The first sample gives zero velocity.

    Args:
        size: number of joints.
        cutoff_hz: low-pass cut-off frequency in [Hz], > 0; 0 (default) means no filter.
    """

    def __init__(self, size: int, cutoff_hz: float = 0.0):
        if not (np.isfinite(cutoff_hz) and cutoff_hz >= 0):
            raise ConfigurationError(
                "estimator.velocity_cutoff_hz",
                f"must be >= 0 [Hz] (0: no filter), got {cutoff_hz}",
            )
        self.size = size
        self.cutoff_hz = float(cutoff_hz)
        self.reset()

    def reset(self) -> None:
        """Forget the previous sample."""
        self._t = None
        self._q = None
        self._qd = np.zeros(self.size)

    def update(self, t: float, q: np.ndarray) -> np.ndarray:
        """Velocity estimate in [rad/s] at time ``t`` [s] from positions ``q``, shape (size,)."""
        if self._t is None:
            self._t, self._q = t, q.copy()
            return self._qd.copy()
        dt = t - self._t
        if not dt > 0:
            raise EstimationError(f"joint samples not increasing in time: {self._t} then {t}")
        raw = (q - self._q) / dt
        if self.cutoff_hz > 0:
            alpha = dt / (dt + 1.0 / (2.0 * np.pi * self.cutoff_hz))
            self._qd += alpha * (raw - self._qd)
        else:
            self._qd = raw
        self._t, self._q = t, q.copy()
        return self._qd.copy()
