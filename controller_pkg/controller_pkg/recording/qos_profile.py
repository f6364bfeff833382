"""QoS profiles as rosbag2 stores them: YAML in channel metadata and in metadata.yaml (v9).

Plain Python (no rclpy): the nodes convert ``rclpy.qos.QoSProfile`` to and from
:class:`QosProfile`.
"""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

import yaml

#: RMW_DURATION_INFINITE [ns]: rosbag2 writes it as sec 9223372036, nsec 854775807.
INFINITE_NS = 2**63 - 1

# Integer codes of the rmw enums, as rosbag2 metadata up to version 8 stores them.
_HISTORY = {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"}
_RELIABILITY = {
    0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown", 4: "best_available",
}
_DURABILITY = {
    0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown", 4: "best_available",
}
_LIVELINESS = {
    0: "system_default", 1: "automatic", 2: "manual_by_node", 3: "manual_by_topic",
    4: "unknown", 5: "best_available",
}


def _policy(value, codes: dict[int, str]) -> str:
    if isinstance(value, bool):
        return "unknown"
    if isinstance(value, int):
        return codes.get(value, "unknown")
    text = str(value).strip().lower()
    return text if text in codes.values() else "unknown"


def _duration_ns(node) -> int:
    if not isinstance(node, dict):
        return INFINITE_NS
    ns = int(node.get("sec", 0)) * 1_000_000_000 + int(node.get("nsec", 0))
    return min(ns, INFINITE_NS)


def _duration_node(ns: int) -> dict[str, int]:
    ns = min(max(int(ns), 0), INFINITE_NS)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


@dataclass(frozen=True)
class QosProfile:
    """One offered QoS profile, with the policy names rosbag2 uses (lower case).

    Attributes:
        history: ``keep_last``, ``keep_all``, ``system_default`` or ``unknown`` (DDS does not
            propagate the history of a remote publisher: discovered profiles say ``unknown``).
        depth: history depth (0 when unknown).
        reliability: ``reliable``, ``best_effort``, ``system_default``, ``best_available``.
        durability: ``volatile``, ``transient_local``, ``system_default``, ``best_available``.
        deadline_ns: deadline [ns]; ``INFINITE_NS`` for none.
        lifespan_ns: lifespan [ns]; ``INFINITE_NS`` for none.
        liveliness: ``automatic``, ``manual_by_topic``, ``system_default``...
        liveliness_lease_duration_ns: lease duration [ns]; ``INFINITE_NS`` for none.
        avoid_ros_namespace_conventions: the rmw flag of that name.
    """

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"
    deadline_ns: int = INFINITE_NS
    lifespan_ns: int = INFINITE_NS
    liveliness: str = "system_default"
    liveliness_lease_duration_ns: int = INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    def to_dict(self) -> dict:
        """The profile as rosbag2 (metadata version 9) encodes it, keys in rosbag2's order."""
        return {
            "history": self.history,
            "depth": int(self.depth),
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": _duration_node(self.deadline_ns),
            "lifespan": _duration_node(self.lifespan_ns),
            "liveliness": self.liveliness,
            "liveliness_lease_duration": _duration_node(self.liveliness_lease_duration_ns),
            "avoid_ros_namespace_conventions": bool(self.avoid_ros_namespace_conventions),
        }

    @classmethod
    def from_dict(cls, node: dict) -> "QosProfile":
        """Parse one profile of metadata version 8 (integer codes) or 9 (names)."""
        return cls(
            history=_policy(node.get("history", "unknown"), _HISTORY),
            depth=int(node.get("depth", 0) or 0),
            reliability=_policy(node.get("reliability", "unknown"), _RELIABILITY),
            durability=_policy(node.get("durability", "unknown"), _DURABILITY),
            deadline_ns=_duration_ns(node.get("deadline")),
            lifespan_ns=_duration_ns(node.get("lifespan")),
            liveliness=_policy(node.get("liveliness", "unknown"), _LIVELINESS),
            liveliness_lease_duration_ns=_duration_ns(node.get("liveliness_lease_duration")),
            avoid_ros_namespace_conventions=bool(
                node.get("avoid_ros_namespace_conventions", False)
            ),
        )


def dump_qos_profiles(profiles: Iterable[QosProfile]) -> str:
    """The YAML text rosbag2 writes in the ``offered_qos_profiles`` channel metadata."""
    nodes = [p.to_dict() for p in profiles]
    if not nodes:
        return ""
    return yaml.safe_dump(nodes, sort_keys=False, default_flow_style=False).rstrip("\n")


def parse_qos_profiles(value) -> list[QosProfile]:
    """Parse ``offered_qos_profiles`` given as YAML text (channel metadata, v8) or a list (v9).

    Unparseable input gives an empty list: QoS is advisory, a bag stays readable without it.
    """
    if not value:
        return []
    if isinstance(value, str):
        try:
            value = yaml.safe_load(value)
        except yaml.YAMLError:
            return []
    if not isinstance(value, list):
        return []
    return [QosProfile.from_dict(node) for node in value if isinstance(node, dict)]


def _same_compatibility(profiles: Sequence[QosProfile]) -> bool:
    first = profiles[0]
    return all(
        (p.reliability, p.durability, p.deadline_ns, p.liveliness,
         p.liveliness_lease_duration_ns)
        == (first.reliability, first.durability, first.deadline_ns, first.liveliness,
            first.liveliness_lease_duration_ns)
        for p in profiles
    )


def adapt_request_to_offers(offers: Sequence[QosProfile], depth: int) -> QosProfile:
    """The subscription profile that connects to every offer (rosbag2's rule).

    Reliable only when every publisher is reliable, transient-local only when every one is;
    history keep-last ``depth`` so bursts are queued rather than dropped.

    Args:
        offers: the profiles the publishers of the topic offer.
        depth: subscription queue depth [messages].

    Returns:
        The profile to subscribe with.
    """
    reliable = bool(offers) and all(p.reliability == "reliable" for p in offers)
    latched = bool(offers) and all(p.durability == "transient_local" for p in offers)
    return QosProfile(
        history="keep_last", depth=depth,
        reliability="reliable" if reliable or not offers else "best_effort",
        durability="transient_local" if latched else "volatile",
    )


def adapt_offer_to_recorded_offers(offers: Sequence[QosProfile], depth: int = 10) -> QosProfile:
    """The profile a replay publisher offers, from the recorded offers (rosbag2's rule).

    When every recorded offer has the same compatibility policies, the first one is reused with
    history keep-last ``depth``; otherwise (or when nothing was recorded) the default
    reliable/volatile profile. ``unknown``/``system_default`` policies become defaults.

    Args:
        offers: the recorded offered profiles of one topic.
        depth: publisher history depth [messages].

    Returns:
        The profile to publish with.
    """
    if not offers or not _same_compatibility(offers):
        return QosProfile(depth=depth)
    first = offers[0]
    return replace(
        first, history="keep_last", depth=depth,
        reliability=first.reliability if first.reliability in ("reliable", "best_effort")
        else "reliable",
        durability=first.durability if first.durability in ("volatile", "transient_local")
        else "volatile",
        liveliness=first.liveliness if first.liveliness in ("automatic", "manual_by_topic")
        else "system_default",
    )
