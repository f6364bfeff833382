"""build_controller: a Controller from a plain dict, with validation naming the parameter."""

import pytest

from controller_pkg.config import build_controller
from controller_pkg.errors import ConfigurationError
from controller_pkg.robot_model import RobotModel


@pytest.fixture(scope="module")
def robot():
    return RobotModel.jvrc1()


def test_full_config_builds(robot):
    ctl = build_controller({
        "dt": 0.005,
        "estimator": {"yaw": "imu", "velocity_cutoff_hz": 50.0},
        "qp": {"eliminate_torque": False, "regularization": {"tau": 1e-5}, "eps_abs": 1e-7},
        "contacts": {"lf": {"frame": "L_ANKLE_P_S", "mu": 0.5}, "rf": {"frame": "R_ANKLE_P_S"}},
        "tasks": {
            "posture": {"type": "posture", "kp": 5.0, "joint_weights": {"*_KNEE": 30.0}},
            "hand": {"type": "frame_position", "frame": "r_wrist", "target": [0.3, -0.3, 0.1],
                     "max_error": 0.05},
            "head": {"type": "frame_orientation", "frame": "NECK_P_S", "target": [0, 0, 0, 1]},
            "com": {"type": "com", "axes": [0, 1]},
        },
        "constraints": {"shoulder": {"type": "joint_position", "joints": ["L_SHOULDER_R"],
                                     "formulation": {"type": "viability", "h_d": 0.1}}},
    }, robot)
    assert ctl.builder.layout.torque_in_decision
    assert [t.name for t in ctl.builder.tasks] == ["posture", "hand", "head", "com"]
    assert ctl.builder.contacts[0].mu == 0.5
    assert ctl.estimator.yaw_source == "imu"
    assert ctl.builder.tasks[1].max_error == 0.05 and ctl.builder.tasks[0].max_error is None
    # balance is on by default: the support-polygon constraint is there, unless disabled
    assert [p.name for p in ctl.builder.constraints] == ["shoulder", "balance"]
    off = build_controller({"balance": {"enabled": False}}, robot)
    assert "balance" not in [p.name for p in off.builder.constraints]


@pytest.mark.parametrize(("cfg", "parameter"), [
    ({"dt": 0.0}, "dt"),
    ({"dt": "fast"}, "dt"),
    ({"integration": "measured"}, "integration"),  # removed: see Controller
    ({"bogus": 1}, "bogus"),
    ({"qp": {"eps_abs": -1.0}}, "qp.eps_abs"),
    ({"qp": {"regularization": {"vdot": -1.0}}}, "qp.regularization.vdot"),
    ({"estimator": {"yaw": "compass"}}, "estimator.yaw"),
    ({"contacts": {"lf": {"frame": "L_ANKLE_P_S", "mu": 0.0}}}, "contacts.lf.mu"),
    ({"contacts": {"lf": {}}}, "contacts.lf.frame"),
    ({"tasks": {"t": {"type": "dance"}}}, "tasks.t.type"),
    ({"tasks": {"t": {"type": "frame_position", "frame": "r_wrist", "kp": -2}}}, "tasks.t.kp"),
    ({"tasks": {"t": {"type": "frame_position"}}}, "tasks.t.frame"),
    ({"tasks": {"t": {"type": "com", "max_error": 0.0}}}, "tasks.t.max_error"),
    ({"tasks": {"t": {"type": "posture", "colour": 1}}}, "tasks.t.colour"),
    ({"constraints": {"c": {"type": "joint_position", "joints": ["L_KNEE"],
                            "formulation": {"type": "magic"}}}}, "constraints.c.formulation.type"),
    ({"constraints": {"c": {"type": "joint_position", "joints": ["L_KNEE"],
                            "formulation": {"type": "adaptive_gains", "h_d": -1}}}},
     "constraints.c.formulation.h_d"),
])
def test_bad_values_name_the_parameter(robot, cfg, parameter):
    with pytest.raises(ConfigurationError) as err:
        build_controller(cfg, robot)
    assert err.value.parameter.startswith(parameter), (err.value.parameter, str(err.value))
