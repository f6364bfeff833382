r"""Tasks: set-point objectives, each a weighted least-squares term of the QP cost.

.. math:: \min_{\dot v} \tfrac12 \sum_k \| J_k \dot v + \dot J_k v - u_k \|^2_{W_k},
    \qquad u_k = -P_k e_k - D_k \dot e_k
"""

from controller_pkg.tasks.com_task import ComTask
from controller_pkg.tasks.frame_orientation_task import FrameOrientationTask
from controller_pkg.tasks.frame_position_task import FramePositionTask
from controller_pkg.tasks.posture_task import JVRC1_POSTURE_WEIGHTS, PostureTask, joint_weights
from controller_pkg.tasks.task import Task, TaskTerms

#: Task types by configuration name.
TASK_TYPES = {
    cls.task_name: cls
    for cls in (PostureTask, FramePositionTask, FrameOrientationTask, ComTask)
}

__all__ = [
    "JVRC1_POSTURE_WEIGHTS",
    "TASK_TYPES",
    "ComTask",
    "FrameOrientationTask",
    "FramePositionTask",
    "PostureTask",
    "Task",
    "TaskTerms",
    "joint_weights",
]
