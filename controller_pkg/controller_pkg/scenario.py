"""Scenario files (``scenarios/*.yaml``): load, validate, resolve formulations, give node params.

The format is documented in ``scenarios/README.md``. Everything here is plain Python: the
runner (``controller_pkg.ros.scenario_runner``) turns a :class:`Scenario` into nodes, and the
analysis reads the resolved copy written next to the bag.
"""

import copy
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from controller_pkg.errors import ConfigurationError
from controller_pkg.formulations import FORMULATIONS
from controller_pkg.robot_params import find_robot_file, load_robot_params, merged

_KEYS = ("name", "description", "duration", "robot", "formulation", "formulations", "sim",
         "controller", "timeline", "analysis")
_EVENT_KINDS = ("posture", "target", "bound")


@dataclass(frozen=True)
class Event:
    """One timeline event at ``t`` [s] after control starts.

    Attributes:
        t: time after state 0 in [s].
        kind: "posture" (joint targets), "target" (a task set-point) or "bound".
        task: task name ("posture" for posture events), or None for bound events.
        joints: joint targets by name [rad] (posture events).
        point: world point [m] (target events).
        constraint: constraint name (bound events).
        row: constraint row, -1 for all (bound events).
        value: new bound (bound events).
        rate: ramp rate [unit/s], 0 for a step (bound events).
    """

    t: float
    kind: str
    task: str | None = None
    joints: Mapping[str, float] | None = None
    point: tuple[float, ...] | None = None
    constraint: str | None = None
    row: int = -1
    value: float = 0.0
    rate: float = 0.0


@dataclass(frozen=True)
class Scenario:
    """A validated scenario with its formulation resolved.

    Attributes:
        name: scenario name.
        description: free text.
        duration: sim time to run after state 0 in [s].
        formulation: the formulation constraints marked ``selected`` use.
        sim: sim_bridge parameters (nested).
        controller: qp_controller parameters (nested), formulation applied.
        timeline: events sorted by time.
        analysis: analysis options.
        source: the file it came from.
    """

    name: str
    description: str
    duration: float
    formulation: str
    sim: dict
    controller: dict
    timeline: tuple[Event, ...]
    analysis: dict
    source: str = ""

    def to_dict(self) -> dict:
        """The resolved scenario as written next to a bag (``scenario.yaml``)."""
        return {
            "name": self.name, "description": self.description, "duration": self.duration,
            "formulation": self.formulation, "sim": self.sim, "controller": self.controller,
            "timeline": [_event_dict(e) for e in self.timeline], "analysis": self.analysis,
        }


def _event_dict(e: Event) -> dict:
    if e.kind == "posture":
        return {"t": e.t, "posture": dict(e.joints)}
    if e.kind == "target":
        return {"t": e.t, "target": e.task, "point": list(e.point)}
    return {"t": e.t, "bound": e.constraint, "row": e.row, "value": e.value, "rate": e.rate}


def _finite(value, where: str, low=-np.inf, high=np.inf) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise ConfigurationError(where, f"must be a finite number, got {value!r}")
    if not low <= value <= high:
        raise ConfigurationError(where, f"{value} out of range [{low}, {high}]")
    return float(value)


def _vector3(value, where: str) -> tuple[float, ...]:
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ConfigurationError(where, f"must be [x, y, z] in [m], got {value!r}")
    return tuple(_finite(x, f"{where}[{i}]") for i, x in enumerate(value))


def parse_event(raw, index: int, duration: float) -> Event:
    """One timeline entry, validated (errors name ``timeline[index].field``)."""
    where = f"timeline[{index}]"
    if not isinstance(raw, Mapping):
        raise ConfigurationError(where, f"must be a mapping, got {raw!r}")
    t = _finite(raw.get("t"), f"{where}.t", 0.0, duration)
    kinds = [k for k in _EVENT_KINDS if k in raw]
    if len(kinds) != 1:
        raise ConfigurationError(where, f"needs exactly one of {', '.join(_EVENT_KINDS)}")
    kind = kinds[0]
    allowed = {"posture": ("t", "posture"), "target": ("t", "target", "point"),
               "bound": ("t", "bound", "row", "value", "rate")}[kind]
    unknown = sorted(set(raw) - set(allowed))
    if unknown:
        raise ConfigurationError(f"{where}.{unknown[0]}",
                                 f"unknown field for a {kind} event; allowed: {allowed}")
    if kind == "posture":
        joints = raw["posture"]
        if not isinstance(joints, Mapping) or not joints:
            raise ConfigurationError(f"{where}.posture", "must map joint names to [rad]")
        return Event(t, "posture", task="posture", joints={
            str(n): _finite(v, f"{where}.posture.{n}") for n, v in joints.items()})
    if kind == "target":
        return Event(t, "target", task=str(raw["target"]),
                     point=_vector3(raw.get("point"), f"{where}.point"))
    row = raw.get("row", -1)
    if isinstance(row, bool) or not isinstance(row, int) or row < -1:
        raise ConfigurationError(f"{where}.row", f"must be an integer >= -1, got {row!r}")
    return Event(t, "bound", constraint=str(raw["bound"]), row=row,
                 value=_finite(raw.get("value"), f"{where}.value"),
                 rate=_finite(raw.get("rate", 0.0), f"{where}.rate", 0.0))


