r"""Topics a recorder subscribes to before any publisher exists: ``"/name:pkg/msg/Type"``.

A recorder that waits for discovery loses what a publisher sends before it is discovered (the
first commands of a controller started late). Naming the topic and its type up front lets the
subscription exist first, so that

.. math:: \text{recorded}(\text{topic}) = \text{sent}(\text{topic})
    \quad\text{from the first message on,}

provided the subscription is in the graph before the publisher is created.
"""

import re
from collections.abc import Iterable
from dataclasses import dataclass

from controller_pkg.errors import ConfigurationError
from controller_pkg.recording.message_definition import split_type_name

#: An absolute ROS topic name: ``/`` separated tokens of letters, digits and ``_``, each
#: starting with a letter or ``_`` (no ``~``, no ``{}`` substitution, no trailing ``/``).
_TOPIC_NAME = re.compile(r"^(/[A-Za-z_][A-Za-z0-9_]*)+$")
_FULL_TYPE_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*/msg/[A-Z][A-Za-z0-9]*$")


@dataclass(frozen=True)
class ExpectedTopic:
    """A topic to subscribe to up front.

    Attributes:
        name: absolute topic name, e.g. ``/joint_commands``.
        type_name: message type, ``pkg/msg/Type``.
    """

    name: str
    type_name: str


def parse_expected_topic(entry: str, parameter: str = "expected_topics") -> ExpectedTopic:
    """Parse one ``"/name:pkg/msg/Type"`` entry.

    Args:
        entry: the entry as written in the parameter.
        parameter: parameter name used in the error message.

    Raises:
        ConfigurationError: the entry is not of that form (the message names the entry).
    """
    text = entry.strip()
    name, sep, type_name = text.partition(":")
    name, type_name = name.strip(), type_name.strip()
    if not sep or not name or not type_name:
        raise ConfigurationError(parameter, f"'{entry}' is not of the form "
                                 "'/topic:pkg/msg/Type' (e.g. "
                                 "'/joint_commands:sensor_msgs/msg/JointState')")
    if not _TOPIC_NAME.match(name):
        raise ConfigurationError(parameter, f"'{entry}': '{name}' is not an absolute topic name "
                                 "(/ separated tokens of letters, digits and _)")
    try:
        split_type_name(type_name)
    except ValueError as exc:
        raise ConfigurationError(parameter, f"'{entry}': {exc}") from exc
    if not _FULL_TYPE_NAME.match(type_name):
        raise ConfigurationError(parameter, f"'{entry}': write the type in full, "
                                 f"pkg/msg/Type (got '{type_name}')")
    return ExpectedTopic(name=name, type_name=type_name)


def parse_expected_topics(entries: Iterable[str],
                          parameter: str = "expected_topics") -> tuple[ExpectedTopic, ...]:
    """Parse every entry; a topic may appear once.

    Args:
        entries: ``"/name:pkg/msg/Type"`` strings.
        parameter: parameter name used in the error messages.

    Returns:
        The topics, in the order given.

    Raises:
        ConfigurationError: a malformed entry, or a topic listed twice.
    """
    topics: dict[str, ExpectedTopic] = {}
    for entry in entries:
        topic = parse_expected_topic(str(entry), parameter)
        if topic.name in topics:
            raise ConfigurationError(parameter, f"'{topic.name}' is listed twice")
        topics[topic.name] = topic
    return tuple(topics.values())
