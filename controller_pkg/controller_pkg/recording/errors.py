"""Errors of the recording library: bags that cannot be written, read or recovered."""

from controller_pkg.errors import ControllerError


class RecordingError(ControllerError):
    """Base class of the errors of bag writing, reading and recovery."""


class BagExistsError(RecordingError):
    """The output bag folder already exists and is not empty (a bag is never overwritten)."""

    def __init__(self, path):
        self.path = path
        super().__init__(f"bag folder '{path}' exists and is not empty; choose another output")


class BagFormatError(RecordingError):
    """A bag folder or MCAP file is missing, unreadable or not in the rosbag2 layout."""


class DefinitionNotFound(RecordingError):
    """No .msg definition was found for a message type in the ament prefixes.

    Attributes:
        type_name: the type looked up, e.g. ``sensor_msgs/msg/JointState``.
    """

    def __init__(self, type_name: str, searched):
        self.type_name = type_name
        self.searched = list(searched)
        super().__init__(
            f"no .msg definition for '{type_name}' in the ament prefixes {self.searched}"
        )
