r"""A chunked MCAP writer whose per-message path is one ``struct.pack`` and two appends.

.. math:: \text{file} = \text{magic}\;\text{Header}\;\{\text{Chunk}\;\text{MessageIndex}^*\}^*
    \;\text{DataEnd}\;\text{Summary}\;\text{SummaryOffset}^*\;\text{Footer}\;\text{magic}

It writes the same bytes as ``mcap.writer.Writer`` with its defaults (chunked, CRCs of chunks and
summary, every index, repeated schemas and channels, statistics, summary offsets; test
``test_mcap_writer_matches_the_reference``), but ``mcap``'s ``add_message`` builds a dataclass
and packs each field through a Python call (about 5 us a message here), and its message indexes
pack each entry the same way. Here a message is one packed 31-byte record header appended to a
``bytearray`` and its (log time, offset) pair to an ``array('Q')``. Records other than messages
and message indexes are written by ``mcap.records``.
"""

import struct
import sys
import zlib
from array import array
from typing import BinaryIO

from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from controller_pkg.recording.errors import RecordingError

MAGIC = b"\x89MCAP0\r\n"
#: opcode, record length, channel id, sequence, log time, publish time
_MESSAGE = struct.Struct("<BQHIQQ")
_MESSAGE_CONTENT = _MESSAGE.size - 9
_OP_MESSAGE = int(Opcode.MESSAGE)
#: opcode, record length, channel id, byte length of the (log time, offset) entries
_MESSAGE_INDEX = struct.Struct("<BQHI")


def _compressor(compression: str):
    if compression == "":
        return None
    if compression == "zstd":
        import zstandard

        return zstandard.compress
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.compress
    raise RecordingError(f"compression '{compression}' not one of '', 'zstd', 'lz4'")


