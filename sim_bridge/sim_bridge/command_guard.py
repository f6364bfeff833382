r"""What the simulated servo drivers check before they take a joint command.

A command names joints (all of them or a subset, in any order) and gives q* and optionally qd*
for them. It is rejected as a whole (the last valid command is held) when it is malformed (no
names, an unknown or repeated name, a length that does not match the names, a NaN or Inf) or
when it asks a joint to be more than the tolerance :math:`s` from where the joint is
(``far_from_measured``, both taken inside the URDF limits). Everything else is clamped joint by
joint, counted and reported, as a servo driver limits its set-point:

.. math::
    \dot q^*_j \leftarrow \mathrm{clip}(\dot q^*_j,\ \pm\dot q_{max,j}), \qquad
    q^*_j \leftarrow \mathrm{clip}\big(\mathrm{clip}(q^*_j,\ a_j \pm \dot q_{max,j} T),\
    q_{min,j},\ q_{max,j}\big)

with :math:`a_j` the target applied at the start of the control period :math:`T` and the URDF
limits (the position limit wins). The rate limit is taken from the last *applied* target, not
from the measured position: whatever sequence of commands arrives, from however many
publishers, a joint's target moves at most :math:`\dot q_{max} T` per period (a clamp around
the measured position let a stream of far commands ratchet the robot over, 0.1 rad a period).
The tolerance is larger than the controller's own leash (0.2 rad), so its commands are never
refused: a refused command is another publisher's, or a controller gone wrong.
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controller_pkg.value_checks import check_number
from sim_bridge.errors import CommandRejected, SimulatorConfigurationError

#: Classes of whole-command rejections, as counted and reported.
REJECTION_KINDS = ("no_names", "unknown_name", "repeated_name", "length", "non_finite",
                   "far_from_measured")

#: Classes of per-joint clamps, as counted and reported.
CLAMP_KINDS = ("position_limit", "velocity_limit", "rate_limit")

#: Relative slack of the rate limit: a command that steps exactly v_max T (the controller's own
#: guard allows it) is not clamped by a rounding error.
_RATE_SLACK = 1e-9

#: Name lists remembered by :meth:`CommandGuard.index` (a controller sends one or two).
_INDEX_CACHE_SIZE = 64


@dataclass(frozen=True)
class GuardedCommand:
    """A command as the guard let it through.

    Attributes:
        index: model indices of the joints commanded, shape (m,); None: all joints, model order.
        position: q* of those joints after clamping in [rad], shape (m,).
        velocity: qd* of those joints after clamping in [rad/s], shape (m,).
        clamped: the clamp kinds that changed the command (empty: taken as sent).
        detail: the largest change, as text naming the joint ("" when nothing was clamped).
    """

    index: np.ndarray | None
    position: np.ndarray
    velocity: np.ndarray
    clamped: tuple[str, ...]
    detail: str


class CommandGuard:
    """Validation and clamping of joint commands against the joints' limits and state.

    Args:
        joint_names: joint names in the model order, shape (n,).
        q_min: lower position limits in [rad], shape (n,) (-inf: none).
        q_max: upper position limits in [rad], shape (n,) (+inf: none).
        v_max: velocity limits in [rad/s], shape (n,) (0 or inf: none).
        period: control period T in [s], > 0: the rate limit is v_max T per period.
        tolerance: largest |q* - q_measured| per joint in [rad] (0: none); a command beyond it
            is rejected.

    Attributes:
        rejected: whole-command rejections by kind (``REJECTION_KINDS``).
        clamped: commands changed by each clamp kind (``CLAMP_KINDS``); a command clamped on
            several joints by one kind counts once for it.
        last_rejection: reason of the last rejection.
        last_clamp: detail of the last clamp.
    """

    def __init__(self, joint_names: Sequence[str], q_min: np.ndarray, q_max: np.ndarray,
                 v_max: np.ndarray, period: float, tolerance: float):
        self.joint_names = tuple(joint_names)
        self.n = len(self.joint_names)
        self._position = {name: i for i, name in enumerate(self.joint_names)}
        self.q_min = np.asarray(q_min, dtype=float).copy()
        self.q_max = np.asarray(q_max, dtype=float).copy()
        v = np.asarray(v_max, dtype=float)
        self.v_max = np.where((v > 0) & np.isfinite(v), v, np.inf)
        check_number(period, "period", low=0.0, low_open=True, error=SimulatorConfigurationError)
        check_number(tolerance, "command.tolerance", low=0.0, error=SimulatorConfigurationError)
        self.rate_step = self.v_max * float(period) * (1.0 + _RATE_SLACK)
        self.tolerance = float(tolerance)
        self.rejected = dict.fromkeys(REJECTION_KINDS, 0)
        self.clamped = dict.fromkeys(CLAMP_KINDS, 0)
        self.last_rejection = ""
        self.last_clamp = ""
        self._cache: dict[tuple[str, ...], np.ndarray | None] = {self.joint_names: None}

    # ------------------------------------------------------------------ names
    def index(self, names: Sequence[str]) -> np.ndarray | None:
        """Model indices of ``names`` (None when they are all joints in model order).

        Raises:
            CommandRejected: no names, an unknown or a repeated name (counted).
        """
        key = tuple(names)
        if key in self._cache:
            return self._cache[key]
        if not key:
            raise self._reject("no_names", "no joint names (commands are matched by name)")
        try:
            idx = np.fromiter((self._position[nm] for nm in key), dtype=int, count=len(key))
        except KeyError as exc:
            raise self._reject("unknown_name", f"unknown joint name '{exc.args[0]}'") from None
        if len(set(idx.tolist())) != len(idx):
            raise self._reject("repeated_name", "repeated joint names")
        if len(self._cache) < _INDEX_CACHE_SIZE:
            self._cache[key] = idx
        return idx

    # ------------------------------------------------------------------ values
    def check(self, position, velocity, index: np.ndarray | None, measured: np.ndarray,
              applied: np.ndarray) -> GuardedCommand:
        """Validate one command and clamp it.

        Args:
            position: q* in [rad] for the joints of ``index``, shape (m,).
            velocity: qd* in [rad/s], shape (m,), or None / empty for 0.
            index: model indices (from :meth:`index`); None: all joints in model order.
            measured: measured position of every joint in [rad], shape (n,).
            applied: target of every joint applied at the start of this period in [rad],
                shape (n,): the rate limit's origin.

        Returns:
            The command as it may be applied.

        Raises:
            CommandRejected: wrong lengths, a non-finite value, or a joint asked to be more
                than the tolerance from where it is (counted).
        """
        count = self.n if index is None else len(index)
        position = np.asarray(position, dtype=float)
        if position.shape != (count,):
            raise self._reject("length", f"position has {position.size} values for {count} "
                                         "joints")
        if velocity is None or len(velocity) == 0:
            velocity = np.zeros(count)
        else:
            velocity = np.asarray(velocity, dtype=float)
            if velocity.shape != (count,):
                raise self._reject("length", f"velocity has {velocity.size} values for "
                                             f"{count} joints (give none or one per name)")
        for values, what in ((position, "position"), (velocity, "velocity")):
            finite = np.isfinite(values)
            if not finite.all():
                bad = int(np.flatnonzero(~finite)[0])
                raise self._reject("non_finite", f"non-finite {what} for joint "
                                                 f"'{self._name(bad, index)}'")
        sel = slice(None) if index is None else index
        q_min, q_max, v_max = self.q_min[sel], self.q_max[sel], self.v_max[sel]
        # np.minimum/np.maximum: several times cheaper than np.clip on 32 values
        q = np.minimum(np.maximum(position, q_min), q_max)
        if self.tolerance > 0:
            # both inside the limits: a joint pushed past its limit may be commanded back to it
            where = np.minimum(np.maximum(measured[sel], q_min), q_max)
            far = np.abs(q - where) > self.tolerance
            if far.any():
                j = int(np.argmax(np.abs(q - where)))
                raise self._reject("far_from_measured", (
                    f"joint '{self._name(j, index)}' q* {position[j]:.4g} rad is "
                    f"{abs(q[j] - where[j]):.4g} rad from its measured position "
                    f"{measured[sel][j]:.4g} (tolerance {self.tolerance:g} rad)"))
        clamped, details = [], []
        qd = np.maximum(np.minimum(velocity, v_max), -v_max)
        if (qd != velocity).any():
            clamped.append("velocity_limit")
            details.append(self._largest(velocity, qd, index, "qd*", "rad/s",
                                         "velocity limit"))
        if (q != position).any():
            clamped.append("position_limit")
            details.append(self._largest(position, q, index, "q*", "rad", "position limit"))
        origin, rate = applied[sel], self.rate_step[sel]
        limited = np.minimum(np.maximum(q, origin - rate), origin + rate)
        limited = np.minimum(np.maximum(limited, q_min), q_max)  # the limit wins
        if (limited != q).any():
            clamped.append("rate_limit")
            details.append(self._largest(q, limited, index, "q*", "rad",
                                         "more than v_max T from the applied target"))
            q = limited
        for kind in clamped:
            self.clamped[kind] += 1
        detail = "; ".join(details)
        if clamped:
            self.last_clamp = detail
        return GuardedCommand(index=index, position=q, velocity=qd, clamped=tuple(clamped),
                              detail=detail)

    # ------------------------------------------------------------------ helpers
    def total_rejected(self) -> int:
        """Whole-command rejections of every kind."""
        return sum(self.rejected.values())

    def _reject(self, kind: str, reason: str) -> CommandRejected:
        self.rejected[kind] += 1
        self.last_rejection = reason
        return CommandRejected(reason, kind)

    def _name(self, i: int, index: np.ndarray | None) -> str:
        return self.joint_names[i if index is None else int(index[i])]

    def _largest(self, before, after, index, what, unit, why) -> str:
        i = int(np.argmax(np.abs(before - after)))
        return (f"joint '{self._name(i, index)}' {what} {before[i]:.4g} -> {after[i]:.4g} "
                f"{unit} ({why})")
