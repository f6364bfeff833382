"""A robot's params file (``robots/<robot>.yaml``): what the nodes need to know about one robot.

It is an ordinary node-keyed ROS 2 params file with a ``sim_bridge`` and a ``qp_controller``
section, so both nodes take it as it is (``--ros-args --params-file robots/g1.yaml``), and a
scenario names it (``robot: robots/g1.yaml``) to run on that robot: the scenario's own ``sim``
and ``controller`` sections are merged over it (mappings merged key by key, the scenario's
values win, lists replaced whole).
"""

import copy
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import yaml

from controller_pkg.errors import ConfigurationError

#: The node sections of a robot file, by the scenario section they feed.
NODE_SECTIONS = {"sim": "sim_bridge", "controller": "qp_controller"}


@dataclass(frozen=True)
class RobotParams:
    """The parameters of one robot, per node, nested as in a params file.

    Attributes:
        path: the file they came from.
        sim: ``sim_bridge`` parameters.
        controller: ``qp_controller`` parameters.
    """

    path: Path
    sim: dict
    controller: dict


def find_robot_file(name: str, near: Path) -> Path:
    """The file ``name`` relative to the folder ``near`` or the first of its parents that has it.

    Raises:
        ConfigurationError: (parameter ``robot``) no such file, with where it was looked for.
    """
    candidate = Path(name)
    if candidate.is_absolute():
        places = [candidate]
    else:
        folder = near.resolve()
        places = [p / candidate for p in (folder, *folder.parents)]
    for p in places:
        if p.is_file():
            return p
    raise ConfigurationError("robot", f"robot params file '{name}' not found in {near} or "
                             "its parent folders")


def load_robot_params(path: Path) -> RobotParams:
    """Read a robot params file.

    Raises:
        ConfigurationError: unreadable, or a section that is not ``<node>: {ros__parameters:
            {...}}`` for the two nodes.
    """
    try:
        raw = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigurationError("robot", f"cannot read {path}: {exc}") from exc
    if not isinstance(raw, Mapping):
        raise ConfigurationError("robot", f"{path} must hold a mapping of node names")
    unknown = sorted(set(raw) - set(NODE_SECTIONS.values()))
    if unknown:
        raise ConfigurationError(f"robot.{unknown[0]}", f"{path}: unknown node; allowed: "
                                 f"{', '.join(NODE_SECTIONS.values())}")
    sections = {}
    for key, node in NODE_SECTIONS.items():
        entry = raw.get(node) or {}
        params = entry.get("ros__parameters", {}) if isinstance(entry, Mapping) else None
        if not isinstance(params, Mapping) or set(entry) - {"ros__parameters"}:
            raise ConfigurationError(f"robot.{node}", f"{path}: must be {{ros__parameters: "
                                     "{...}}")
        sections[key] = copy.deepcopy(dict(params))
    return RobotParams(Path(path), sections["sim"], sections["controller"])


def merged(base: Mapping, override: Mapping) -> dict:
    """``override`` over ``base``: mappings merged recursively, anything else replaced."""
    out = copy.deepcopy(dict(base))
    for key, value in override.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out
