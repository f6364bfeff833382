"""The interfaces a viewer reads: tf2_msgs as upstream's, /tf bytes, /robot_description."""

import json
import os
import re
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from rosbags.typesys import Stores, get_typestore

from controller_pkg.recording import MessageDefinitionSource
from controller_pkg.robot_model import RobotModel
from controller_pkg.ros.tf_serializer import TfSerializer
from controller_pkg.visualization import robot_description
from tf2_msgs.msg import TFMessage

#: RIHS01 hash of upstream's tf2_msgs/msg/TFMessage (ROS 2 Jazzy, ros2/geometry2), as listed
#: e.g. in CARLA's ROS 2 type table (carla-simulator/carla, LibCarla/source/carla/ros2,
#: ``CdrTopicInfo<msg::TFMessage>``) and in zenoh ROS 2 key expressions
#: (``tf2_msgs::msg::dds_::TFMessage_/RIHS01_e369...``); rosbags computes it from its own
#: Jazzy type store (checked below).
UPSTREAM_TFMESSAGE_HASH = \
    "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"


def _share(package: str) -> Path:
    for prefix in os.environ["AMENT_PREFIX_PATH"].split(os.pathsep):
        path = Path(prefix) / "share" / package
        if path.is_dir():
            return path
    raise AssertionError(f"{package} not in AMENT_PREFIX_PATH")


def test_tfmessage_hash_is_upstreams():
    generated = json.loads((_share("tf2_msgs") / "msg" / "TFMessage.json").read_text())
    ours = generated["type_hashes"][0]
    assert ours["type_name"] == "tf2_msgs/msg/TFMessage"
    assert ours["hash_string"] == UPSTREAM_TFMESSAGE_HASH
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01("tf2_msgs/msg/TFMessage") == \
        UPSTREAM_TFMESSAGE_HASH
    assert MessageDefinitionSource().type_hash("tf2_msgs/msg/TFMessage") == \
        UPSTREAM_TFMESSAGE_HASH


def test_tfmessage_definition_is_upstreams():
    text = (_share("tf2_msgs") / "msg" / "TFMessage.msg").read_text()
    assert text == "geometry_msgs/TransformStamped[] transforms\n"
    schema = MessageDefinitionSource().get("tf2_msgs/msg/TFMessage").text
    assert "MSG: geometry_msgs/TransformStamped\n" in schema


def test_marker_array_comes_from_the_wheels_with_its_hash():
    # visualization_msgs is a PyPI wheel: only checked to be there and hashed as upstream.
    assert get_typestore(Stores.ROS2_JAZZY).hash_rihs01(
        "visualization_msgs/msg/MarkerArray") == \
        MessageDefinitionSource().type_hash("visualization_msgs/msg/MarkerArray")


def test_tf_bytes_decode_to_the_poses_given():
    rng = np.random.default_rng(3)
    children = [f"estimated/link{i}" for i in range(7)]
    ser = TfSerializer("world", children)
    p, q = rng.standard_normal((7, 3)), rng.standard_normal((7, 4))
    for sec, nanosec in ((12, 345), (2**31 - 1, 999_999_999)):
        msg = deserialize_message(ser.serialize(sec, nanosec, p, q), TFMessage)
        assert [t.child_frame_id for t in msg.transforms] == children
        for k, t in enumerate(msg.transforms):
            assert (t.header.frame_id, t.header.stamp.sec, t.header.stamp.nanosec) == \
                ("world", sec, nanosec)
            tr, r = t.transform.translation, t.transform.rotation
            assert [tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w] == [*p[k], *q[k]]
    with pytest.raises(ValueError, match="7 frames"):
        ser.serialize(0, 0, p[:3], q[:3])


def test_robot_description_meshes_are_absolute_files():
    robot = RobotModel.jvrc1()
    original = open(robot.urdf_path).read()
    text = robot_description(robot.urdf_path, robot.package_dirs)
    uris = re.findall(r'filename="([^"]+)"', text)
    assert len(uris) == len(re.findall(r'filename="([^"]+)"', original)) > 30
    for uri in uris:
        assert uri.startswith("file:///") and Path(urlparse(uri).path).is_file(), uri
    # nothing but the mesh paths changed
    assert re.sub(r'filename="[^"]+"', "", text) == re.sub(r'filename="[^"]+"', "", original)
