"""Base of state estimators: sensor readings in, full floating-base state out."""

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from controller_pkg.errors import EstimationError
from controller_pkg.fast_init import fast_init


@fast_init
@dataclass(frozen=True)
class ImuReading:
    """One IMU sample.

    Attributes:
        quaternion_xyzw: orientation of the IMU frame in the world, unit quaternion, shape (4,).
        gyro: angular velocity of the IMU frame in its own axes in [rad/s], shape (3,).
    """

    quaternion_xyzw: np.ndarray
    gyro: np.ndarray


@fast_init
@dataclass(frozen=True)
class EstimatedState:
    """The robot's full state as estimated.

    Attributes:
        t: time of the sample in [s].
        q: configuration (Pinocchio layout), shape (nq,).
        v: velocity (base twist in the base frame, then joints), shape (nv,).
    """

    t: float
    q: np.ndarray
    v: np.ndarray


def checked_vector(value, size: int, what: str) -> np.ndarray:
    """``value`` as a finite float vector of ``size``, or EstimationError naming ``what``."""
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (size,) \
            and math.isfinite(value.sum()):
        return value  # the common case, cheaply (a NaN or Inf makes the sum non-finite)
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise EstimationError(f"{what}: not numbers ({exc})") from None
    if arr.shape != (size,):
        raise EstimationError(f"{what}: expected shape ({size},), got {arr.shape}")
    if not np.isfinite(arr).all():
        raise EstimationError(f"{what}: non-finite values at {np.flatnonzero(~np.isfinite(arr))}")
    return arr


class StateEstimator(ABC):
    """Turns encoder positions and an IMU sample into (q, v) of the floating-base model."""

    @abstractmethod
    def estimate(self, t: float, joint_positions, imu: ImuReading) -> EstimatedState:
        """Estimate the state at time ``t`` [s] from joint positions [rad] (model order)."""

    @abstractmethod
    def reset(self) -> None:
        """Forget the history (velocity filter, contact anchors)."""
