"""ROS-free parts: QoS YAML as rosbag2 writes it, definitions, header stamps; parameter checks."""

import struct

import pytest
import yaml
from rclpy.exceptions import InvalidParameterValueException
from rclpy.parameter import Parameter

from controller_pkg.errors import ConfigurationError
from controller_pkg.recording import (
    BagExistsError,
    BagWriter,
    DefinitionNotFound,
    MessageDefinitionSource,
    QosProfile,
    adapt_offer_to_recorded_offers,
    adapt_request_to_offers,
    dump_qos_profiles,
    header_stamp_ns,
    parse_qos_profiles,
)
from controller_pkg.recording.message_definition import first_field_is_header, msg_dependencies

ROSBAG2_QOS = """- history: unknown
  depth: 0
  reliability: reliable
  durability: volatile
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: automatic
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false"""


def test_qos_yaml_matches_rosbag2_text():
    offer = QosProfile(history="unknown", depth=0, liveliness="automatic")
    assert dump_qos_profiles([offer]) == ROSBAG2_QOS
    assert parse_qos_profiles(ROSBAG2_QOS) == [offer]
    # version 8 stored integer codes
    v8 = yaml.safe_load(ROSBAG2_QOS)
    v8[0].update(history=3, reliability=2, durability=1, liveliness=1)
    (p,) = parse_qos_profiles(v8)
    assert (p.history, p.reliability, p.durability) == ("unknown", "best_effort",
                                                        "transient_local")
    assert parse_qos_profiles("{not: [yaml") == []


def test_qos_adaptation_rules():
    reliable, best = QosProfile(), QosProfile(reliability="best_effort")
    assert adapt_request_to_offers([reliable, reliable], 1000).reliability == "reliable"
    assert adapt_request_to_offers([reliable, best], 1000).reliability == "best_effort"
    latched = QosProfile(durability="transient_local")
    assert adapt_request_to_offers([latched], 5).durability == "transient_local"
    assert adapt_request_to_offers([latched, reliable], 5).durability == "volatile"
    offer = adapt_offer_to_recorded_offers([QosProfile(history="unknown", depth=0,
                                                       reliability="best_effort")], 50)
    assert (offer.history, offer.depth, offer.reliability) == ("keep_last", 50, "best_effort")
    assert adapt_offer_to_recorded_offers([reliable, best]) == QosProfile()


def test_definitions_and_header_detection():
    defs = MessageDefinitionSource()
    odom = defs.get("nav_msgs/msg/Odometry")
    assert odom.has_header and odom.type_hash.startswith("RIHS01_")
    assert odom.text.count("\nMSG: ") == len(set(odom.text.split("\nMSG: ")[1:]))  # each once
    assert not defs.get("rosgraph_msgs/msg/Clock").has_header
    assert defs.get("constraint_msgs/msg/ControllerStatus").has_header
    assert msg_dependencies("Foo a\nstd_msgs/Header h\n# x/Y z\nuint8 C = 1\n", "pkg") == [
        "pkg/Foo", "std_msgs/Header"]
    assert first_field_is_header("# c\nuint8 A = 1\nstd_msgs/Header header\nint32 x\n")
    assert not first_field_is_header("int32 x\nstd_msgs/Header header\n")
    with pytest.raises(DefinitionNotFound):
        defs.get("no_such_pkg/msg/Nothing")


def test_header_stamp_from_cdr():
    data = b"\x00\x01\x00\x00" + struct.pack("<iI", 12, 345) + b"\x00" * 8
    assert header_stamp_ns(data) == 12_000_000_345
    assert header_stamp_ns(b"\x00\x01") is None


def test_writer_refuses_existing_bag(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "x").write_text("x")
    with pytest.raises(BagExistsError):
        BagWriter(tmp_path / "bag")


def test_recorder_rejects_bad_parameters(ros_context, tmp_path):
    from controller_pkg.ros.mcap_recorder import McapRecorder

    def make(**params):
        overrides = [Parameter("output", value=str(tmp_path / "b"))]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        return McapRecorder(context=ros_context, parameter_overrides=overrides)

    with pytest.raises(ConfigurationError, match="compression"):
        make(compression="rar")
    with pytest.raises(ConfigurationError, match="topic_regex"):
        make(topic_regex="(")
    with pytest.raises(ConfigurationError, match="topics"):
        make(topics=["relative"])
    with pytest.raises(InvalidParameterValueException, match="qos_depth"):
        make(qos_depth=0)
