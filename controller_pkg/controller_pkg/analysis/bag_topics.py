"""Decoding the topics of a rosbag2 bag with ``rosbags`` (pure Python: no rclpy).

The bag's embedded ros2msg schemas are used, so ``constraint_msgs`` types decode without a
sourced workspace.
"""

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from controller_pkg.analysis.errors import AnalysisError


@dataclass(frozen=True)
class TopicMessages:
    """The decoded messages of one topic, in log-time order.

    Attributes:
        topic: topic name.
        type_name: message type, e.g. ``nav_msgs/msg/Odometry``.
        log_time_ns: log times [ns], one per message.
        messages: the decoded messages (rosbags dataclasses).
    """

    topic: str
    type_name: str
    log_time_ns: tuple[int, ...]
    messages: tuple


def read_topics(bag: Path, topics: Iterable[str], required: Iterable[str] = ()) -> dict:
    """Decode ``topics`` of the bag folder ``bag``.

    Args:
        bag: a rosbag2 folder (``metadata.yaml`` and its ``.mcap`` file).
        topics: topics to decode; absent ones are left out of the result.
        required: topics that must be present with at least one message.

    Returns:
        dict topic -> :class:`TopicMessages`.

    Raises:
        AnalysisError: the bag is unreadable or a required topic is missing or empty.
    """
    from rosbags.highlevel import AnyReader

    bag = Path(bag)
    wanted = set(topics) | set(required)
    raw: dict[str, tuple[str, list, list]] = {}
    try:
        with AnyReader([bag]) as reader:
            present = {c.topic: c for c in reader.connections}
            missing = [t for t in required if t not in present or present[t].msgcount == 0]
            if missing:
                raise AnalysisError(bag, f"missing topic(s) {', '.join(sorted(missing))} "
                                    f"(the bag has: {', '.join(sorted(present)) or 'none'})")
            conns = [c for c in reader.connections if c.topic in wanted]
            for c in conns:
                raw.setdefault(c.topic, (c.msgtype, [], []))
            for conn, log_ns, data in reader.messages(connections=conns):
                _, times, msgs = raw[conn.topic]
                times.append(log_ns)
                msgs.append(reader.deserialize(data, conn.msgtype))
    except AnalysisError:
        raise
    except Exception as exc:  # rosbags raises many types (format, CDR, schema, OS)
        raise AnalysisError(bag, f"cannot read the bag: {type(exc).__name__}: {exc}") from exc
    return {t: TopicMessages(t, ty, tuple(times), tuple(msgs))
            for t, (ty, times, msgs) in raw.items()}


def stamp_ns(msg) -> int:
    """``header.stamp`` of a decoded message [ns]."""
    s = msg.header.stamp
    return int(s.sec) * 1_000_000_000 + int(s.nanosec)
