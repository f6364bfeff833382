"""/tf of a robot's links and /controller/markers, published at their own (lower) rates.

Used by the controller (its estimated state, links under a prefix such as ``estimated/``) and
by the simulator (the true state). Everything here runs after the cycle's command is out;
the decimation is on the stamps (:class:`~controller_pkg.visualization.RateDecimator`).
"""

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from controller_pkg.ros.marker_messages import marker_array
from controller_pkg.ros.tf_serializer import TfSerializer
from controller_pkg.visualization import LinkPoses, RateDecimator, robot_description
from tf2_msgs.msg import TFMessage

#: Frame of every pose and marker.
WORLD = "world"
#: Default prefix of the controller's estimated links (the simulator's true links have none),
#: so that a viewer overlays the two robots (docs/foxglove_layout.json).
ESTIMATED_PREFIX = "estimated/"
#: /robot_description is latched: a viewer or recorder that joins later still gets it.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class LinkTfPublisher:
    """Publishes ``world -> <prefix><link>`` for every link on /tf at ``rate``.

    Args:
        node: the publishing node.
        robot: the robot model.
        rate: [Hz]; 0: no publisher is created.
        prefix: prepended to the link names (e.g. ``estimated/``).
    """

    def __init__(self, node: Node, robot, rate: float, prefix: str = ""):
        self.decimator = RateDecimator(rate)
        self.links = LinkPoses(robot)
        self._pub = None
        if rate > 0:
            self._bytes = TfSerializer(WORLD, [prefix + n for n in self.links.names])
            self._pub = node.create_publisher(TFMessage, "/tf", 10)

    def due(self, t_ns: int) -> bool:
        """Whether the state stamped ``t_ns`` [ns] is published."""
        return self._pub is not None and self.decimator.due(t_ns)

    def message(self, stamp, poses) -> bytes:
        """The /tf bytes of ``poses`` (a :class:`~controller_pkg.visualization.LinkPoseArray`)."""
        return self._bytes.serialize(stamp.sec, stamp.nanosec, poses.positions,
                                     poses.orientations)

    def publish(self, stamp, poses) -> None:
        """Publish ``poses`` (see :meth:`message`)."""
        self._pub.publish(self.message(stamp, poses))


class MarkerPublisher:
    """Publishes a controller's constraint markers on /controller/markers at ``rate``.

    Args:
        node: the publishing node.
        markers: the marker builder (:class:`~controller_pkg.visualization.ConstraintMarkers`).
        rate: [Hz]; 0: no publisher is created.
    """

    def __init__(self, node: Node, markers, rate: float):
        self.decimator = RateDecimator(rate)
        self.markers = markers
        self._pub = node.create_publisher(MarkerArray, "/controller/markers", 10) \
            if rate > 0 else None

    def due(self, t_ns: int) -> bool:
        """Whether the cycle stamped ``t_ns`` [ns] publishes markers."""
        return self._pub is not None and self.decimator.due(t_ns)

    def message(self, stamp, kin, states) -> MarkerArray:
        """This cycle's markers (see ``ConstraintMarkers.build``)."""
        return marker_array(stamp, self.markers.build(kin, states), WORLD)

    def publish(self, stamp, kin, states) -> None:
        """Build this cycle's markers (:meth:`message`) and publish them."""
        self._pub.publish(self.message(stamp, kin, states))


def publish_robot_description(node: Node, robot):
    """Publish the URDF (mesh URIs made ``file://``) on /robot_description, latched, once.

    Returns:
        the publisher (keep it: it holds the latched message).
    """
    pub = node.create_publisher(String, "/robot_description", LATCHED)
    pub.publish(String(data=robot_description(robot.urdf_path, robot.package_dirs)))
    return pub
