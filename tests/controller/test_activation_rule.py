"""Adaptive gains' activation rule per geometry: ``activation: auto | binding | margin``."""

import numpy as np
import pytest

from controller_pkg.config import build_controller
from controller_pkg.constraints import GEOMETRIES, ConstraintKind, ConstraintRows
from controller_pkg.constraints.support_polygon import SupportPolygon
from controller_pkg.errors import ConfigurationError
from controller_pkg.formulations import AdaptiveGains
from controller_pkg.robot_model import RobotModel

DT = 0.005
ADAPTIVE = {"type": "adaptive_gains", "h_d": 0.1}
CONSTRAINTS = {
    "elbow": {"type": "joint_position", "joints": ["R_ELBOW_P"]},
    "elbows": {"type": "distance", "pairs": [["WAIST_R_S", "R_ELBOW_P_S"]],
               "delta_min": [0.06]},
    "com_area": {"type": "com_polygon",
                 "vertices": [[-0.05, -0.08], [0.08, -0.08], [0.08, 0.08], [-0.05, 0.08]]},
    "hand_box": {"type": "cartesian_box", "frame": "r_wrist", "lower": [-1, -1, 0],
                 "upper": [1, 1, 2]},
}


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def controller(robot, formulation=None, **extra):
    cons = {k: dict(v, formulation=dict(formulation or ADAPTIVE)) for k, v in
            CONSTRAINTS.items()}
    cfg = {"dt": DT, "tasks": {"posture": {"type": "posture", "kp": 10.0}},
           "constraints": cons, **extra}
    return build_controller(cfg, robot)


def fast_approach(h_d):
    """One row 1.5 h_d above its bound approaching at 10 h_d / s (its rule decides)."""
    one = np.ones(1)
    return ConstraintRows(ConstraintKind.POSITION, 1.5 * h_d * one, -10.0 * h_d * one,
                          np.zeros((1, 3)), np.zeros(1), one, np.zeros(1), np.zeros(1), ("r",))


def entered(formulation) -> bool:
    """Whether the formulation's row enters the QP above its margin (the binding entry)."""
    formulation.reset()
    return bool(formulation.rows(fast_approach(formulation.h_d), DT).active[0])


def test_every_geometry_declares_a_rule_the_com_polygons_the_papers():
    rules = {name: cls.activation for name, cls in GEOMETRIES.items()}
    assert rules.pop("com_polygon") == "margin"
    assert set(rules.values()) == {"binding"}, rules
    assert SupportPolygon.activation == "margin"  # balance: a CoM polygon too


def test_auto_gives_each_constraint_its_geometrys_rule(robot):
    pairs = {p.name: p for p in controller(robot).builder.constraints}
    assert set(pairs) == {*CONSTRAINTS, "balance", "joint_limits"}
    rule = {name: entered(p.formulation) for name, p in pairs.items()}
    assert rule == {"elbow": True, "elbows": True, "hand_box": True, "joint_limits": True,
                    "com_area": False, "balance": False}


@pytest.mark.parametrize("activation, enters", [("binding", True), ("margin", False)])
def test_a_named_rule_holds_on_every_geometry(robot, activation, enters):
    pairs = controller(robot, dict(ADAPTIVE, activation=activation)).builder.constraints
    named = [p for p in pairs if p.name in CONSTRAINTS]
    assert len(named) == len(CONSTRAINTS)
    assert all(entered(p.formulation) is enters for p in named)


def test_the_class_alone_is_the_papers_rule_and_the_configuration_auto():
    assert not entered(AdaptiveGains(0.1))
    assert AdaptiveGains.from_config({"h_d": 0.1}).activation == "auto"
    # auto outside a controller: the generic geometry's rule
    assert entered(AdaptiveGains.from_config({"h_d": 0.1}))


@pytest.mark.parametrize("where, cfg", [
    ("constraints.elbow.formulation.activation",
     {"constraints": {"elbow": dict(CONSTRAINTS["elbow"],
                                    formulation=dict(ADAPTIVE, activation="early"))}}),
    ("balance.formulation.activation",
     {"balance": {"formulation": {"type": "adaptive_gains", "h_d": 0.03,
                                  "activation": "Margin"}}}),
    ("joint_limits.formulation.activation",
     {"joint_limits": {"formulation": dict(ADAPTIVE, activation=None)}}),
])
def test_a_rule_that_does_not_exist_is_refused_naming_the_parameter(robot, where, cfg):
    full = {"dt": DT, "tasks": {"posture": {"type": "posture", "kp": 10.0}}, **cfg}
    with pytest.raises(ConfigurationError) as err:
        build_controller(full, robot)
    assert err.value.parameter == where
    assert "auto" in str(err.value) and "binding" in str(err.value)
