"""Plausibility of each encoder sample before the estimator uses it."""

from dataclasses import dataclass

import numpy as np

from controller_pkg.errors import ConfigurationError
from controller_pkg.fast_init import fast_init


@fast_init
@dataclass(frozen=True)
class GatedJoints:
    """Joint positions after the gate.

    Attributes:
        q: positions to use in [rad], shape (n,): the sample, or the prediction where the
            sample was an outlier.
        outliers: which joints' samples were replaced, shape (n,), bool.
        fault: joints whose samples were outliers ``max_consecutive`` times in a row: the
            gate then takes their samples as they are (a real jump, e.g. a reset) and the
            caller must re-synchronise, shape (n,), bool.
    """

    q: np.ndarray
    outliers: np.ndarray
    fault: np.ndarray


class JointMeasurementGate:
    r"""Reject encoder samples that no joint motion within the robot's limits explains.

    Each joint is predicted from the last accepted samples and the commanded acceleration,

    .. math:: \hat q_k = q_{k-1} + \dot q_{k-1}\,\Delta t + \tfrac12 \ddot q^*\,\Delta t^2

    and a sample is an outlier when :math:`|q_k - \hat q_k| > \tfrac12 a_{max} \Delta t^2 +
    \epsilon` (``max_acceleration`` bounds the acceleration the command does not explain,
    ``noise`` the encoder noise and quantization), or when it implies a speed over
    ``speed_margin`` times the joint's velocity limit. An outlier is replaced by the
    prediction and counted; ``max_consecutive`` outliers in a row on a joint make it a fault.

    Args:
        v_max: velocity limits in [rad/s], shape (n,).
        max_acceleration: unexplained acceleration allowed in [rad/s^2], > 0.
        noise: allowed prediction error from sensor noise in [rad], >= 0.
        speed_margin: factor on v_max, >= 1.
        max_consecutive: outliers in a row that make a fault, >= 1.
    """

    def __init__(self, v_max, max_acceleration: float = 1000.0, noise: float = 2e-3,
                 speed_margin: float = 1.5, max_consecutive: int = 20):
        self.v_max = np.asarray(v_max, float).copy()
        for name, value, ok in (("max_acceleration", max_acceleration, max_acceleration > 0),
                                ("noise", noise, noise >= 0),
                                ("speed_margin", speed_margin, speed_margin >= 1),
                                ("max_consecutive", max_consecutive, max_consecutive >= 1)):
            if not (np.isfinite(value) and ok):
                raise ConfigurationError(f"gate.{name}", f"out of range: {value}")
        self.a_max, self.noise = float(max_acceleration), float(noise)
        self.speed_margin, self.max_consecutive = float(speed_margin), int(max_consecutive)
        self.outlier_count = 0  # samples replaced, cumulative
        self.fault_count = 0  # faults declared, cumulative
        self.reset()

    def reset(self) -> None:
        """Forget the history: the next sample is taken as it comes."""
        self._t = None
        self._q = None
        self._qd = None
        self._run = None
        self._dt = None  # the sample period the thresholds below are for
        self._speed_step = self._jump = None

    def check(self, t: float, q: np.ndarray, qdd_command: np.ndarray | None = None
              ) -> GatedJoints:
        """Gate the sample ``q`` [rad] taken at ``t`` [s] (see the class)."""
        q = np.asarray(q, dtype=float)
        n = q.size
        if self._t is None or not t > self._t:
            self._t, self._q, self._qd = t, q.copy(), np.full(n, np.nan)
            self._run = np.zeros(n, dtype=int)
            # no joint at fault: one read-only array for every such cycle of this run
            self._no_fault = np.zeros(n, dtype=bool)
            self._no_fault.flags.writeable = False
            return GatedJoints(q, np.zeros(n, dtype=bool), self._no_fault)
        dt = t - self._t
        if dt != self._dt:  # the thresholds of this period (the same every cycle of a run)
            self._dt = dt
            self._speed_step = self.speed_margin * self.v_max * dt + self.noise
            self._jump = 0.5 * self.a_max * dt * dt + self.noise
        outliers = np.abs(q - self._q) > self._speed_step
        # a joint without a velocity yet (NaN: second sample, or just after a fault) gets the
        # speed test only: its prediction is NaN, which fails every comparison
        pred = self._q + self._qd * dt
        if qdd_command is not None:
            pred += 0.5 * dt * dt * qdd_command
        outliers |= np.abs(q - pred) > self._jump
        fault = self._no_fault
        if outliers.any():
            self._run = np.where(outliers, self._run + 1, 0)
            fault = self._run >= self.max_consecutive
            if fault.any():
                outliers &= ~fault  # taken as measured from now on
                self._run[fault] = 0
                self.fault_count += 1
            # a joint without a velocity is predicted to stay where it was
            used = np.where(outliers, np.where(np.isnan(self._qd), self._q, pred), q)
            self.outlier_count += int(np.count_nonzero(outliers))
        else:
            self._run[:] = 0
            used = q.copy()
        qd = (used - self._q) / dt
        if fault is not self._no_fault:
            qd[fault] = np.nan  # unknown again: the jump is not a velocity
        self._t, self._q, self._qd = t, used, qd
        return GatedJoints(used, outliers, fault)
