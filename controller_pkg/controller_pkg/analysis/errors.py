"""Errors of the analysis: each names the file and what is missing or wrong in it."""

from controller_pkg.errors import ControllerError


class AnalysisError(ControllerError):
    """A run cannot be analysed (no bag, unreadable bag, missing topic, bad scenario).

    Attributes:
        path: the file or folder concerned.
    """

    def __init__(self, path, message: str):
        self.path = str(path)
        super().__init__(f"{self.path}: {message}")
