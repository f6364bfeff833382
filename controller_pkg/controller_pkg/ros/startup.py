"""Start of a node's console script: its params files checked, then rclpy initialised."""

import sys

import rclpy
from rclpy._rclpy_pybind11 import RCLError

from controller_pkg.errors import ParamsFileError
from controller_pkg.params_file import check_arguments
from controller_pkg.ros.command_line import answer_help
from controller_pkg.ros.stop_signals import StopSignals

#: Exit code of a console script whose configuration is wrong.
EXIT_CONFIGURATION = 2


def init_node_process(name: str, args=None) -> int:
    """``rclpy.init`` after :func:`~controller_pkg.params_file.check_arguments`.

    Returns:
        0, or EXIT_CONFIGURATION after printing one line naming the file and line (malformed
        YAML, no section for the node, an argument rcl refuses) instead of a traceback.
    """
    try:
        check_arguments(sys.argv if args is None else args, name)
        rclpy.init(args=args)
    except ParamsFileError as exc:
        print(f"{name}: {exc}", file=sys.stderr)
        return EXIT_CONFIGURATION
    except RCLError as exc:  # what the check above does not foresee, in one line
        print(f"{name}: {str(exc).splitlines()[0]}", file=sys.stderr)
        return EXIT_CONFIGURATION
    return 0


def start_node_process(name: str, doc: str, example: str,
                       args=None) -> tuple[int, StopSignals | None]:
    """A node's start: --help answered, params checked, rclpy up, signals taken over.

    ``--help`` prints and exits; the params files are checked; rclpy is initialised; then
    SIGINT/SIGTERM are taken from rclpy (:class:`StopSignals`).

    Returns:
        (0, the stop flag), or (EXIT_CONFIGURATION, None) after a one-line error.
    """
    answer_help(name, doc, example, args)
    code = init_node_process(name, args)
    if code:
        return code, None
    return 0, StopSignals()
