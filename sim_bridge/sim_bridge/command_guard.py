r"""What the simulated servo drivers check before they take a joint command.

A command names joints (all of them or a subset, in any order) and gives q* and optionally qd*
for them. Only a malformed command is rejected as a whole (the last valid command is held): no
names, an unknown or repeated name, a length that does not match the names, a NaN or Inf.
Everything else is clamped joint by joint, counted and reported, never rejected:

.. math::
    \dot q^*_j \leftarrow \mathrm{clip}(\dot q^*_j,\ -\dot q_{max,j},\ \dot q_{max,j}), \qquad
    q^*_j \leftarrow \mathrm{clip}\big(\mathrm{clip}(q^*_j,\ q_j - s,\ q_j + s),\
    q_{min,j},\ q_{max,j}\big)

with :math:`q_j` the measured joint position, :math:`s` the largest step and the URDF limits
(the position limit wins over the step when the joint is outside its range). The step is taken
from where the joint *is*, not from the last accepted command: a reference that drifted away is
pulled back within ``s`` of the joint, instead of every later command being refused (which froze
the robot for the rest of a run).
"""

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sim_bridge.errors import CommandRejected

#: Classes of whole-command rejections, as counted and reported.
REJECTION_KINDS = ("no_names", "unknown_name", "repeated_name", "length", "non_finite")

#: Classes of per-joint clamps, as counted and reported.
CLAMP_KINDS = ("position_limit", "velocity_limit", "step")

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
        max_step: largest |q* - q| per joint in [rad] (0: no step clamp).

    Attributes:
        rejected: whole-command rejections by kind (``REJECTION_KINDS``).
        clamped: commands changed by each clamp kind (``CLAMP_KINDS``); a command clamped on
            several joints by one kind counts once for it.
        last_rejection: reason of the last rejection.
        last_clamp: detail of the last clamp.
    """

    def __init__(self, joint_names: Sequence[str], q_min: np.ndarray, q_max: np.ndarray,
                 v_max: np.ndarray, max_step: float):
        self.joint_names = tuple(joint_names)
        self.n = len(self.joint_names)
        self._position = {name: i for i, name in enumerate(self.joint_names)}
        self.q_min = np.asarray(q_min, dtype=float).copy()
        self.q_max = np.asarray(q_max, dtype=float).copy()
        v = np.asarray(v_max, dtype=float)
        self.v_max = np.where((v > 0) & np.isfinite(v), v, np.inf)
        if max_step < 0:
            raise ValueError(f"max_step must be >= 0, got {max_step}")
        self.max_step = float(max_step)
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
    def check(self, position, velocity, index: np.ndarray | None,
              measured: np.ndarray) -> GuardedCommand:
        """Validate one command and clamp it.

        Args:
            position: q* in [rad] for the joints of ``index``, shape (m,).
            velocity: qd* in [rad/s], shape (m,), or None / empty for 0.
            index: model indices (from :meth:`index`); None: all joints in model order.
            measured: measured position of every joint in [rad], shape (n,).

        Returns:
            The command as it may be applied.

        Raises:
            CommandRejected: wrong lengths or a non-finite value (counted).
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
        if index is None:
            q_min, q_max, v_max = self.q_min, self.q_max, self.v_max
        else:
            q_min, q_max, v_max = self.q_min[index], self.q_max[index], self.v_max[index]
        # np.minimum/np.maximum: several times cheaper than np.clip on 32 values
        clamped, details = [], []
        qd = np.maximum(np.minimum(velocity, v_max), -v_max)
        if (qd != velocity).any():
            clamped.append("velocity_limit")
            details.append(self._largest(velocity, qd, index, "qd*", "rad/s",
                                         "velocity limit"))
        q = np.minimum(np.maximum(position, q_min), q_max)
        if (q != position).any():
            clamped.append("position_limit")
            details.append(self._largest(position, q, index, "q*", "rad", "position limit"))
        if self.max_step > 0:
            q_meas = measured if index is None else measured[index]
            leashed = np.minimum(np.maximum(q, q_meas - self.max_step), q_meas + self.max_step)
            leashed = np.minimum(np.maximum(leashed, q_min), q_max)  # the limit wins
            if (leashed != q).any():
                clamped.append("step")
                details.append(self._largest(q, leashed, index, "q*", "rad",
                                             f"more than {self.max_step:g} rad from the "
                                             "measured position"))
                q = leashed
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
