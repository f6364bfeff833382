"""The library's markers (:mod:`controller_pkg.visualization`) as visualization_msgs."""

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker as MarkerMsg
from visualization_msgs.msg import MarkerArray


def _color(c) -> ColorRGBA:
    return ColorRGBA(r=float(c[0]), g=float(c[1]), b=float(c[2]), a=float(c[3]))


def marker_message(stamp, marker, frame_id: str = "world") -> MarkerMsg:
    """One visualization_msgs/Marker (action ADD, no lifetime: the next one replaces it)."""
    msg = MarkerMsg()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.ns, msg.id, msg.type = marker.namespace, int(marker.id), int(marker.kind)
    msg.action = MarkerMsg.ADD
    p, o = msg.pose.position, msg.pose.orientation
    p.x, p.y, p.z = (float(x) for x in marker.position)
    o.x, o.y, o.z, o.w = (float(x) for x in marker.orientation)
    msg.scale.x, msg.scale.y, msg.scale.z = marker.scale
    msg.color = _color(marker.color)
    msg.points = [Point(x=x, y=y, z=z) for x, y, z in marker.points.tolist()]
    msg.colors = [_color(c) for c in marker.colors.tolist()]
    return msg


def marker_array(stamp, markers, frame_id: str = "world") -> MarkerArray:
    """A MarkerArray of the library's markers, all stamped ``stamp`` in ``frame_id``."""
    return MarkerArray(markers=[marker_message(stamp, m, frame_id) for m in markers])
