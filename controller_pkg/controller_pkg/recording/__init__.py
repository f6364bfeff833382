r"""Recording: rosbag2-layout MCAP bags of serialized messages, without ROS.

A bag is a folder ``B/`` holding ``B/B_0.mcap`` and ``B/metadata.yaml`` (rosbag2 version 9):

.. math:: \text{bag} = \{(\text{topic}, t_{log}\,[ns], \text{cdr bytes})\},\quad
    \text{count}_{\text{metadata}}(\text{topic}) = \text{count}_{\text{mcap}}(\text{topic})

Messages are written as received (never re-encoded) with their source timestamp as publish time
and their reception time as log time (:class:`TopicRecorder`), schemas are the ros2msg texts
rosbag2 writes, and a file cut by a crash keeps every complete chunk (:func:`recover`).
"""

from controller_pkg.recording.bag_metadata import BagMetadata, TopicInfo
from controller_pkg.recording.bag_reader import BagMessage, BagReader, mcap_files
from controller_pkg.recording.bag_writer import BagWriter, storage_file_name
from controller_pkg.recording.clock_history import ClockHistory, clock_ns
from controller_pkg.recording.errors import (
    BagExistsError,
    BagFormatError,
    DefinitionNotFound,
    RecordingError,
)
from controller_pkg.recording.expected_topic import (
    ExpectedTopic,
    parse_expected_topic,
    parse_expected_topics,
)
from controller_pkg.recording.message_definition import (
    MessageDefinition,
    MessageDefinitionSource,
    header_stamp_ns,
)
from controller_pkg.recording.message_types import message_class
from controller_pkg.recording.qos_profile import (
    INFINITE_NS,
    QosProfile,
    adapt_offer_to_recorded_offers,
    adapt_request_to_offers,
    dump_qos_profiles,
    parse_qos_profiles,
)
from controller_pkg.recording.recover import RecoveryReport, recover
from controller_pkg.recording.topic_recorder import TopicRecorder

__all__ = [
    "INFINITE_NS",
    "BagExistsError",
    "BagFormatError",
    "BagMessage",
    "BagMetadata",
    "BagReader",
    "BagWriter",
    "ClockHistory",
    "DefinitionNotFound",
    "ExpectedTopic",
    "MessageDefinition",
    "MessageDefinitionSource",
    "QosProfile",
    "RecordingError",
    "RecoveryReport",
    "TopicInfo",
    "TopicRecorder",
    "adapt_offer_to_recorded_offers",
    "adapt_request_to_offers",
    "clock_ns",
    "dump_qos_profiles",
    "header_stamp_ns",
    "mcap_files",
    "message_class",
    "parse_expected_topic",
    "parse_expected_topics",
    "parse_qos_profiles",
    "recover",
    "storage_file_name",
]
