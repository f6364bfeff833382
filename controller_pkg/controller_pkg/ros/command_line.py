"""``--help`` of a node's console script, answered before ROS starts.

A node takes its settings as ROS arguments (``--ros-args -p name:=value --params-file FILE``),
which rclpy parses; only the arguments before ``--ros-args`` are the script's own. ``-h`` or
``--help`` there prints the usage, the node's description and an example, and exits 0 without
``rclpy.init`` (no DDS participant, no log files).
"""

import argparse
import sys
from collections.abc import Sequence


def answer_help(prog: str, doc: str, example: str,
                args: Sequence[str] | None = None) -> None:
    """Print the help of ``prog`` and exit 0 when its own arguments ask for it.

    Args:
        prog: the console script's name.
        doc: the node module's docstring (its first paragraph is the description).
        example: one or more example command lines.
        args: the full command line, program name first (None: ``sys.argv``).
    """
    argv = list(sys.argv if args is None else args)[1:]
    own = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    if not {"-h", "--help"} & set(own):
        return
    parser = argparse.ArgumentParser(
        prog=prog, usage=f"{prog} [-h] [--ros-args [-p NAME:=VALUE ...] [--params-file FILE]]",
        description=(doc or "").strip().split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="ROS arguments (after --ros-args): -p NAME:=VALUE sets a parameter, "
               "--params-file FILE.yaml reads a node-keyed YAML, -r FROM:=TO remaps a topic.\n\n"
               "example:\n" + "\n".join(f"  {line}" for line in example.strip().splitlines()))
    parser.parse_args(["--help"])  # prints and exits 0
