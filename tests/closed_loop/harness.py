"""Launch-less closed loop: sim_bridge and qp_controller nodes on one executor, plus an observer
of the simulator's ground truth (the only source of evaluation figures)."""

import numpy as np
import pinocchio as pin
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosutil import spin_until
from sensor_msgs.msg import JointState

from constraint_msgs.msg import ConstraintStateArray, ControllerStatus
from controller_pkg.parameter_tree import flatten
from controller_pkg.robot_model import RobotModel
from controller_pkg.ros.qp_controller import QpControllerNode
from sim_bridge.sim_bridge_node import SimBridgeNode

ROBOT = RobotModel.jvrc1()


def overrides(params: dict) -> list[Parameter]:
    """rclpy parameter overrides from a nested dict."""
    return [Parameter(name, value=value) for name, value in flatten(params).items()]


class GroundTruth(Node):
    """Records the simulator's ground truth and the controller's outputs."""

    def __init__(self, context):
        super().__init__("ground_truth_observer", context=context)
        self.base: list[Odometry] = []
        self.joints: list[JointState] = []
        self.status: list[ControllerStatus] = []
        self.constraints: list[ConstraintStateArray] = []
        self.create_subscription(Odometry, "/sim/ground_truth/base", self.base.append, 100)
        self.create_subscription(JointState, "/sim/ground_truth/joints", self.joints.append, 100)
        self.create_subscription(ControllerStatus, "/controller/status", self.status.append, 100)
        self.create_subscription(ConstraintStateArray, "/controller/constraints",
                                 self.constraints.append, 100)
        self._data = ROBOT.model.createData()
        self._order = None

    def q(self, i: int = -1) -> np.ndarray:
        """True configuration (Pinocchio layout) at ground-truth sample ``i``."""
        b, j = self.base[i].pose.pose, self.joints[i]
        if self._order is None:
            self._order = [list(j.name).index(n) for n in ROBOT.joint_names]
        q = np.empty(ROBOT.nq)
        q[0:3] = b.position.x, b.position.y, b.position.z
        q[3:7] = b.orientation.x, b.orientation.y, b.orientation.z, b.orientation.w
        q[7:] = np.asarray(j.position)[self._order]
        return q

    def joint(self, name: str, i: int = -1) -> float:
        """True position of one joint at sample ``i``."""
        j = self.joints[i]
        return j.position[list(j.name).index(name)]

    def frame(self, name: str, i: int = -1) -> np.ndarray:
        """True world position of a frame at sample ``i``."""
        pin.framesForwardKinematics(ROBOT.model, self._data, self.q(i))
        return self._data.oMf[ROBOT.frame_id(name)].translation.copy()

    def samples(self) -> int:
        """Number of complete ground-truth samples."""
        return min(len(self.base), len(self.joints))


class ClosedLoop:
    """sim_bridge + qp_controller + ground-truth observer on the test's executor."""

    def __init__(self, ros_context, executor, sim_params=None, controller_params=None):
        self.context, self.executor = ros_context, executor
        sim = {"lockstep": {"timeout": 2.0}}
        sim.update(sim_params or {})
        self.sim = SimBridgeNode(context=ros_context, parameter_overrides=overrides(sim))
        self.truth = GroundTruth(ros_context)
        executor.add_node(self.sim)
        executor.add_node(self.truth)
        # the controller is told whether the simulator waits for it (its solve budget)
        self.controller_params = {"lockstep": sim.get("mode", "lockstep") == "lockstep",
                                  **(controller_params or {})}
        self.controller = None
        self.start_controller()

    def start_controller(self):
        """Create (or re-create) the controller node."""
        self.controller = QpControllerNode(
            context=self.context, parameter_overrides=overrides(self.controller_params))
        self.executor.add_node(self.controller)
        return self.controller

    def kill_controller(self):
        """Remove and destroy the controller node, as a crash would."""
        self.executor.remove_node(self.controller)
        self.controller.destroy_node()
        self.controller = None

    def run_for(self, seconds: float, timeout: float | None = None) -> bool:
        """Spin until the simulator advanced ``seconds`` of sim time."""
        target = self.sim.steps + round(seconds * 200)
        return spin_until(self.executor, lambda: self.sim.steps >= target,
                          timeout=timeout or 20.0 + 5.0 * seconds)
