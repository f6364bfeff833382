"""Checks of configuration keys and of ROS params files, shared by every node (no ROS import).

rcl reads ``--params-file FILE`` itself, with two traps: a file whose node key is misspelled
(``qp_controler:``) is silently ignored, the node then running on its defaults; malformed
YAML fails inside ``rclpy.init`` with a traceback. :func:`check_arguments` reads the same files
first and raises one :class:`~controller_pkg.errors.ParamsFileError` naming the file, the line
and what is wrong. :func:`unknown_key_message` words every "unknown key" error the same way,
with the closest allowed key.
"""

import difflib
import fnmatch
from collections.abc import Iterable, Mapping, Sequence

import yaml

from controller_pkg.errors import ParamsFileError

#: Parameters every ROS node takes, whatever its own table says.
ROS_PARAMETERS = ("use_sim_time",)

#: Longest list of allowed keys an error message spells out.
MAX_LISTED = 20


def unknown_key_message(key: str, allowed: Iterable[str], what: str = "parameter") -> str:
    """``unknown parameter; did you mean 'tasks'? allowed: ...`` for a key not in ``allowed``.

    A long list is cut to the keys of the same group (``servo.*`` for ``servo.legs.kpp``).
    """
    allowed = sorted(allowed)
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
    hint = f"; did you mean '{close[0]}'?" if close else ""
    if len(allowed) > MAX_LISTED:
        group = key.split(".", maxsplit=1)[0] + "."
        same = [k for k in allowed if k.startswith(group)]
        listed = (", ".join(same) if same and len(same) <= MAX_LISTED
                  else f"{len(allowed)} names, see the node's documentation")
    else:
        listed = ", ".join(allowed)
    return f"unknown {what}{hint} allowed: {listed}"


def unknown_keys(keys: Iterable[str], known: Iterable[str], prefixes: Iterable[str] = ()
                 ) -> list[str]:
    """The keys that are neither in ``known``, nor ROS's own, nor under one of ``prefixes``."""
    known, prefixes = set(known) | set(ROS_PARAMETERS), tuple(prefixes)
    return sorted(k for k in keys if k not in known and k.split(".")[0] not in prefixes)


def params_files(args: Sequence[str]) -> list[str]:
    """The files of ``--params-file FILE`` in the ROS arguments of a command line."""
    files, in_ros = [], False
    for i, arg in enumerate(args):
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg == "--params-file" and i + 1 < len(args):
            files.append(args[i + 1])
    return files


def node_name(args: Sequence[str], default: str) -> str:
    """The node's name after a ``-r __node:=NAME`` remapping, else ``default``."""
    name = default
    for i, arg in enumerate(args[:-1]):
        if arg in ("-r", "--remap") and args[i + 1].startswith("__node:="):
            name = args[i + 1].split(":=", 1)[1]
    return name


def matches_node(key: str, name: str) -> bool:
    """Whether a params-file top-level key applies to node ``name`` (any namespace).

    rcl's forms: ``name``, ``/name``, ``/ns/name``, ``/**``, ``/**/name``, ``*`` wildcards.
    """
    last = str(key).rstrip("/").rsplit("/", 1)[-1]
    return last == "**" or fnmatch.fnmatchcase(name, last.replace("**", "*"))


def check_params_file(path: str, name: str) -> dict:
    """Read a params file as rcl will; return the ``ros__parameters`` that apply to ``name``.

    Raises:
        ParamsFileError: unreadable file, malformed YAML (with its line), not a node-keyed
            mapping, or no key for this node (naming the keys found).
    """
    try:
        with open(path, encoding="utf-8") as f:
            tree = yaml.safe_load(f)
    except OSError as exc:
        raise ParamsFileError(path, f"cannot read it: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        context, start = getattr(exc, "context", None), getattr(exc, "context_mark", None)
        if context and start is not None:  # e.g. the unclosed '[' that the error is about
            problem += f" ({context} on line {start.line + 1})"
        raise ParamsFileError(path, f"malformed YAML: {problem}",
                              mark.line + 1 if mark is not None else None) from None
    if not isinstance(tree, Mapping) or not tree:
        raise ParamsFileError(path, "must map node names to {ros__parameters: {...}}, got "
                              f"{type(tree).__name__}")
    found = [k for k in tree if matches_node(k, name)]
    if not found:
        keys = ", ".join(repr(str(k)) for k in tree)
        close = difflib.get_close_matches(name, [str(k).strip("/") for k in tree], n=1)
        hint = f" ('{close[0]}' misspelt?)" if close else ""
        raise ParamsFileError(path, f"no section for node '{name}' (or '/**'): the file has "
                              f"{keys}{hint}; rcl would ignore the whole file")
    params = {}
    for key in found:
        section = tree[key]
        if not isinstance(section, Mapping) or set(section) != {"ros__parameters"}:
            got = list(section) if isinstance(section, Mapping) else type(section).__name__
            raise ParamsFileError(path, f"'{key}' must hold exactly 'ros__parameters', got "
                                  f"{got}")
        params.update(section["ros__parameters"] or {})
    return params


def check_arguments(args: Sequence[str], default_name: str) -> None:
    """Check every params file of a command line for the node (see :func:`check_params_file`).

    Raises:
        ParamsFileError: the first problem found.
    """
    name = node_name(args, default_name)
    for path in params_files(args):
        check_params_file(path, name)
