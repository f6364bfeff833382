"""The URDF as a viewer loads it: mesh paths made absolute ``file://`` URIs."""

import re
from collections.abc import Sequence
from pathlib import Path

from controller_pkg.errors import ModelLoadError

_FILENAME = re.compile(r'(filename\s*=\s*)(["\'])(.*?)\2')


def resolve_mesh_uri(uri: str, urdf_dir: Path, package_dirs: Sequence[str]) -> str:
    """``file://`` URI of a mesh path of the URDF (package://, file://, relative or absolute).

    ``package://pkg/rest`` is looked up as ``<dir>/pkg/rest`` in each of ``package_dirs`` (the
    folders Pinocchio resolves it with), first match wins; a path found nowhere is kept as is
    (a viewer may still resolve it, e.g. Foxglove from its ROS_PACKAGE_PATH setting).
    """
    if uri.startswith("package://"):
        rest = uri[len("package://"):]
        for folder in package_dirs:
            path = Path(folder) / rest
            if path.is_file():
                return path.resolve().as_uri()
        return uri
    if uri.startswith("file://"):
        return uri
    if "://" in uri:
        return uri  # http(s) and the like: the viewer fetches it
    path = Path(uri) if Path(uri).is_absolute() else urdf_dir / uri
    return path.resolve().as_uri() if path.is_file() else uri


def robot_description(urdf_path: str, package_dirs: Sequence[str]) -> str:
    """The URDF text with every mesh ``filename`` rewritten by :func:`resolve_mesh_uri`.

    Raises:
        ModelLoadError: the URDF cannot be read.
    """
    try:
        text = Path(urdf_path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ModelLoadError(f"cannot read URDF {urdf_path}: {exc}") from exc
    urdf_dir = Path(urdf_path).resolve().parent

    def rewrite(match: re.Match) -> str:
        uri = resolve_mesh_uri(match.group(3), urdf_dir, package_dirs)
        return f"{match.group(1)}{match.group(2)}{uri}{match.group(2)}"

    return _FILENAME.sub(rewrite, text)
