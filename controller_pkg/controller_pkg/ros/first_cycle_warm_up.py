"""The first control cycle's one-time costs, paid at start-up instead of inside the loop.

A node's first cycle builds what the later ones reuse: the /controller/constraints CDR template
(its fields located by probing rclpy's serializer, about 20 ms:
:mod:`controller_pkg.ros.typed_field_template`), the markers' and the link poses' buffers, and
the first calls of Pinocchio, numpy and the solver. In a real-time IV-A run that first cycle
took 51 ms and the states queued behind it missed their deadlines (24 of the run's 28 misses,
1.5 % of the run), because the simulator starts paused and its first state is the scenario's.
So the node runs one step on the robot's reference posture at start, builds every per-cycle
message from it without publishing, and resets the controller. A task without a set-point
takes the state of its first reset as its target (``Task.reset``): the tasks' attributes are
put back as they were, so the first real state is handled exactly as without the warm-up
(commands bit-identical, tested). The library's counters are not reset (they count over
restarts): whatever the warm-up step counted (a relaxation, an outlier) is returned, for the
node to log, so a count at start is never unexplained.
"""

from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from controller_pkg.controller import Controller, StepResult

#: An upright, still IMU sample (quaternion xyzw, gyro in [rad/s]).
IDENTITY_IMU = (np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(3))


class WarmUp(NamedTuple):
    """What the warm-up did: ``failed`` "" or why; ``counted`` the counters it moved, by name."""

    failed: str
    counted: dict[str, int]


def warm_up(controller: Controller,
            builders: Sequence[Callable[[StepResult], object]]) -> WarmUp:
    """One step on the reference posture, each message built from it, then a reset.

    Args:
        controller: the node's controller (reset on return, whatever happened).
        builders: the cycle's message builders, each called with the step's result (their
            output is dropped: nothing is published).

    Returns:
        what failed ("" when done; the first real cycle then pays the cost) and what the
        step counted.
    """
    before = controller.counters()
    failed = _step_and_build(controller, builders)
    after = controller.counters()
    return WarmUp(failed, {k: v - before.get(k, 0) for k, v in after.items()
                           if v != before.get(k, 0)})


def _step_and_build(controller, builders) -> str:
    robot = controller.robot
    joints = robot.q_reference[robot.model.nq - len(robot.joint_names):]
    tasks = [(task, dict(vars(task))) for task in controller.builder.tasks]
    try:
        result = controller.step(0.0, joints.copy(), IDENTITY_IMU)
        for build in builders:
            build(result)
    except Exception as exc:  # noqa: BLE001 - a warm-up never stops a node from starting
        return f"{type(exc).__name__}: {exc}"
    finally:
        controller.reset()
        for task, attributes in tasks:
            vars(task).clear()
            vars(task).update(attributes)
    return ""
