r"""Did the robot fall? From the ground truth of the floating base only.

A run is a fall when, after control started, the base dropped or tilted more than a threshold
from where it was at the start:

.. math:: z_0 - \min_t z(t) > \Delta z_{max} \quad\text{or}\quad
          \max_t \angle(R_0 e_z, R(t) e_z) > \theta_{max}

Tilt is measured against the base's own start orientation, so a robot whose base is not level
when it stands (a pelvis pitched forward) is not counted as tilted.
"""

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from controller_pkg.analysis.ground_truth import GroundTruth

#: Default thresholds: a base drop of 5 cm, a tilt of 10 degrees.
MAX_DROP = 0.05
MAX_TILT = np.deg2rad(10.0)


@dataclass(frozen=True)
class FallCheck:
    """How far the base went from its start pose.

    Attributes:
        max_drop: largest fall of the base height below its start in [m] (>= 0).
        max_tilt: largest angle between the base's z axis and its start direction in [rad].
        fell: ``max_drop > drop_limit`` or ``max_tilt > tilt_limit``.
    """

    max_drop: float
    max_tilt: float
    fell: bool


def check_fall(truth: GroundTruth, t_start: float = 0.0, drop_limit: float = MAX_DROP,
               tilt_limit: float = MAX_TILT) -> FallCheck:
    """The fall check of the samples at or after ``t_start`` [s] (control start).

    Args:
        truth: the run's ground truth.
        t_start: sim time of the start pose in [s] (state 0).
        drop_limit: base drop that is a fall in [m].
        tilt_limit: base tilt that is a fall in [rad].
    """
    q = truth.q[truth.t >= t_start]
    if q.shape[0] == 0:
        return FallCheck(0.0, 0.0, False)
    up = np.array([pin.Quaternion(*x[[6, 3, 4, 5]]).toRotationMatrix()[:, 2] for x in q])
    drop = float(max(q[0, 2] - q[:, 2].min(), 0.0))
    tilt = float(np.arccos(np.clip(up @ up[0], -1.0, 1.0)).max())
    return FallCheck(drop, tilt, bool(drop > drop_limit or tilt > tilt_limit))
