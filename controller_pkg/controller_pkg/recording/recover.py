"""Recovery of an MCAP file cut by a crash: keep every complete chunk, rewrite a finished file.

Command: ``mcap_recover BAG_DIR_OR_FILE [--output PATH]``. The readable part is stream-read
(records up to the first incomplete or corrupt one; chunks checked by CRC), rewritten as a
finished file with summary and indexes, and ``metadata.yaml`` is rebuilt. In place (default),
the cut file is kept beside it as ``<name>.mcap.cut``.
"""

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

from mcap.records import Channel, Chunk, Footer, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

from controller_pkg.recording.bag_metadata import METADATA_FILE, TopicInfo, metadata_from_counts
from controller_pkg.recording.bag_writer import LIBRARY, PROFILE
from controller_pkg.recording.errors import BagFormatError
from controller_pkg.recording.qos_profile import parse_qos_profiles

_READ_ERRORS = (Exception,)  # a cut file fails in many ways (EOF, struct, CRC, decompression)


@dataclass
class RecoveryReport:
    """What was recovered.

    Attributes:
        source: the file read.
        output: the file written (equal to ``source`` when the file was already finished).
        complete: True when the source was a finished file (nothing was lost).
        messages: messages kept, per topic.
        chunks: complete chunks read.
        error: why reading stopped early ("" when complete).
    """

    source: Path
    output: Path
    complete: bool = False
    messages: dict[str, int] = field(default_factory=dict)
    chunks: int = 0
    error: str = ""

    @property
    def message_count(self) -> int:
        """Total messages kept."""
        return sum(self.messages.values())


@dataclass
class _Content:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    header_profile: str = ""
    chunks: int = 0
    complete: bool = False
    error: str = ""


def _take(content: _Content, record) -> None:
    if isinstance(record, Schema):
        content.schemas.setdefault(record.id, record)
    elif isinstance(record, Channel):
        content.channels.setdefault(record.id, record)
    elif isinstance(record, Message):
        content.messages.append(record)
    elif isinstance(record, Metadata):
        content.metadata.append(record)


def read_readable(path: Path) -> _Content:
    """Stream-read the records of an MCAP file up to the first unreadable one."""
    content = _Content()
    with Path(path).open("rb") as stream:
        try:
            for record in StreamReader(stream, emit_chunks=True, validate_crcs=True,
                                       record_size_limit=1 << 32).records:
                if isinstance(record, Chunk):
                    inner = breakup_chunk(record, validate_crc=True)  # all or nothing
                    content.chunks += 1
                    for item in inner:
                        _take(content, item)
                elif isinstance(record, Footer):
                    content.complete = True
                elif isinstance(record, Header):
                    content.header_profile = record.profile
                else:
                    _take(content, record)
        except _READ_ERRORS as exc:
            content.complete = False
            content.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
    return content


def _topic_infos(content: _Content, counts: dict[int, int]) -> list[TopicInfo]:
    infos = []
    for cid, channel in content.channels.items():
        schema = content.schemas.get(channel.schema_id)
        infos.append(TopicInfo(
            name=channel.topic, type_name=schema.name if schema else "",
            offered_qos_profiles=tuple(
                parse_qos_profiles(channel.metadata.get("offered_qos_profiles", ""))),
            type_description_hash=channel.metadata.get("topic_type_hash", ""),
            message_count=counts.get(cid, 0),
        ))
    return infos


def _write(content: _Content, output: Path) -> dict[int, int]:
    counts: dict[int, int] = {}
    with output.open("wb") as stream:
        writer = Writer(stream, compression=CompressionType.NONE)
        writer.start(profile=content.header_profile or PROFILE, library=LIBRARY + " recover")
        schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data)
                      for sid, s in content.schemas.items()}
        channel_ids = {}
        for cid, c in content.channels.items():
            channel_ids[cid] = writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), dict(c.metadata))
        for m in content.messages:
            if m.channel_id not in channel_ids:
                continue  # its channel record was in the lost part
            writer.add_message(channel_ids[m.channel_id], m.log_time, m.data, m.publish_time,
                               m.sequence)
            counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
        writer.finish()
    return counts


def _source_file(path: Path) -> Path:
    path = Path(path)
    if path.is_file():
        return path
    if path.is_dir():
        files = sorted(p for p in path.glob("*.mcap"))
        if len(files) == 1:
            return files[0]
        if files:
            raise BagFormatError(f"'{path}' holds several .mcap files; name the one to recover")
    raise BagFormatError(f"no .mcap file at '{path}'")


def recover(path: Path, output: Path | None = None) -> RecoveryReport:
    """Rebuild a readable bag from a cut MCAP file (or folder holding one).

    Args:
        path: the bag folder or the ``.mcap`` file.
        output: where to write the recovered file; default in place (the cut file is kept as
            ``<name>.mcap.cut``). ``metadata.yaml`` is written beside the output.

    Returns:
        A :class:`RecoveryReport`.

    Raises:
        BagFormatError: no MCAP file, or nothing readable in it (not even the header).
    """
    source = _source_file(path)
    content = read_readable(source)
    if not content.header_profile and not content.channels:
        raise BagFormatError(f"'{source}' has no readable MCAP content ({content.error})")
    target = Path(output) if output is not None else source
    report = RecoveryReport(source=source, output=target, complete=content.complete,
                            chunks=content.chunks, error=content.error)
    if content.complete and output is None:
        counts: dict[int, int] = {}
        for m in content.messages:
            counts[m.channel_id] = counts.get(m.channel_id, 0) + 1
    else:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".recovering")
        counts = _write(content, tmp)
        if output is None:
            source.replace(source.with_name(source.name + ".cut"))
        tmp.replace(target)
    infos = _topic_infos(content, counts)
    report.messages = {t.name: t.message_count for t in infos}
    times = [m.log_time for m in content.messages if m.channel_id in counts]
    metadata = metadata_from_counts(target.name, infos, min(times, default=None),
                                    max(times, default=None))
    metadata.write(target.parent)
    return report


def main(argv=None) -> int:
    """Console script ``mcap_recover``."""
    parser = argparse.ArgumentParser(
        prog="mcap_recover",
        description="Rebuild a readable rosbag2/MCAP bag from a file cut by a crash.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example:\n  mcap_recover runs/iva_viability/bag   (in place; the cut file is "
        "kept as <name>.mcap.cut)")
    parser.add_argument("path", help="bag folder or .mcap file")
    parser.add_argument("-o", "--output", default=None,
                        help="recovered .mcap path (default: in place, cut file kept as .cut)")
    args = parser.parse_args(argv)
    try:
        report = recover(Path(args.path), Path(args.output) if args.output else None)
    except (BagFormatError, OSError) as exc:
        print(f"mcap_recover: {exc}", file=sys.stderr)
        return 1
    state = "was complete" if report.complete else f"was cut ({report.error})"
    print(f"{report.source} {state}: kept {report.message_count} messages in {report.chunks} "
          f"chunks -> {report.output} (+ {METADATA_FILE})")
    for topic, count in sorted(report.messages.items()):
        print(f"  {topic}: {count}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
