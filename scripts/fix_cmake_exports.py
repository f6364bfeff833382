"""Point the ROS wheels' exported CMake targets at this interpreter's include dirs.

The rosidl generator wheels export ``*generator_pyExport.cmake`` files naming the wheel builder's
paths (``/opt/python/cp311-cp311/...``); CMake's generate step fails on "non-existent path"
until they name this interpreter's Python include dir and numpy's.
"""

import glob
import os
import sys
import sysconfig

import numpy

BUILDER_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
BUILDER_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def main() -> int:
    """Rewrite the export files in place; print what changed."""
    prefix = sys.prefix
    pattern = os.path.join(prefix, "share", "*", "cmake", "*generator_pyExport.cmake")
    files = glob.glob(pattern)
    if not files:
        print(f"no files match {pattern}: are the rosidl generator wheels installed?")
        return 1
    replacements = {
        BUILDER_PYTHON_INCLUDE: sysconfig.get_paths()["include"],
        BUILDER_NUMPY_INCLUDE: numpy.get_include(),
    }
    changed = 0
    for path in files:
        with open(path, encoding="utf-8") as f:
            text = f.read()
        fixed = text
        for old, new in replacements.items():
            fixed = fixed.replace(old, new)
        if fixed != text:
            with open(path, "w", encoding="utf-8") as f:
                f.write(fixed)
            changed += 1
    print(f"{changed} of {len(files)} export files patched" if changed else "already patched")
    return 0


if __name__ == "__main__":
    sys.exit(main())
