"""A rosbag2-layout MCAP writer for serialized (CDR) messages.

``<folder>/<folder name>_0.mcap`` (profile ``ros2``, ros2msg schemas, ``cdr`` messages, channel
metadata ``offered_qos_profiles`` and ``topic_type_hash``) plus ``<folder>/metadata.yaml``.
Chunked: a crash loses at most the chunk in progress (see :mod:`.recover`). The MCAP records are
written by :class:`.McapWriter` (the bytes ``mcap.writer.Writer`` writes, at a fraction of its
cost per message).
"""

from dataclasses import dataclass, replace
from pathlib import Path

import yaml

from controller_pkg.recording.bag_metadata import TopicInfo, metadata_from_counts
from controller_pkg.recording.errors import BagExistsError, RecordingError
from controller_pkg.recording.mcap_writer import McapWriter
from controller_pkg.recording.message_definition import SCHEMA_ENCODING, MessageDefinition
from controller_pkg.recording.qos_profile import QosProfile, dump_qos_profiles

PROFILE = "ros2"
MESSAGE_ENCODING = "cdr"
LIBRARY = "controller_pkg.recording (mcap-python)"
#: parameter value -> the MCAP chunk compression name
COMPRESSIONS = {"none": "", "zstd": "zstd", "lz4": "lz4"}


def storage_file_name(folder: Path) -> str:
    """The name rosbag2 gives the first storage file of a bag folder: ``<name>_0.mcap``."""
    return f"{Path(folder).resolve().name}_0.mcap"


def channel_metadata(qos_profiles, type_hash: str) -> dict[str, str]:
    """The MCAP channel metadata rosbag2 writes for a topic."""
    meta = {"offered_qos_profiles": dump_qos_profiles(qos_profiles)}
    if type_hash:
        meta["topic_type_hash"] = type_hash
    return meta


@dataclass
class _Channel:
    info: TopicInfo
    channel_id: int


class BagWriter:
    """Writes serialized messages into a new bag folder.

    Args:
        folder: the bag folder to create; it must not exist or be empty.
        chunk_size: MCAP chunk size [bytes]; at most one chunk is lost in a crash.
        compression: ``none``, ``zstd`` or ``lz4`` (chunk compression).

    Raises:
        BagExistsError: ``folder`` exists and is not empty.
        RecordingError: the folder or file cannot be created, or a bad argument.
    """

    def __init__(self, folder: Path, chunk_size: int = 1 << 20, compression: str = "none"):
        if compression not in COMPRESSIONS:
            raise RecordingError(f"compression: '{compression}' not in {sorted(COMPRESSIONS)}")
        if chunk_size < 1:
            raise RecordingError(f"chunk_size: {chunk_size} must be >= 1 [bytes]")
        self.folder = Path(folder)
        if self.folder.exists() and (not self.folder.is_dir() or any(self.folder.iterdir())):
            raise BagExistsError(self.folder)
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            self.file_name = storage_file_name(self.folder)
            self.path = self.folder / self.file_name
            self._stream = self.path.open("wb")
        except OSError as exc:
            raise RecordingError(f"cannot create bag '{self.folder}': {exc}") from exc
        self._writer = McapWriter(self._stream, chunk_size=chunk_size,
                                  compression=COMPRESSIONS[compression])
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._add_message = self._writer.add_message
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, _Channel] = {}
        self._counts: dict[int, int] = {}
        self.first_ns: int | None = None
        self.last_ns: int | None = None
        self.message_count = 0
        self.bytes_written = 0
        self.closed = False

    def add_topic(self, name: str, definition: MessageDefinition,
                  qos_profiles: tuple[QosProfile, ...] = (), type_hash: str = "") -> int:
        """Register a topic (its schema once per type); return its channel id.

        A topic already added returns its channel id again.
        """
        if name in self._channels:
            return self._channels[name].channel_id
        type_name = definition.type_name
        if type_name not in self._schemas:
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=definition.text.encode("utf-8"))
        type_hash = type_hash or definition.type_hash
        channel_id = self._writer.register_channel(
            topic=name, message_encoding=MESSAGE_ENCODING, schema_id=self._schemas[type_name],
            metadata=channel_metadata(qos_profiles, type_hash),
        )
        self._channels[name] = _Channel(
            TopicInfo(name=name, type_name=type_name, offered_qos_profiles=tuple(qos_profiles),
                      type_description_hash=type_hash),
            channel_id,
        )
        self._counts[channel_id] = 0
        return channel_id

    def write(self, channel_id: int, log_time_ns: int, data: bytes,
              publish_time_ns: int | None = None) -> None:
        """Append one serialized message (log time [ns], publish time [ns], CDR bytes)."""
        counts = self._counts
        count = counts[channel_id]
        self._add_message(channel_id, log_time_ns, data,
                          log_time_ns if publish_time_ns is None else publish_time_ns, count)
        counts[channel_id] = count + 1
        self.message_count += 1
        self.bytes_written += len(data)
        if self.first_ns is None or log_time_ns < self.first_ns:
            self.first_ns = log_time_ns
        if self.last_ns is None or log_time_ns > self.last_ns:
            self.last_ns = log_time_ns

    def flush(self) -> None:
        """Close the chunk in progress and flush it to the file (a crash keeps it)."""
        self._writer.flush()

    def topics(self) -> list[TopicInfo]:
        """The topics with their message counts so far."""
        return [replace(c.info, message_count=self._counts[c.channel_id])
                for c in self._channels.values()]

    def counts(self) -> dict[str, int]:
        """Messages written per topic."""
        return {name: self._counts[c.channel_id] for name, c in self._channels.items()}

    def close(self, custom_data: dict[str, str] | None = None) -> Path:
        """Finish the MCAP file (summary, indexes) and write ``metadata.yaml``; idempotent.

        Returns:
            The path of ``metadata.yaml``.
        """
        metadata = metadata_from_counts(self.file_name, self.topics(), self.first_ns,
                                        self.last_ns, custom_data)
        if not self.closed:
            self.closed = True
            info = metadata.bagfile_information()
            try:
                self._writer.add_metadata("rosbag2", {
                    "serialized_metadata": yaml.safe_dump(info, sort_keys=False),
                    "ros_distro": info["ros_distro"],
                })
                self._writer.finish()
            except OSError as exc:
                raise RecordingError(f"cannot finish '{self.path}': {exc}") from exc
            finally:
                self._stream.close()
        try:
            return metadata.write(self.folder)
        except OSError as exc:
            raise RecordingError(f"cannot write metadata.yaml in '{self.folder}': {exc}") from exc
