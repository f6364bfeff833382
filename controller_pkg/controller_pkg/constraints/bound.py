"""Bounds of constraint rows: constant, or moving towards a target at a given rate."""

import numpy as np

from controller_pkg.errors import ConstraintDefinitionError


class Bound:
    r"""Per-row bound b(t) with its rate and second derivative.

    A bound is constant until :meth:`set` moves it: at once (``rate = 0``) or as a ramp at
    ``rate`` [unit/s] towards the new value. Ramps give ``bdd = 0`` (the kink is a step in bd).

    Args:
        values: initial bound of each row, shape (m,) or a scalar for one row.
        name: constraint name, for error messages.
        limits: (low, high) a bound set at run time must lie in, in the geometry's unit
            (a bound of 1e6 is a mistake, and an unsolvable QP).
    """

    def __init__(self, values, name: str = "bound", limits=(-np.inf, np.inf)):
        values = np.atleast_1d(np.asarray(values, dtype=float)).copy()
        if values.ndim != 1 or values.size == 0 or not np.all(np.isfinite(values)):
            raise ConstraintDefinitionError(name, f"bound must be finite numbers, got {values}")
        self.name = name
        self.limits = (float(limits[0]), float(limits[1]))
        self._start = values
        self._target = values.copy()
        self._rate = np.zeros_like(values)
        self._t0 = np.zeros_like(values)
        self._moving = False  # any ramp set: constant bounds skip the ramp arithmetic
        # what value() and rate() return while nothing moves: read-only, so that every cycle
        # can share them (a set() makes new ones; the rows of earlier cycles keep theirs)
        self._held = self._read_only(self._target)
        self._no_rate = self._read_only(self._rate)
        #: the geometry's check of a whole set of targets (None: any in ``limits``): returns
        #: what is wrong with them, or None
        self.check = None

    @property
    def size(self) -> int:
        """Number of rows."""
        return self._start.size

    def set(self, value: float, rate: float, t: float, row: int = -1) -> None:
        """Move the bound of ``row`` (or every row when -1) to ``value``, at ``rate`` [unit/s]."""
        if not np.isfinite(value) or not np.isfinite(rate) or rate < 0.0:
            raise ConstraintDefinitionError(
                self.name, f"bound {value} and rate {rate} must be finite, rate >= 0"
            )
        low, high = self.limits
        if not low <= value <= high:
            raise ConstraintDefinitionError(
                self.name, f"bound {value} outside the sane range [{low:g}, {high:g}] of this "
                "geometry")
        if row != -1 and not 0 <= row < self.size:
            raise ConstraintDefinitionError(
                self.name, f"row {row} out of range [0, {self.size - 1}] (or -1 for all)"
            )
        rows = slice(None) if row == -1 else slice(row, row + 1)
        if self.check is not None:
            targets = self._target.copy()
            targets[rows] = value
            problem = self.check(targets)
            if problem is not None:
                raise ConstraintDefinitionError(self.name, f"bound {value} of row {row}: "
                                                f"{problem}")
        current = self.value(t)
        self._start[rows] = current[rows]
        self._target[rows] = value
        self._rate[rows] = rate
        self._t0[rows] = t
        self._moving = bool(np.any(self._rate > 0.0))
        self._held = self._read_only(self._target)

    @staticmethod
    def _read_only(values: np.ndarray) -> np.ndarray:
        out = values.copy()
        out.flags.writeable = False
        return out

    def value(self, t: float) -> np.ndarray:
        """b(t), shape (m,) (read-only while the bound is constant)."""
        if not self._moving:
            return self._held
        step = self._rate == 0.0
        out = np.where(step, self._target, self._start)
        moving = ~step
        if np.any(moving):
            delta = self._target[moving] - self._start[moving]
            travel = np.minimum(np.abs(delta), self._rate[moving] * (t - self._t0[moving]))
            out[moving] = self._start[moving] + np.sign(delta) * np.maximum(travel, 0.0)
        return out

    def rate(self, t: float) -> np.ndarray:
        """bd(t), shape (m,): the ramp rate while moving, 0 otherwise (read-only then)."""
        if not self._moving:
            return self._no_rate
        out = np.zeros(self.size)
        moving = self._rate > 0.0
        if np.any(moving):
            delta = self._target[moving] - self._start[moving]
            elapsed = t - self._t0[moving]
            # a ramp set to start later has not started yet: value() holds, so the rate is 0
            done = (self._rate[moving] * elapsed >= np.abs(delta)) | (elapsed < 0.0)
            out[moving] = np.where(done, 0.0, np.sign(delta) * self._rate[moving])
        return out
