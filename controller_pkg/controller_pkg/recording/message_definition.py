"""Full ros2msg definitions of message types, concatenated as rosbag2 writes them in MCAP.

The text of a type is its ``.msg`` file, then for each dependency (depth first, each once, in
sorted order of the names as written) a separator line of 80 ``=``, ``MSG: pkg/Type`` and that
type's ``.msg`` text. Definitions come from ``<prefix>/share/<pkg>/msg/<Type>.msg`` of the
prefixes of ``AMENT_PREFIX_PATH``; the type hash (RIHS01) from the ``.json`` beside them.
"""

import json
import os
import re
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from controller_pkg.recording.errors import DefinitionNotFound

SEPARATOR = "=" * 80 + "\n"
SCHEMA_ENCODING = "ros2msg"
# Field types of a .msg text ("foo_msgs/Bar" in "foo_msgs/Bar[] bar"), rosbag2's expression.
_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
})
_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_NAME})/(?:({_NAME})/)?({_NAME})$")


@dataclass(frozen=True)
class MessageDefinition:
    """The definition of one message type, ready to be an MCAP schema.

    Attributes:
        type_name: full type name, e.g. ``sensor_msgs/msg/JointState`` (the schema name).
        text: the concatenated ros2msg text (the schema data).
        type_hash: the RIHS01 type description hash, or "" when not found.
        has_header: True when the first field is a ``std_msgs/Header`` (its stamp is then the
            first 8 bytes of the CDR payload).
    """

    type_name: str
    text: str
    type_hash: str = ""
    has_header: bool = False


def split_type_name(type_name: str) -> tuple[str, str, str]:
    """Split ``pkg/msg/Type`` or ``pkg/Type`` into (package, namespace, type).

    Raises:
        ValueError: the name has neither form.
    """
    match = _TYPE_NAME.match(type_name.strip())
    if not match:
        raise ValueError(f"not a message type name: '{type_name}' (expected pkg/msg/Type)")
    return match.group(1), match.group(2) or "msg", match.group(3)


def msg_dependencies(text: str, package: str) -> list[str]:
    """Names of the non-primitive field types of a .msg text, sorted, as ``pkg/Type``."""
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        deps.add(name if "/" in name else f"{package}/{name}")
    return sorted(deps)


def first_field_is_header(text: str) -> bool:
    """True when the first field (not a comment nor a constant) of a .msg text is a Header."""
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        constant = len(parts) >= 2 and (
            "=" in parts[1] or (len(parts) > 2 and parts[2].startswith("="))
        )
        if constant:  # "uint8 NAME=1" or "uint8 NAME = 1"
            continue
        return parts[0] in ("std_msgs/Header", "Header", "std_msgs/msg/Header")
    return False


def header_stamp_ns(data: bytes) -> int | None:
    """The ``header.stamp`` [ns] of a CDR message whose first field is a std_msgs/Header.

    Returns:
        The stamp in nanoseconds, or None when the payload is too short.
    """
    if len(data) < 12:
        return None
    endian = "<" if data[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(endian + "iI", data, 4)
    return sec * 1_000_000_000 + nanosec


def ament_prefixes() -> list[Path]:
    """The prefixes of ``AMENT_PREFIX_PATH`` (then ``VIRTUAL_ENV``), in search order."""
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    venv = os.environ.get("VIRTUAL_ENV")
    if venv and Path(venv) not in prefixes:
        prefixes.append(Path(venv))
    return prefixes


class MessageDefinitionSource:
    """Finds and caches the full definitions of message types in the ament prefixes.

    Args:
        prefixes: install prefixes to search; default :func:`ament_prefixes`.
    """

    def __init__(self, prefixes: Sequence[Path] | None = None):
        self.prefixes = [Path(p) for p in (ament_prefixes() if prefixes is None else prefixes)]
        self._texts: dict[tuple[str, str, str], str] = {}
        self._definitions: dict[str, MessageDefinition] = {}

    def _share(self, package: str) -> list[Path]:
        marked = [p / "share" / package for p in self.prefixes
                  if (p / "share/ament_index/resource_index/packages" / package).exists()]
        plain = [p / "share" / package for p in self.prefixes if (p / "share" / package).is_dir()]
        return marked + [p for p in plain if p not in marked]

    def _file(self, type_name: str, suffix: str) -> Path | None:
        package, namespace, name = split_type_name(type_name)
        for share in self._share(package):
            path = share / namespace / f"{name}{suffix}"
            if path.is_file():
                return path
        return None

    def msg_text(self, type_name: str) -> str:
        """The text of the .msg file of one type (no dependencies).

        Raises:
            DefinitionNotFound: no prefix has the file.
        """
        key = split_type_name(type_name)
        if key not in self._texts:
            path = self._file(type_name, ".msg")
            if path is None:
                raise DefinitionNotFound(type_name, self.prefixes)
            self._texts[key] = path.read_text(encoding="utf-8")
        return self._texts[key]

    def type_hash(self, type_name: str) -> str:
        """The RIHS01 hash of a type from its .json type description, or "" if absent."""
        path = self._file(type_name, ".json")
        if path is None:
            return ""
        package, namespace, name = split_type_name(type_name)
        full = f"{package}/{namespace}/{name}"
        try:
            hashes = json.loads(path.read_text(encoding="utf-8")).get("type_hashes", [])
        except (OSError, ValueError):
            return ""
        for entry in hashes:
            if entry.get("type_name") == full:
                return str(entry.get("hash_string", ""))
        return ""

    def full_text(self, type_name: str) -> str:
        """The concatenated definition of a type and its dependencies (rosbag2's layout).

        Raises:
            DefinitionNotFound: the type or one of its dependencies has no .msg file.
        """
        seen: set[str] = set()

        def append(name: str, depth: int) -> str:
            if depth <= 0:
                raise DefinitionNotFound(name, ["(recursion too deep)"])
            text = self.msg_text(name)
            out = text
            for dep in msg_dependencies(text, split_type_name(name)[0]):
                if dep not in seen:
                    seen.add(dep)
                    out += "\n" + SEPARATOR + f"MSG: {dep}\n" + append(dep, depth - 1)
            return out

        return append(type_name, 50)

    def get(self, type_name: str) -> MessageDefinition:
        """The :class:`MessageDefinition` of a type (cached).

        Raises:
            DefinitionNotFound: the type or a dependency has no .msg file.
        """
        if type_name not in self._definitions:
            text = self.full_text(type_name)
            self._definitions[type_name] = MessageDefinition(
                type_name=type_name, text=text, type_hash=self.type_hash(type_name),
                has_header=first_field_is_header(self.msg_text(type_name)),
            )
        return self._definitions[type_name]
