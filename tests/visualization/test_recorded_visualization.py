"""A short closed-loop run recorded to MCAP: /tf of both robots, /robot_description and
/controller/markers are in the bag and decode in rosbags and in the mcap readers."""

import re
from pathlib import Path
from urllib.parse import urlparse

import numpy as np
import pytest
from closed_loop.harness import ClosedLoop
from rclpy.parameter import Parameter
from rosbags.highlevel import AnyReader
from rosutil import spin_until

from controller_pkg.ros.mcap_recorder import McapRecorder

DURATION = 1.0  # sim seconds of control
CONTROLLER = {
    "tf": {"rate": 50.0},
    "markers": {"rate": 10.0},
    "constraints": {
        "elbows": {"type": "distance", "pairs": ["WAIST_R_S", "R_ELBOW_P_S"],
                   "delta_min": [0.05],
                   "formulation": {"type": "adaptive_gains", "h_d": 0.04}},
        "r_arm_limits": {"type": "joint_position", "joints": ["R_ELBOW_P", "R_SHOULDER_P"],
                         "formulation": {"type": "adaptive_gains", "h_d": 0.1}},
    },
}
EXPECTED = ["/tf:tf2_msgs/msg/TFMessage",
            "/controller/markers:visualization_msgs/msg/MarkerArray",
            "/sim/ground_truth/base:nav_msgs/msg/Odometry"]


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """Record DURATION s of the closed loop; the recorder starts first, as run_scenario's."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    folder = tmp_path_factory.mktemp("viz") / "bag"
    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    try:
        recorder = McapRecorder(context=context, parameter_overrides=[
            Parameter("output", value=str(folder)), Parameter("discovery_period", value=0.1),
            Parameter("stats_period", value=0.0), Parameter("expected_topics", value=EXPECTED),
            Parameter("topic_regex", value="^/robot_description$")])
        executor.add_node(recorder)
        loop = ClosedLoop(context, executor, controller_params=CONTROLLER)
        assert loop.run_for(DURATION)
        assert spin_until(executor, lambda: "/robot_description" in recorder.subscribed_topics()
                          and recorder.stats().received_by_topic.get("/robot_description"),
                          timeout=10.0), recorder.stats()
        for _ in range(20):
            executor.spin_once(timeout_sec=0.01)
        recorder.close()
    finally:
        for node in list(executor.get_nodes()):
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
        context.try_shutdown()
    return folder


def _rosbags_messages(bag):
    out = {}
    with AnyReader([bag]) as reader:
        for conn, _t, raw in reader.messages():
            out.setdefault(conn.topic, []).append(reader.deserialize(raw, conn.msgtype))
        types = {c.topic: c.msgtype for c in reader.connections}
        digests = {c.topic: c.digest for c in reader.connections}
    return out, types, digests


def test_tf_of_both_robots_decodes_in_rosbags(bag):
    msgs, types, digests = _rosbags_messages(bag)
    assert types["/tf"] == "tf2_msgs/msg/TFMessage"
    assert digests["/tf"] == \
        "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087"
    true, estimated = [], []
    for m in msgs["/tf"]:
        children = [t.child_frame_id for t in m.transforms]
        assert {t.header.frame_id for t in m.transforms} == {"world"}
        (estimated if children[0].startswith("estimated/") else true).append(m)
    # 60 links each; about 50 Hz of sim time over the run (plus the settle-time states)
    assert all(len(m.transforms) == 60 for m in true + estimated)
    assert len(estimated) == pytest.approx(50 * DURATION, abs=3)
    assert len(true) >= 50 * DURATION - 3
    # The two robots overlay: the estimated base is within a few cm of the true one.
    truth = {(t.header.stamp.sec, t.header.stamp.nanosec): t for m in true
             for t in m.transforms if t.child_frame_id == "base_link"}
    errors = []
    for m in estimated:
        est = next(t for t in m.transforms if t.child_frame_id == "estimated/base_link")
        key = (est.header.stamp.sec, est.header.stamp.nanosec)
        if key in truth:
            a, b = est.transform.translation, truth[key].transform.translation
            errors.append(np.linalg.norm([a.x - b.x, a.y - b.y, a.z - b.z]))
    assert len(errors) >= 40
    assert max(errors) < 0.03
    # world -> base_link is the ground-truth base of the same stamp, exactly
    odom = {(o.header.stamp.sec, o.header.stamp.nanosec): o.pose.pose.position
            for o in msgs["/sim/ground_truth/base"]}
    shared = [k for k in truth if k in odom]
    assert shared
    for k in shared:
        p, t = odom[k], truth[k].transform.translation
        assert (p.x, p.y, p.z) == (t.x, t.y, t.z)


def test_robot_description_is_the_urdf_with_resolvable_meshes(bag):
    msgs, types, _ = _rosbags_messages(bag)
    assert types["/robot_description"] == "std_msgs/msg/String"
    (description,) = msgs["/robot_description"]
    urdf = description.data
    assert "<robot" in urdf and 'link name="base_link"' in urdf
    meshes = re.findall(r'filename="([^"]+)"', urdf)
    assert meshes
    for uri in meshes:
        assert uri.startswith("file:///"), uri
        assert Path(urlparse(uri).path).is_file(), uri


def test_markers_decode_and_show_the_configured_constraints(bag):
    msgs, types, _ = _rosbags_messages(bag)
    assert types["/controller/markers"] == "visualization_msgs/msg/MarkerArray"
    arrays = msgs["/controller/markers"]
    assert len(arrays) == pytest.approx(10 * DURATION, abs=2)
    last = arrays[-1]
    spaces = {m.ns for m in last.markers}
    assert {"elbows", "r_arm_limits", "com", "support_polygon"} <= spaces
    segment = next(m for m in last.markers if m.ns == "elbows" and m.type == 5)  # LINE_LIST
    assert len(segment.points) == 2 and len(segment.colors) == 2
    p1, p2 = (np.array([p.x, p.y, p.z]) for p in segment.points)
    # the witness points are on the chest and the elbow: a few cm apart, near the robot
    assert 0.0 < np.linalg.norm(p2 - p1) < 0.5
    assert 0.3 < p1[2] < 1.5
    limits = next(m for m in last.markers if m.ns == "r_arm_limits")
    assert len(limits.points) == 2 and len(limits.colors) == 2


def test_mcap_readers_decode_the_viewer_topics(bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    seen = {}
    with (bag / "bag_0.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, _m, msg in reader.iter_decoded_messages(
                topics=["/tf", "/robot_description", "/controller/markers"]):
            assert schema.encoding == "ros2msg"
            seen.setdefault(channel.topic, []).append(msg)
    assert set(seen) == {"/tf", "/robot_description", "/controller/markers"}
    assert len(seen["/tf"][0].transforms) == 60
    assert seen["/robot_description"][0].data.startswith("<")
    assert seen["/controller/markers"][-1].markers
