"""Reading rosbag2-layout MCAP bags: topics, types, QoS and serialized messages in time order."""

from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from controller_pkg.recording.bag_metadata import METADATA_FILE, BagMetadata, TopicInfo
from controller_pkg.recording.errors import BagFormatError
from controller_pkg.recording.qos_profile import parse_qos_profiles


@dataclass(frozen=True)
class BagMessage:
    """One recorded message.

    Attributes:
        topic: topic name.
        type_name: message type (the schema name), e.g. ``sensor_msgs/msg/JointState``.
        log_time_ns: log (receive) time [ns].
        publish_time_ns: publish time [ns].
        data: the serialized CDR bytes.
    """

    topic: str
    type_name: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes


def mcap_files(path: Path) -> list[Path]:
    """The MCAP files of a bag: ``path`` itself, or a folder's files (metadata order).

    Raises:
        BagFormatError: nothing to read at ``path``.
    """
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagFormatError(f"no bag at '{path}'")
    if (path / METADATA_FILE).is_file():
        try:
            files = [path / Path(p).name for p in BagMetadata.read(path).relative_file_paths]
            if files and all(f.is_file() for f in files):
                return files
        except BagFormatError:
            pass
    files = sorted(path.glob("*.mcap"))
    if not files:
        raise BagFormatError(f"no .mcap file in '{path}'")
    return files


class BagReader:
    """Reads the finished MCAP files of a bag (use :mod:`.recover` first on a cut file).

    Args:
        path: a bag folder or one ``.mcap`` file.

    Raises:
        BagFormatError: no file, or a file without a summary (not finished).
    """

    def __init__(self, path: Path):
        self.path = Path(path)
        self.files = mcap_files(self.path)
        self._topics: dict[str, TopicInfo] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        for file in self.files:
            try:
                with file.open("rb") as stream:
                    summary = make_reader(stream).get_summary()
            except (McapError, OSError, ValueError, EOFError) as exc:
                raise BagFormatError(f"cannot read '{file}': {exc!r}") from exc
            if summary is None:
                raise BagFormatError(f"'{file}' has no summary (cut by a crash? run mcap_recover)")
            counts = summary.statistics.channel_message_counts if summary.statistics else {}
            for cid, channel in summary.channels.items():
                schema = summary.schemas.get(channel.schema_id)
                old = self._topics.get(channel.topic)
                self._topics[channel.topic] = TopicInfo(
                    name=channel.topic,
                    type_name=schema.name if schema else "",
                    offered_qos_profiles=tuple(
                        parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))),
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                    message_count=counts.get(cid, 0) + (old.message_count if old else 0),
                )
            if summary.statistics and summary.statistics.message_count:
                first, last = (summary.statistics.message_start_time,
                               summary.statistics.message_end_time)
                self.start_ns = first if self.start_ns is None else min(self.start_ns, first)
                self.end_ns = last if self.end_ns is None else max(self.end_ns, last)

    @property
    def topics(self) -> dict[str, TopicInfo]:
        """The topics of the bag by name, with message counts and offered QoS."""
        return dict(self._topics)

    @property
    def message_count(self) -> int:
        """Total number of messages."""
        return sum(t.message_count for t in self._topics.values())

    def messages(self, topics: Iterable[str] | None = None,
                 start_ns: int | None = None) -> Iterator[BagMessage]:
        """Messages in log-time order, optionally of some topics and from a log time [ns]."""
        wanted = None if topics is None else list(topics)
        for file in self.files:
            with file.open("rb") as stream:
                reader = make_reader(stream)
                for schema, channel, message in reader.iter_messages(
                        topics=wanted, starting_at=start_ns, log_time_order=True):
                    yield BagMessage(
                        topic=channel.topic, type_name=schema.name if schema else "",
                        log_time_ns=message.log_time, publish_time_ns=message.publish_time,
                        data=message.data,
                    )
