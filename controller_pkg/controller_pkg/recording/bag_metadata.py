"""``metadata.yaml`` of a rosbag2 bag folder (version 9, storage ``mcap``)."""

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from controller_pkg.recording.errors import BagFormatError
from controller_pkg.recording.qos_profile import QosProfile, parse_qos_profiles

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: its metadata and how many messages it holds.

    Attributes:
        name: topic name, e.g. ``/joint_states``.
        type_name: message type, e.g. ``sensor_msgs/msg/JointState``.
        offered_qos_profiles: the publishers' QoS at recording time.
        type_description_hash: RIHS01 hash of the type ("" when unknown).
        message_count: messages of the topic in the bag.
        serialization_format: always ``cdr`` here.
    """

    name: str
    type_name: str
    offered_qos_profiles: tuple[QosProfile, ...] = ()
    type_description_hash: str = ""
    message_count: int = 0
    serialization_format: str = "cdr"


@dataclass(frozen=True)
class BagMetadata:
    """The content of ``metadata.yaml``.

    Attributes:
        relative_file_paths: the storage files, relative to the bag folder.
        starting_time_ns: log time of the first message [ns] (0 when empty).
        duration_ns: last minus first log time [ns].
        message_count: total messages.
        topics: the topics and their counts.
        file_message_counts: messages per file (same order as ``relative_file_paths``).
        custom_data: free key/value strings (rosbag2's ``custom_data``).
    """

    relative_file_paths: tuple[str, ...]
    starting_time_ns: int
    duration_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    file_message_counts: tuple[int, ...] = ()
    custom_data: dict[str, str] = field(default_factory=dict)

    def bagfile_information(self) -> dict:
        """The ``rosbag2_bagfile_information`` mapping, in rosbag2's key order."""
        counts = self.file_message_counts or (self.message_count,) + (0,) * (
            len(self.relative_file_paths) - 1)
        return {
            "version": METADATA_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": int(self.duration_ns)},
            "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
            "message_count": int(self.message_count),
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type_name,
                        "serialization_format": t.serialization_format,
                        "offered_qos_profiles": [q.to_dict() for q in t.offered_qos_profiles],
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": int(t.message_count),
                }
                for t in self.topics
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": list(self.relative_file_paths),
            "files": [
                {
                    "path": path,
                    "starting_time": {"nanoseconds_since_epoch": int(self.starting_time_ns)},
                    "duration": {"nanoseconds": int(self.duration_ns)},
                    "message_count": int(count),
                }
                for path, count in zip(self.relative_file_paths, counts, strict=False)
            ],
            "custom_data": dict(self.custom_data),
            "ros_distro": ROS_DISTRO,
        }

    def to_yaml(self) -> str:
        """The text of ``metadata.yaml``."""
        return yaml.safe_dump(
            {"rosbag2_bagfile_information": self.bagfile_information()},
            sort_keys=False, default_flow_style=False,
        )

    def write(self, folder: Path) -> Path:
        """Write ``metadata.yaml`` into ``folder`` (through a temporary file, then a rename)."""
        path = Path(folder) / METADATA_FILE
        tmp = path.with_suffix(".yaml.tmp")
        tmp.write_text(self.to_yaml(), encoding="utf-8")
        tmp.replace(path)
        return path

    @classmethod
    def read(cls, folder: Path) -> "BagMetadata":
        """Parse ``folder/metadata.yaml`` (versions 4 to 9).

        Raises:
            BagFormatError: the file is missing or not rosbag2 metadata.
        """
        path = Path(folder) / METADATA_FILE
        try:
            info = yaml.safe_load(path.read_text(encoding="utf-8"))["rosbag2_bagfile_information"]
            topics = tuple(
                TopicInfo(
                    name=t["topic_metadata"]["name"],
                    type_name=t["topic_metadata"]["type"],
                    offered_qos_profiles=tuple(
                        parse_qos_profiles(t["topic_metadata"].get("offered_qos_profiles"))),
                    type_description_hash=t["topic_metadata"].get("type_description_hash", ""),
                    message_count=int(t.get("message_count", 0)),
                    serialization_format=t["topic_metadata"].get("serialization_format", "cdr"),
                )
                for t in info.get("topics_with_message_count") or []
            )
            return cls(
                relative_file_paths=tuple(info["relative_file_paths"]),
                starting_time_ns=int(info["starting_time"]["nanoseconds_since_epoch"]),
                duration_ns=int(info["duration"]["nanoseconds"]),
                message_count=int(info["message_count"]),
                topics=topics,
                file_message_counts=tuple(int(f["message_count"]) for f in info.get("files", [])),
                custom_data=dict(info.get("custom_data") or {}),
            )
        except OSError as exc:
            raise BagFormatError(f"cannot read {path}: {exc}") from exc
        except (yaml.YAMLError, KeyError, TypeError, ValueError) as exc:
            raise BagFormatError(f"{path} is not rosbag2 metadata: {exc!r}") from exc


def metadata_from_counts(
    file_name: str, topics: Sequence[TopicInfo], first_ns: int | None, last_ns: int | None,
    custom_data: dict[str, str] | None = None,
) -> BagMetadata:
    """Metadata of a one-file bag from its topics (with counts) and first/last log times [ns]."""
    total = sum(t.message_count for t in topics)
    start = first_ns if total and first_ns is not None else 0
    duration = (last_ns - first_ns) if total and first_ns is not None and last_ns else 0
    return BagMetadata(
        relative_file_paths=(file_name,), starting_time_ns=start, duration_ns=max(duration, 0),
        message_count=total, topics=tuple(topics), file_message_counts=(total,),
        custom_data=dict(custom_data or {}),
    )
