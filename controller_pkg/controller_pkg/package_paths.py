r"""``package://NAME/path`` URIs of robot descriptions, resolved to files without ROS.

A URDF names its meshes ``package://NAME/...``; a params file may name the URDF the same way,
so that it does not depend on where a wheel installed it. ``package://NAME/rest`` is the file
``DIR/NAME/rest`` of the first folder DIR of the search path that has it. The search path is
the given folders, then the default ones:

- ``<prefix>/share`` of every ``AMENT_PREFIX_PATH`` entry (ROS packages, colcon workspaces);
- ``cmeel.prefix/share`` of the interpreter's site-packages (the robots of
  ``example-robot-data`` and the other cmeel wheels: ``package://example-robot-data/...``).
"""

import os
import site
import sys
from collections.abc import Sequence

from controller_pkg.errors import ModelLoadError

PACKAGE_SCHEME = "package://"


def default_package_dirs() -> list[str]:
    """The folders searched after the given ones, those that exist, in order."""
    dirs = [os.path.join(p, "share")
            for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    for sp in [*site.getsitepackages(), *sys.path]:
        dirs.append(os.path.join(sp, "cmeel.prefix", "share"))
    seen, out = set(), []
    for d in dirs:
        if d not in seen and os.path.isdir(d):
            seen.add(d)
            out.append(d)
    return out


def package_search_path(package_dirs: Sequence[str] = ()) -> list[str]:
    """The given folders then the default ones (see the module docstring)."""
    return [*package_dirs, *(d for d in default_package_dirs() if d not in package_dirs)]


def resolve_package_uri(path: str, package_dirs: Sequence[str] = ()) -> str:
    """A file path for ``path``: ``package://NAME/rest`` resolved, any other path unchanged.

    Raises:
        ModelLoadError: a ``package://`` URI that no folder of the search path resolves, with
            the folders that were searched.
    """
    if not path.startswith(PACKAGE_SCHEME):
        return path
    relative = path[len(PACKAGE_SCHEME):]
    search = package_search_path(package_dirs)
    for folder in search:
        candidate = os.path.join(folder, relative)
        if os.path.isfile(candidate):
            return candidate
    raise ModelLoadError(f"{path} not found in the package folders "
                         f"[{', '.join(search) or 'none'}]; add its parent folder to "
                         "robot.package_dirs or install the package")