class McapWriter:
    """Writes an MCAP file to a binary stream.

    Args:
        stream: the output, positioned at its start (a file opened ``"wb"``).
        chunk_size: a chunk is closed once its records exceed this size [bytes].
        compression: chunk compression, ``""`` (none), ``"zstd"`` or ``"lz4"``.

    Raises:
        RecordingError: an unknown compression.
    """

    def __init__(self, stream: BinaryIO, chunk_size: int = 1 << 20, compression: str = ""):
        self._stream = stream
        self._compress = _compressor(compression)
        self._compression = compression
        self._chunk_size = chunk_size
        self._offset = 0
        self._schemas: dict[int, Schema] = {}
        self._channels: dict[int, Channel] = {}
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._message_count = 0
        self._first_time = 0
        self._last_time = 0
        self._metadata_count = 0
        self._chunk = bytearray()
        self._reset_chunk()

    def _reset_chunk(self):
        self._chunk = bytearray()
        self._index: dict[int, array] = {}
        self._chunk_messages = 0
        self._chunk_start = 0
        self._chunk_end = 0

    def _write(self, data: bytes):
        self._stream.write(data)
        self._offset += len(data)

    @staticmethod
    def _record(record) -> bytes:
        builder = RecordBuilder()
        record.write(builder)
        return builder.end()

    def start(self, profile: str = "", library: str = ""):
        """Write the magic and the header."""
        self._write(MAGIC)
        self._write(self._record(Header(profile, library)))

    def register_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Add a schema (into the chunk in progress); return its id (1, 2, ...)."""
        schema = Schema(id=len(self._schemas) + 1, data=data, encoding=encoding, name=name)
        self._schemas[schema.id] = schema
        self._chunk += self._record(schema)
        self._maybe_finalize_chunk()
        return schema.id

    def register_channel(self, topic: str, message_encoding: str, schema_id: int,
                         metadata: dict[str, str] | None = None) -> int:
        """Add a channel (into the chunk in progress); return its id (1, 2, ...)."""
        channel = Channel(id=len(self._channels) + 1, topic=topic,
                          message_encoding=message_encoding, schema_id=schema_id,
                          metadata=dict(metadata or {}))
        self._channels[channel.id] = channel
        self._chunk += self._record(channel)
        self._maybe_finalize_chunk()
        return channel.id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0):
        """Append one message to the chunk in progress (times [ns])."""
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            index = self._index[channel_id] = array("Q")
        index.append(log_time)
        index.append(len(chunk))
        chunk += _MESSAGE.pack(_OP_MESSAGE, _MESSAGE_CONTENT + len(data), channel_id,
                               sequence, log_time, publish_time)
        chunk += data
        if self._chunk_messages == 0:
            self._chunk_start = self._chunk_end = log_time
        elif log_time < self._chunk_start:
            self._chunk_start = log_time
        elif log_time > self._chunk_end:
            self._chunk_end = log_time
        self._chunk_messages += 1
        if len(chunk) > self._chunk_size:
            self._finalize_chunk()

    def _maybe_finalize_chunk(self):
        if len(self._chunk) > self._chunk_size:
            self._finalize_chunk()

    def _finalize_chunk(self):
        if self._chunk_messages == 0:
            return  # schemas and channels alone wait for a message (they are in the summary)
        data = bytes(self._chunk)
        compressed = self._compress(data) if self._compress else data
        chunk_start = self._offset
        self._write(self._record(Chunk(
            compression=self._compression, data=compressed,
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            uncompressed_crc=zlib.crc32(data), uncompressed_size=len(data))))
        chunk_length = self._offset - chunk_start
        index_start = self._offset
        offsets = {}
        for channel_id, entries in self._index.items():
            offsets[channel_id] = self._offset
            if sys.byteorder != "little":
                entries = array("Q", entries)
                entries.byteswap()
            body = entries.tobytes()
            self._write(_MESSAGE_INDEX.pack(Opcode.MESSAGE_INDEX, 6 + len(body), channel_id,
                                            len(body)) + body)
            self._counts[channel_id] = self._counts.get(channel_id, 0) + len(entries) // 2
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=self._chunk_start, message_end_time=self._chunk_end,
            chunk_start_offset=chunk_start, chunk_length=chunk_length,
            message_index_offsets=offsets, message_index_length=self._offset - index_start,
            compression=self._compression, compressed_size=len(compressed),
            uncompressed_size=len(data)))
        if self._message_count == 0:
            self._first_time, self._last_time = self._chunk_start, self._chunk_end
        else:
            self._first_time = min(self._first_time, self._chunk_start)
            self._last_time = max(self._last_time, self._chunk_end)
        self._message_count += self._chunk_messages
        self._reset_chunk()

    def add_metadata(self, name: str, data: dict[str, str]):
        """Write a metadata record (outside chunks) and index it."""
        offset = self._offset
        self._write(self._record(Metadata(name=name, metadata=dict(data))))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=self._offset - offset,
                                                    name=name))
        self._metadata_count += 1

    def flush(self):
        """Close the chunk in progress (if it holds a message) and flush the stream."""
        self._finalize_chunk()
        self._stream.flush()

    def finish(self):
        """Close the last chunk, write the summary, the footer and the closing magic."""
        self._finalize_chunk()
        self._write(self._record(DataEnd(0)))
        summary_start = self._offset
        builder = RecordBuilder()
        offsets = []

        def group(opcode, records):
            start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + start,
                                         group_length=builder.count - start))

        group(Opcode.SCHEMA, self._schemas.values())
        group(Opcode.CHANNEL, self._channels.values())
        group(Opcode.STATISTICS, [Statistics(
            attachment_count=0, channel_count=len(self._channels),
            channel_message_counts=self._counts, chunk_count=len(self._chunk_indexes),
            message_count=self._message_count, message_end_time=self._last_time,
            message_start_time=self._first_time, metadata_count=self._metadata_count,
            schema_count=len(self._schemas))])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start,
                                     summary_offset_start), crc)
        self._write(summary)
        self._write(self._record(Footer(summary_start=summary_start,
                                        summary_offset_start=summary_offset_start,
                                        summary_crc=crc)))
        self._write(MAGIC)
        self._stream.flush()
