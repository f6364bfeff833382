"""McapWriter writes the bytes of mcap's reference Writer, and mcap's reader reads them back."""

import io
import random

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from controller_pkg.recording.mcap_writer import McapWriter

REFERENCE = {"": CompressionType.NONE, "zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}


def _script(writer, n: int, seed: int = 3):
    """The same calls on either writer: schemas, channels in between messages, metadata."""
    rng = random.Random(seed)
    writer.start(profile="ros2", library="test")
    s1 = writer.register_schema(name="a/msg/A", encoding="ros2msg", data=b"int32 x\n")
    c1 = writer.register_channel(topic="/a", message_encoding="cdr", schema_id=s1,
                                 metadata={"offered_qos_profiles": "- depth: 1"})
    channels = [c1]
    for k in range(n):
        if k == n // 3:
            s2 = writer.register_schema(name="b/msg/B", encoding="ros2msg", data=b"string s\n")
            channels.append(writer.register_channel(topic="/b", message_encoding="cdr",
                                                    schema_id=s2, metadata={}))
        if k == n // 2:
            writer.flush()
        channel = rng.choice(channels)
        log_time = 1_000_000_000 + 1000 * k + rng.randrange(-5000, 5000)  # not monotonic
        data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 300)))
        writer.add_message(channel_id=channel, log_time=log_time, data=data,
                           publish_time=log_time - 7, sequence=k)
    writer.register_channel(topic="/never", message_encoding="cdr", schema_id=s1, metadata={})
    writer.add_metadata("rosbag2", {"serialized_metadata": "x: 1", "ros_distro": "jazzy"})
    writer.finish()


@pytest.mark.parametrize("compression", ["", "zstd", "lz4"])
def test_mcap_writer_matches_the_reference(compression):
    ours, reference = io.BytesIO(), io.BytesIO()
    _script(McapWriter(ours, chunk_size=4096, compression=compression), 600)
    _script(Writer(reference, chunk_size=4096, compression=REFERENCE[compression]), 600)
    assert ours.getvalue() == reference.getvalue()


def test_mcap_writer_reads_back():
    out = io.BytesIO()
    _script(McapWriter(out, chunk_size=2048), 300)
    out.seek(0)
    reader = make_reader(out)
    summary = reader.get_summary()
    assert summary.statistics.message_count == 300
    assert len(summary.chunk_indexes) > 5
    assert sorted(c.topic for c in summary.channels.values()) == ["/a", "/b", "/never"]
    messages = list(reader.iter_messages(log_time_order=False))
    assert [m.sequence for _s, _c, m in messages] == list(range(300))
    assert all(m.publish_time == m.log_time - 7 for _s, _c, m in messages)
