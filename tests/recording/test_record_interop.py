"""A recorded bag is read by the independent rosbags library, values and counts intact."""

import yaml
from bag_samples import TOPICS, assert_same, sample, seq_of
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosbags.highlevel import AnyReader
from rosutil import spin_until

from controller_pkg.recording import BagMetadata, BagReader
from controller_pkg.ros.mcap_recorder import McapRecorder

N = 40


def make_recorder(context, bag, **params):
    overrides = [Parameter("output", value=str(bag)), Parameter("discovery_period", value=0.1),
                 Parameter("stats_period", value=0.0)]
    overrides += [Parameter(k, value=v) for k, v in params.items()]
    return McapRecorder(context=context, parameter_overrides=overrides)


def record_samples(executor, ros_context, bag, n=N):
    """Record n samples of each topic of TOPICS; return the finished recorder."""
    recorder = make_recorder(ros_context, bag, topic_regex="^/rec/")
    talker = Node("rec_talker", context=ros_context)
    pubs = {t: talker.create_publisher(cls, t, QoSProfile(depth=n)) for t, cls in TOPICS.items()}
    executor.add_node(recorder)
    executor.add_node(talker)
    assert spin_until(executor, lambda: recorder.stats().topics == len(TOPICS) and all(
        p.get_subscription_count() >= 1 for p in pubs.values()), timeout=10.0)
    for k in range(n):
        for topic, pub in pubs.items():
            pub.publish(sample(topic, k))
        executor.spin_once(timeout_sec=0.0)
    assert spin_until(executor, lambda: recorder.written >= n * len(TOPICS), timeout=10.0), \
        recorder.stats()
    recorder.close()
    return recorder


def test_recorded_bag_decodes_in_rosbags(executor, ros_context, tmp_path):
    bag = tmp_path / "bag"
    recorder = record_samples(executor, ros_context, bag)
    stats = recorder.stats()
    assert stats.written == stats.received == N * len(TOPICS)
    assert stats.write_errors == 0
    assert (bag / "bag_0.mcap").is_file()

    # rosbags registers the types from the embedded schemas and checks their RIHS01 hashes.
    got = {t: [] for t in TOPICS}
    with AnyReader([bag]) as reader:
        assert {c.topic for c in reader.connections} >= set(TOPICS)
        conns = [c for c in reader.connections if c.topic in TOPICS]
        for conn in conns:
            assert conn.msgcount == N, conn.topic
            assert conn.digest.startswith("RIHS01_")
            qos = conn.ext.offered_qos_profiles
            assert qos and qos[0].reliability.name == "RELIABLE"
        for conn, _t, raw in reader.messages(connections=conns):
            got[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    for topic, msgs in got.items():
        assert len(msgs) == N, topic
        for k, msg in enumerate(sorted(msgs, key=lambda m, t=topic: seq_of(t, m))):
            assert_same(topic, msg, k)

    # metadata.yaml: rosbag2 version 9 layout, counts equal to what was sent.
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9
    assert info["storage_identifier"] == "mcap"
    assert info["relative_file_paths"] == ["bag_0.mcap"]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert all(counts[t] == N for t in TOPICS)
    assert info["message_count"] == sum(counts.values())
    assert info["duration"]["nanoseconds"] > 0
    meta = BagMetadata.read(bag)
    assert {t.name: t.message_count for t in meta.topics} == counts
    odom = next(t for t in meta.topics if t.name == "/rec/odom")
    assert odom.type_name == "nav_msgs/msg/Odometry"
    assert odom.type_description_hash.startswith("RIHS01_")
    assert odom.offered_qos_profiles[0].reliability == "reliable"

    # Our own reader agrees.
    ours = BagReader(bag)
    assert all(ours.topics[t].message_count == N for t in TOPICS)
    assert ours.topics["/rec/joint_states"].type_name == "sensor_msgs/msg/JointState"


def test_schema_is_rosbag2_concatenated_text(executor, ros_context, tmp_path):
    from mcap.reader import make_reader

    bag = tmp_path / "bag"
    record_samples(executor, ros_context, bag, n=2)
    with (bag / "bag_0.mcap").open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
    assert header.profile == "ros2"
    schemas = {s.name: s for s in summary.schemas.values()}
    js = schemas["sensor_msgs/msg/JointState"]
    assert js.encoding == "ros2msg"
    text = js.data.decode()
    sep = "=" * 80 + "\n"
    assert text.count(sep) == 2
    assert f"\n{sep}MSG: std_msgs/Header\n" in text
    assert f"\n{sep}MSG: builtin_interfaces/Time\n" in text
    assert "MSG: constraint_msgs/ConstraintState\n" in \
        schemas["constraint_msgs/msg/ConstraintStateArray"].data.decode()
    for channel in summary.channels.values():
        if channel.topic in TOPICS:
            assert channel.message_encoding == "cdr"
            assert channel.metadata["topic_type_hash"].startswith("RIHS01_")
            offered = yaml.safe_load(channel.metadata["offered_qos_profiles"])
            assert offered[0]["reliability"] == "reliable"
            assert offered[0]["deadline"] == {"sec": 9223372036, "nsec": 854775807}
