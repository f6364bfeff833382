r"""The scenario's constraints rebuilt and evaluated on the ground truth ("true" h, hd, hdd).

Each constraint is rebuilt from the scenario's controller config with
``GEOMETRIES[type].from_config`` (flat ``pairs`` / ``vertices`` lists, as ROS parameters carry
them, are regrouped by two), its bound events are replayed into its :class:`Bound` at sim time
``t_e = t0 + event.t`` (``t0``: sim time of control state 0), and it is evaluated at every
ground-truth sample. With ``s`` the row's sign (h = s (value - b)):

.. math:: \dot h = s (J v - \dot b), \quad
    \ddot h = \frac{d}{dt}\left(s\, J v\right) \quad \text{(POSITION rows)}

.. math:: \dot h = \frac{d}{dt}\left(s\, x\right) - s\, \dot b \quad
    \text{(VELOCITY rows, } h = s (x - b)\text{)}

The derivatives d/dt are central finite differences on the stamps (``numpy.gradient``,
one-sided at the ends). They differentiate the robot's side only: the bound's own kinks (the
start and end of a ramp, a step) are not counted as motion of the robot. For a constant bound
this is exactly the finite difference of the true hd (POSITION) or of h (VELOCITY).
"""

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from controller_pkg.analysis.errors import AnalysisError
from controller_pkg.analysis.ground_truth import GroundTruth
from controller_pkg.constraints import (
    GEOMETRIES,
    CollisionDistance,
    ConstraintGeometry,
    ConstraintKind,
)
from controller_pkg.errors import ControllerError
from controller_pkg.kinematics import make_kinematics, update_kinematics
from controller_pkg.robot_model import RobotModel
from controller_pkg.scenario import Event, Scenario

#: Unit of h per geometry type (VELOCITY rows: unit of the bounded rate).
UNITS = {
    "distance": "m", "com_polygon": "m", "cartesian_box": "m", "field_of_view": "rad",
    "joint_position": "rad", "joint_velocity": "rad/s", "relative_velocity": "m/s",
}
_PAIRED_KEYS = ("pairs", "vertices")


@dataclass(frozen=True)
class ConstraintTrace:
    """One constraint evaluated on the ground truth; arrays have shape (N, m).

    Attributes:
        name: constraint name.
        geometry_type: config type (``distance``, ``joint_position``, ...).
        kind: POSITION or VELOCITY.
        row_names: the geometry's row names, length m.
        unit: unit of h (``UNITS``).
        formulation: formulation type of the constraint's config.
        h_d: the formulation's safety margin h_d in [unit], or None (none configured).
        t: sample times (sim) in [s], shape (N,).
        h: true h.
        hd: true h-dot in [unit/s] (see the module docstring).
        hdd: true h-ddot in [unit/s^2] (POSITION rows; NaN for VELOCITY rows).
        value: the constrained quantity (distance, joint position, rate, ...).
        value_rate: its time derivative (POSITION rows: J v; VELOCITY rows: finite difference).
        bound: the replayed bound b(t).
        bound_rate: its rate.
        sign: s per row, shape (m,): +1 lower bound, -1 upper bound.
        geometry: the rebuilt geometry (for plots: polygon normals, ...).
        witness: distance rows: the witness points on body 1 and body 2 in the world in [m],
            shape (N, m, 2, 3) (for the video's segments); None for other geometries.
    """

    name: str
    geometry_type: str
    kind: ConstraintKind
    row_names: tuple[str, ...]
    unit: str
    formulation: str
    h_d: float | None
    t: np.ndarray
    h: np.ndarray
    hd: np.ndarray
    hdd: np.ndarray
    value: np.ndarray
    value_rate: np.ndarray
    bound: np.ndarray
    bound_rate: np.ndarray
    sign: np.ndarray
    geometry: ConstraintGeometry
    witness: np.ndarray | None = None

    @property
    def n_rows(self) -> int:
        """Number of rows m."""
        return len(self.row_names)


def regroup_pairs(cfg: Mapping) -> dict:
    """A geometry config with flat ``pairs`` / ``vertices`` lists regrouped by two."""
    out = dict(cfg)
    for key in _PAIRED_KEYS:
        value = out.get(key)
        if isinstance(value, list | tuple) and value and \
                not isinstance(value[0], list | tuple):
            if len(value) % 2:
                raise AnalysisError(key, f"a flat list needs an even length, got {len(value)}")
            out[key] = [list(value[i:i + 2]) for i in range(0, len(value), 2)]
    return out


def build_geometry(robot: RobotModel, name: str, cfg: Mapping) -> ConstraintGeometry:
    """The geometry of constraint ``name`` from its controller config.

    Raises:
        AnalysisError: unknown type or a bad config, naming the constraint.
    """
    kind = cfg.get("type")
    if kind not in GEOMETRIES:
        raise AnalysisError(f"controller.constraints.{name}.type",
                            f"'{kind}' not in {', '.join(GEOMETRIES)}")
    try:
        return GEOMETRIES[kind].from_config(name, robot, regroup_pairs(cfg))
    except ControllerError as exc:
        raise AnalysisError(f"controller.constraints.{name}", str(exc)) from exc


