"""The last stage of every control cycle: the command sent is safe whatever produced it."""

import math
from dataclasses import dataclass

import numpy as np

from controller_pkg.errors import ConfigurationError
from controller_pkg.fast_init import fast_init

#: Kinds of guard activation, in the order the guard applies them.
GUARD_KINDS = ("non_finite", "velocity", "leash", "step", "position")


@fast_init
@dataclass(frozen=True)
class GuardedCommand:
    """A command after the guard.

    Attributes:
        q: desired positions in [rad], shape (n,).
        qd: desired velocities in [rad/s], shape (n,).
        activated: the guard kinds that changed something this cycle (see GUARD_KINDS).
    """

    q: np.ndarray
    qd: np.ndarray
    activated: tuple[str, ...]


class CommandGuard:
    r"""Clamp a joint command into what the robot may safely be sent, and count each clamp.

    In order, on each joint:

    1. non-finite q* or qd*: the previous command is held (qd* = 0);
    2. :math:`|\dot q^*| \leq \dot q_{max}`;
    3. leash: :math:`|q^* - q_{meas}| \leq` ``leash`` (a reference integrated from itself
       cannot run away from the measured joint; it is pulled back at most one step a cycle);
    4. step: :math:`|q^*_k - q^*_{k-1}| \leq \dot q_{max}\,dt` (no jump, also after a hold or a
       resynchronisation: the next commands ramp);
    5. position: :math:`q_{min} \leq q^* \leq q_{max}`, qd* zeroed where it points out.

    Stage 5 keeps stage 4's bound because the previous command is inside the limits, so the
    result always satisfies 2, 4 and 5; 3 holds once the ramp has caught up. Where a stage
    moved q*, qd* becomes the rate actually commanded, (q*_k - q*_{k-1}) / dt, clamped by 2.

    Args:
        q_min: lower position limits in [rad], shape (n,).
        q_max: upper position limits in [rad], shape (n,).
        v_max: velocity limits in [rad/s], shape (n,), > 0.
        dt: control period in [s], > 0.
        leash: largest distance of q* from the measured position in [rad], > 0.
    """

    def __init__(self, q_min, q_max, v_max, dt: float, leash: float = 0.2):
        self.q_min, self.q_max = np.asarray(q_min, float).copy(), np.asarray(q_max, float).copy()
        self.v_max = np.asarray(v_max, float).copy()
        n = self.q_min.size
        if self.q_max.shape != (n,) or self.v_max.shape != (n,) or np.any(self.q_max < self.q_min):
            raise ConfigurationError("guard", "limits of inconsistent sizes or q_max < q_min")
        if not np.all(np.isfinite(self.v_max) & (self.v_max > 0)):
            raise ConfigurationError("guard.velocity_limits", "every joint needs a velocity "
                                     "limit > 0 [rad/s] (the URDF's, or guard.velocity_limit)")
        if not (np.isfinite(dt) and dt > 0):
            raise ConfigurationError("dt", f"must be > 0 [s], got {dt}")
        if not (np.isfinite(leash) and leash > 0):
            raise ConfigurationError("guard.leash", f"must be > 0 [rad], got {leash}")
        self.dt, self.leash = float(dt), float(leash)
        self.max_step = self.v_max * self.dt
        self.counts = dict.fromkeys(GUARD_KINDS, 0)
        self.previous: np.ndarray | None = None

    def reset(self, q_sent: np.ndarray | None) -> None:
        """The command last sent to the robot (None: the next one is taken as it comes)."""
        self.previous = None if q_sent is None else np.clip(
            np.asarray(q_sent, float), self.q_min, self.q_max)

    def apply(self, q: np.ndarray, qd: np.ndarray, q_measured: np.ndarray) -> GuardedCommand:
        """The guarded command (see the class); it becomes the previous command."""
        q, qd = np.array(q, dtype=float), np.array(qd, dtype=float)
        prev = self.previous
        if prev is None:  # first command: measured posture as the reference for the step
            prev = np.clip(np.asarray(q_measured, float), self.q_min, self.q_max)
        activated = []
        # a NaN or Inf makes the sum non-finite (as may an overflow: then the full test)
        if not math.isfinite(q.sum() + qd.sum()):
            bad = ~(np.isfinite(q) & np.isfinite(qd))
            if bad.any():
                q[bad], qd[bad] = prev[bad], 0.0
                activated.append("non_finite")
        moved = None
        if (np.abs(qd) > self.v_max).any():
            np.clip(qd, -self.v_max, self.v_max, out=qd)
            activated.append("velocity")
        for kind, centre, half in (("leash", q_measured, self.leash),
                                   ("step", prev, self.max_step)):
            out = np.abs(q - centre) > half
            if out.any():
                np.clip(q, centre - half, centre + half, out=q)
                moved = out if moved is None else moved | out
                activated.append(kind)
        if moved is not None:
            qd[moved] = np.clip((q[moved] - prev[moved]) / self.dt, -self.v_max[moved],
                                self.v_max[moved])
        low, high = q < self.q_min, q > self.q_max
        if low.any() or high.any():
            np.clip(q, self.q_min, self.q_max, out=q)
            qd[low] = np.maximum(qd[low], 0.0)
            qd[high] = np.minimum(qd[high], 0.0)
            activated.append("position")
        for kind in activated:
            self.counts[kind] += 1
        self.previous = q.copy()
        return GuardedCommand(q, qd, tuple(activated))
