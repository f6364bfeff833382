"""A cut MCAP file is refused by the readers; mcap_recover rebuilds all but the last chunk."""

import shutil

import pytest
from bag_samples import joint_state_cdr
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

from controller_pkg.recording import BagReader, BagWriter, MessageDefinitionSource, recover
from controller_pkg.recording.recover import main as recover_main

N = 600


def crashed_bag(folder, chunk_size=4096):
    """Write N messages without finishing the file (as a crash would), cut mid-chunk."""
    defs = MessageDefinitionSource()
    writer = BagWriter(folder, chunk_size=chunk_size)
    channel = writer.add_topic("/cut/js", defs.get("sensor_msgs/msg/JointState"))
    sizes = []
    for k in range(N):
        data = joint_state_cdr(k)
        sizes.append(len(data))
        writer.write(channel, 1_000 + k, data)
    writer._stream.flush()  # what the OS has when the process dies: complete chunks
    path = writer.path
    whole = path.read_bytes()
    cut = whole[: len(whole) - chunk_size // 2]  # and half of a chunk being written
    path.write_bytes(cut)
    per_chunk = chunk_size // min(sizes) + 1
    return path, per_chunk


def test_cut_file_is_refused_then_recovered(tmp_path):
    bag = tmp_path / "bag"
    path, per_chunk = crashed_bag(bag)
    (bag / "metadata.yaml").unlink(missing_ok=True)
    shutil.copy(path, tmp_path / "cut.mcap")

    with pytest.raises(Exception):  # noqa: B017 - any reader error will do
        with path.open("rb") as f:
            list(make_reader(f).iter_messages())
    shutil.copytree(bag, tmp_path / "bag_for_rosbags")
    with pytest.raises(Exception):  # noqa: B017
        with AnyReader([tmp_path / "bag_for_rosbags"]) as reader:
            list(reader.messages())

    assert recover_main([str(bag)]) == 0
    assert (bag / "bag_0.mcap.cut").is_file()
    with AnyReader([bag]) as reader:
        conn = next(c for c in reader.connections if c.topic == "/cut/js")
        got = [reader.deserialize(raw, conn.msgtype).position[0]
               for _c, _t, raw in reader.messages(connections=[conn])]
    assert N - 2 * per_chunk <= len(got) < N, (len(got), per_chunk)
    assert got == [float(k) for k in range(len(got))], "recovered messages must be a prefix"
    assert BagReader(bag).topics["/cut/js"].message_count == len(got)

    # Recovering again is harmless: the file is complete now.
    report = recover(bag)
    assert report.complete and report.message_count == len(got)


def test_recover_to_other_output_keeps_source(tmp_path):
    bag = tmp_path / "bag"
    path, _ = crashed_bag(bag)
    out = tmp_path / "fixed" / "fixed_0.mcap"
    report = recover(path, out)
    assert not report.complete and report.error
    assert path.is_file() and out.is_file()
    assert (out.parent / "metadata.yaml").is_file()
    assert BagReader(out.parent).message_count == report.message_count > 0


def test_recover_rejects_garbage(tmp_path):
    (tmp_path / "x.mcap").write_bytes(b"not an mcap file at all")
    assert recover_main([str(tmp_path / "x.mcap")]) == 1
    assert recover_main([str(tmp_path / "missing")]) == 1
