"""Python classes of ROS message types by name, imported on demand (no rclpy at import time)."""

import importlib

from controller_pkg.recording.errors import DefinitionNotFound
from controller_pkg.recording.message_definition import split_type_name


def message_class(type_name: str):
    """The generated Python class of ``pkg/msg/Type`` (imports ``pkg.msg``).

    Raises:
        DefinitionNotFound: the package is not importable or has no such type.
    """
    try:
        package, namespace, name = split_type_name(type_name)
        module = importlib.import_module(f"{package}.{namespace}")
        return getattr(module, name)
    except (ValueError, ImportError, AttributeError) as exc:
        raise DefinitionNotFound(type_name, [f"python module ({exc})"]) from exc