def bound_events(scenario: Scenario, name: str, t0: float) -> list[tuple[float, Event]]:
    """The bound events of constraint ``name`` as (sim time [s], event), in time order."""
    return sorted(((t0 + e.t, e) for e in scenario.timeline
                   if e.kind == "bound" and e.constraint == name), key=lambda x: x[0])


def _row_sign(h: np.ndarray, value: np.ndarray, bound: np.ndarray) -> np.ndarray:
    """The sign s of each row, from h = s (value - bound) (least squares over the samples)."""
    d = value - bound
    s = np.sign(np.einsum("ij,ij->j", h, d))
    return np.where(s == 0.0, 1.0, s)


def replay_constraints(
    robot: RobotModel, scenario: Scenario, truth: GroundTruth, names: Sequence[str],
    t0: float,
) -> list[ConstraintTrace]:
    """Evaluate the constraints ``names`` of the scenario at every ground-truth sample.

    Args:
        robot: the robot model.
        scenario: the resolved scenario (controller config and timeline).
        truth: the ground truth.
        names: constraint names of ``scenario.controller.constraints``.
        t0: sim time of control state 0 in [s].

    Returns:
        One :class:`ConstraintTrace` per name, in order.

    Raises:
        AnalysisError: an unknown constraint, a bad config or a bad bound event.
    """
    configs = scenario.controller.get("constraints") or {}
    unknown = [n for n in names if n not in configs]
    if unknown:
        raise AnalysisError(scenario.source or "scenario",
                            f"unknown constraint(s) {unknown}; constraints: {sorted(configs)}")
    geometries = [build_geometry(robot, n, configs[n]) for n in names]
    events = [bound_events(scenario, n, t0) for n in names]
    nxt = [0] * len(names)
    N = truth.size
    cols = [dict(h=[], hd=[], value=[], bound=[], bound_rate=[], witness=[]) for _ in names]
    row_names: list[tuple[str, ...]] = [()] * len(names)
    kin = make_kinematics(robot, truth.q[0], truth.v[0])
    for i in range(N):
        t = float(truth.t[i])
        update_kinematics(robot, kin, truth.q[i], truth.v[i])
        for k, geometry in enumerate(geometries):
            while nxt[k] < len(events[k]) and events[k][nxt[k]][0] <= t + 1e-9:
                te, e = events[k][nxt[k]]
                try:
                    geometry.bound.set(e.value, e.rate, te, e.row)
                except ControllerError as exc:
                    raise AnalysisError(f"timeline (bound {e.constraint} at t={e.t})",
                                        str(exc)) from exc
                nxt[k] += 1
            rows = geometry.evaluate(robot, kin, t)
            c = cols[k]
            row_names[k] = rows.row_names
            c["h"].append(rows.h)
            c["hd"].append(rows.hd)
            c["value"].append(rows.value)
            c["bound"].append(rows.bound)
            c["bound_rate"].append(rows.bound_rate)
            if isinstance(geometry, CollisionDistance):
                c["witness"].append([(d.p1, d.p2) for d in geometry.last_distances])
    return [_trace(n, configs[n], g, r, truth.t, {key: np.array(v) for key, v in c.items()})
            for n, g, r, c in zip(names, geometries, row_names, cols, strict=True)]


def _derivative(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    if t.size < 2:
        return np.zeros_like(x)
    return np.gradient(x, t, axis=0)


def _trace(name: str, cfg: Mapping, geometry: ConstraintGeometry, row_names: tuple[str, ...],
           t: np.ndarray, a: dict) -> ConstraintTrace:
    fcfg = cfg.get("formulation") if isinstance(cfg.get("formulation"), Mapping) else {}
    h_d = fcfg.get("h_d")
    sign = _row_sign(a["h"], a["value"], a["bound"])
    if geometry.kind is ConstraintKind.POSITION:
        robot_rate = a["hd"] + sign * a["bound_rate"]  # s J v
        hd, hdd = a["hd"], _derivative(robot_rate, t)
        value_rate = sign * robot_rate
        h_d = None if h_d is None else float(h_d)
    else:
        value_rate = _derivative(a["value"], t)
        hd = sign * value_rate - sign * a["bound_rate"]
        hdd = np.full_like(hd, np.nan)
        h_d = None
    return ConstraintTrace(
        name=name, geometry_type=str(cfg.get("type")), kind=geometry.kind,
        row_names=tuple(row_names),
        unit=UNITS.get(str(cfg.get("type")), ""), formulation=str(fcfg.get("type", "")),
        h_d=h_d, t=t, h=a["h"], hd=hd, hdd=hdd, value=a["value"], value_rate=value_rate,
        bound=a["bound"], bound_rate=a["bound_rate"], sign=sign, geometry=geometry,
        witness=a["witness"] if a["witness"].size else None,
    )
