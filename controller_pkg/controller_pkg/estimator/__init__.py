r"""State estimation: encoders and IMU in, the floating-base state (q, v) out.

.. math:: (q_j, \; q_{\mathrm{IMU}}, \; \omega_{\mathrm{IMU}}) \;\mapsto\;
    \hat q = [p_b, \, Q_b, \, q_j], \quad v = [\nu_b, \, \dot q_j]
"""

from controller_pkg.estimator.estimator import (
    EstimatedState,
    ImuReading,
    StateEstimator,
    checked_vector,
)
from controller_pkg.estimator.joint_velocity_filter import JointVelocityFilter
from controller_pkg.estimator.kinematic_inertial_estimator import (
    BASE_VELOCITY_SOURCES,
    YAW_SOURCES,
    Anchor,
    KinematicInertialEstimator,
)

__all__ = [
    "BASE_VELOCITY_SOURCES",
    "YAW_SOURCES",
    "Anchor",
    "EstimatedState",
    "ImuReading",
    "JointVelocityFilter",
    "KinematicInertialEstimator",
    "StateEstimator",
    "checked_vector",
]