def _resolve_formulation(controller: dict, formulations: Mapping, formulation: str) -> dict:
    controller = copy.deepcopy(controller)
    for name, c in (controller.get("constraints") or {}).items():
        if not isinstance(c, Mapping):
            raise ConfigurationError(f"controller.constraints.{name}", "must be a mapping")
        if c.get("formulation") == "selected":
            if formulation not in formulations:
                raise ConfigurationError(
                    "formulation", f"'{formulation}' has no parameters in formulations "
                    f"(this scenario runs with: {', '.join(formulations)})")
            c["formulation"] = copy.deepcopy(dict(formulations[formulation]))
    return controller


def load_scenario(path, formulation: str | None = None) -> Scenario:
    """Load and validate a scenario file; ``formulation`` overrides the file's.

    Raises:
        ConfigurationError: naming the field (``timeline[2].t``, ``duration``, ...).
    """
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigurationError(str(path), f"cannot read the scenario: {exc}") from exc
    return parse_scenario(raw, formulation, source=str(path))


def parse_scenario(raw, formulation: str | None = None, source: str = "") -> Scenario:
    """A Scenario from the parsed YAML (see :func:`load_scenario`)."""
    if not isinstance(raw, Mapping):
        raise ConfigurationError("scenario", "the file must hold a mapping")
    unknown = sorted(set(raw) - set(_KEYS))
    if unknown:
        raise ConfigurationError(unknown[0], f"unknown field; allowed: {', '.join(_KEYS)}")
    name = raw.get("name")
    if not isinstance(name, str) or not re.fullmatch(r"[a-z0-9_]+", name):
        raise ConfigurationError("name", f"required, [a-z0-9_]+, got {name!r}")
    duration = _finite(raw.get("duration"), "duration", 0.0, 3600.0)
    if duration <= 0.0:
        raise ConfigurationError("duration", "must be > 0 [s]")
    formulations = raw.get("formulations") or {}
    if not isinstance(formulations, Mapping):
        raise ConfigurationError("formulations", "must map formulation names to parameters")
    for key, params in formulations.items():
        if key not in FORMULATIONS or not isinstance(params, Mapping) \
                or params.get("type") != key:
            raise ConfigurationError(f"formulations.{key}",
                                     f"must be one of {', '.join(FORMULATIONS)} with type: {key}")
    selected = formulation or raw.get("formulation") or next(iter(formulations), "")
    for section in ("sim", "controller", "analysis"):
        if not isinstance(raw.get(section) or {}, Mapping):
            raise ConfigurationError(section, "must be a mapping")
    sim, controller = raw.get("sim") or {}, raw.get("controller") or {}
    if raw.get("robot") is not None:
        if not isinstance(raw["robot"], str):
            raise ConfigurationError("robot", f"must be a params file path, got {raw['robot']!r}")
        robot = load_robot_params(find_robot_file(raw["robot"], Path(source or ".").parent))
        sim, controller = merged(robot.sim, sim), merged(robot.controller, controller)
    controller = _resolve_formulation(controller, formulations, selected)
    timeline = raw.get("timeline") or []
    if not isinstance(timeline, list):
        raise ConfigurationError("timeline", "must be a list of events")
    events = sorted((parse_event(e, i, duration) for i, e in enumerate(timeline)),
                    key=lambda e: e.t)
    tasks = set((controller.get("tasks") or {}).keys()) | {"posture"}
    constraints = set((controller.get("constraints") or {}).keys())
    for i, e in enumerate(events):
        if e.kind == "target" and e.task not in tasks:
            raise ConfigurationError(f"timeline[{i}].target",
                                     f"unknown task '{e.task}'; tasks: {sorted(tasks)}")
        if e.kind == "bound" and e.constraint not in constraints:
            raise ConfigurationError(f"timeline[{i}].bound", f"unknown constraint "
                                     f"'{e.constraint}'; constraints: {sorted(constraints)}")
    return Scenario(name, str(raw.get("description") or "").strip(), duration, selected,
                    dict(sim), controller, tuple(events),
                    dict(raw.get("analysis") or {}), source)


def node_parameters(node_name: str, params: Mapping) -> dict:
    """A node-keyed params-file dict, lists of pairs flattened for ROS."""
    return {node_name: {"ros__parameters": _flatten_pairs(copy.deepcopy(dict(params)))}}


def _flatten_pairs(tree):
    if isinstance(tree, dict):
        return {k: (_flat_list(v) if k in ("pairs", "vertices") else _flatten_pairs(v))
                for k, v in tree.items()}
    if isinstance(tree, list) and any(isinstance(x, float) for x in tree) \
            and all(isinstance(x, int | float) and not isinstance(x, bool) for x in tree):
        return [float(x) for x in tree]  # ROS arrays are of one type: [0, 0.1] -> doubles
    return tree


def _flat_list(value):
    if isinstance(value, list) and value and isinstance(value[0], list | tuple):
        value = [x for pair in value for x in pair]
    return _flatten_pairs(value)
