"""The matched problem of ``bench_peers.py``, on our side (our venv): config, URDF, states.

Reduced JVRC-1 (fingers locked at 0), two flat foot contacts (mu 0.7, the sole rectangle of
``FootContact``), posture + right-hand position + horizontal CoM tasks, torque bounds and
joint-position bounds. The states come from our own kinematic closed loop (``Controller.step``,
its vdot integrated as the next state, encoders and IMU made from it), in segments that each
reach the right hand to another target, so that the set holds transients and not only a
standing robot. They are saved, with every parameter PlaCo needs, to one ``.npz`` that
``placo_worker.py`` reads in the other venv.

Only the library's public surface is used: ``RobotModel.jvrc1()``, ``build_controller``,
``Controller.step`` / ``reset`` and ``StepResult``.
"""

import fnmatch
import json
import re

import numpy as np
import pinocchio as pin

from controller_pkg.config import build_controller
from controller_pkg.robot_model import RobotModel

DT = 0.005
MU = 0.7
#: contact frames and the sole rectangle in them (centre [m], half length and width [m]): the
#: values of controller_pkg.contacts.foot_contact, written out so that a change there shows
FEET = {"left_foot": "L_ANKLE_P_S", "right_foot": "R_ANKLE_P_S"}
SOLE_CENTER = (0.038, 0.0, -0.1077)
SOLE_HALF_SIZE = (0.099, 0.042)
#: the sole's corners in its frame, in FootContact's order (x, y) [m]
CORNERS = tuple((sx * SOLE_HALF_SIZE[0], sy * SOLE_HALF_SIZE[1])
                for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1)))
#: Baumgarte gain of the contact equality, dV/dt = -gamma V [1/s]
CONTACT_GAMMA = 10.0
HAND_FRAME = "r_wrist"
POSTURE = {"kp": 10.0, "weights": {"*_HIP_*": 30.0, "*_KNEE": 30.0, "*_ANKLE_*": 30.0,
                                   "WAIST_*": 30.0}, "default_weight": 1.0}
HAND = {"kp": 50.0, "weight": 100.0}
COM = {"kp": 10.0, "weight": 10.0}
#: right-hand targets, offsets from its initial position [m], one segment each
HAND_OFFSETS = ((0.25, -0.15, 0.10), (0.10, -0.25, 0.30), (0.30, 0.05, -0.05),
                (0.05, -0.10, 0.20))
#: cost regularisation: ours (vdot, tau, force); PlaCo's torque cost is REG_TAU, its point
#: contacts' weight_forces REG_FORCE (the same term as ours), and its Problem.regularization
#: REG_X (on the free variables left by its elimination of the equalities, where ours is on
#: vdot alone): the one term that differs, at 1e-6 of the tasks' weights
REG_VDOT, REG_TAU, REG_FORCE, REG_X = 1e-6, 0.0, 1e-6, 1e-6
#: joint-position bounds: ours through this formulation; PlaCo uses its own (braking distance
#: with qdd_safe), see placo_worker.py
JOINT_LIMIT_FORMULATION = {"type": "adaptive_gains", "h_d": 0.1}
#: PlaCo's braking acceleration of its joint-limit rows [rad/s^2] (its default, 1, caps the
#: speed towards a limit 0.3 rad away at 0.77 rad/s and binds in these reaches, where our rows,
#: active only within h_d of a limit, never are: the bounds would no longer be the same)
QDD_SAFE = 20.0


def posture_weights(robot: RobotModel) -> np.ndarray:
    """Per-joint posture weights in the model's joint order (last matching pattern wins)."""
    w = np.full(robot.n_joints, POSTURE["default_weight"])
    for pattern, value in POSTURE["weights"].items():
        for i, name in enumerate(robot.joint_names):
            if fnmatch.fnmatchcase(name, pattern):
                w[i] = value
    return w


def initial_state(robot: RobotModel) -> np.ndarray:
    """The reference posture with both soles on the ground (z = 0)."""
    model, data = robot.model, robot.model.createData()
    q = robot.q_reference.copy()
    pin.framesForwardKinematics(model, data, q)
    soles = [(data.oMf[robot.frame_id(f)] * pin.SE3(np.eye(3), np.array(SOLE_CENTER)))
             .translation[2] for f in FEET.values()]
    q[2] -= float(np.mean(soles))
    return q


#: an error saturation [m] no target of the matched problem reaches: PlaCo's tasks pull with
#: the whole error, ours saturate at 4.8 cm by default
UNSATURATED = 1e3


def our_config(robot: RobotModel, hand_target, com_target) -> dict:
    """Our controller's config for the matched problem."""
    return {
        "dt": DT,
        "qp": {"eliminate_torque": True,
               "regularization": {"vdot": REG_VDOT, "tau": REG_TAU, "force": REG_FORCE}},
        "contacts": {name: {"frame": frame, "sole_center": list(SOLE_CENTER),
                            "sole_half_size": list(SOLE_HALF_SIZE), "mu": MU,
                            "gamma": CONTACT_GAMMA}
                     for name, frame in FEET.items()},
        "tasks": {
            "posture": {"type": "posture", "kp": POSTURE["kp"],
                        "joint_weights": dict(POSTURE["weights"]),
                        "default_joint_weight": POSTURE["default_weight"],
                        "target": robot.q_reference[7:].tolist()},
            "right_hand": {"type": "frame_position", "frame": HAND_FRAME, "kp": HAND["kp"],
                           "weight": HAND["weight"], "target": list(map(float, hand_target)),
                           "max_error": UNSATURATED},
            "com": {"type": "com", "axes": [0, 1], "kp": COM["kp"], "weight": COM["weight"],
                    "target": list(map(float, com_target)), "max_error": UNSATURATED},
        },
        # PlaCo's side has neither the default balance rows, the default base orientation task
        # nor the tasks' error saturation
        "balance": {"enabled": False},
        "base_orientation": {"enabled": False},
        "constraints": {
            "joint_bounds": {"type": "joint_position", "joints": list(robot.joint_names),
                             "formulation": dict(JOINT_LIMIT_FORMULATION)},
        },
    }


def placo_urdf(robot: RobotModel) -> str:
    """The JVRC-1 URDF for PlaCo: locked joints made fixed at 0, sole and corner links per foot.

    Geometry (visual, collision) is dropped: PlaCo's dynamics does not use it, and its mesh
    paths (``package://``) would need resolving. A fixed joint at 0 places and merges the
    finger bodies as ``buildReducedModel`` does at our reference (fingers at 0).
    """
    text = open(robot.urdf_path, encoding="utf-8").read()
    text = re.sub(r"<visual>.*?</visual>|<collision>.*?</collision>", "", text, flags=re.S)
    for name in robot.locked_joints:
        pattern = re.compile(rf'<joint name="{name}" type="\w+">(.*?)</joint>', re.S)
        match = pattern.search(text)
        if match is None:
            raise ValueError(f"locked joint {name} not in {robot.urdf_path}")
        body = re.sub(r"<axis[^>]*/>|<limit[^>]*/>|<mimic[^>]*/>|<dynamics[^>]*/>", "",
                      match.group(1))
        text = text[:match.start()] + f'<joint name="{name}" type="fixed">{body}</joint>' + \
            text[match.end():]
    links = []
    for name, frame in FEET.items():
        for link, xyz in [("sole", (0.0, 0.0))] + list(enumerate(CORNERS)):
            origin = np.asarray(SOLE_CENTER) + np.array([*xyz, 0.0])
            child = f"{name}_sole" if link == "sole" else f"{name}_corner{link}"
            links.append(
                f'<joint name="{child}_joint" type="fixed"><origin rpy="0 0 0" '
                f'xyz="{" ".join(repr(float(x)) for x in origin)}"/><parent link="{frame}"/>'
                f'<child link="{child}"/></joint><link name="{child}"/>')
    soles = "".join(links)
    return text.replace("</robot>", soles + "</robot>")


def generate(steps_per_segment: int = 500) -> dict:
    """Run our closed loop over the segments; the arrays to save (see the module docstring).

    Returns:
        dict of arrays: ``t`` (N,), ``encoders`` (N, n), ``quat`` (N, 4), ``gyro`` (N, 3),
        ``segment`` (N,), ``q`` (N, nq) and ``v`` (N, nv) the estimated states the QPs were
        built from, ``vdot`` (N, nv) our solutions, ``iterations`` (N,), ``hand_targets``
        (S, 3), ``com_target`` (3,), plus ``params`` (a JSON string for PlaCo) and ``urdf``.
    """
    robot = RobotModel.jvrc1()
    model, data = robot.model, robot.model.createData()
    q = initial_state(robot)
    v = np.zeros(robot.nv)
    pin.framesForwardKinematics(model, data, q)
    hand0 = data.oMf[robot.frame_id(HAND_FRAME)].translation.copy()
    com0 = pin.centerOfMass(model, data, q).copy()
    rec = {k: [] for k in ("t", "encoders", "quat", "gyro", "segment", "q", "v", "vdot",
                           "forces", "iterations")}
    hand_targets = []
    k = 0
    for s, offset in enumerate(HAND_OFFSETS):
        target = hand0 + np.asarray(offset)
        hand_targets.append(target)
        ctl = build_controller(our_config(robot, target, com0), robot)
        for _ in range(steps_per_segment):
            t = k * DT
            res = ctl.step(t, q[7:].copy(), (q[3:7].copy(), v[3:6].copy()))
            for key, value in (("t", t), ("encoders", q[7:].copy()), ("quat", q[3:7].copy()),
                               ("gyro", v[3:6].copy()), ("segment", s),
                               ("q", res.state.q.copy()), ("v", res.state.v.copy()),
                               ("vdot", res.vdot.copy()), ("forces", res.forces.copy()),
                               ("iterations", res.qp_iterations)):
                rec[key].append(value)
            q = pin.integrate(model, q, v * DT + 0.5 * res.vdot * DT * DT)
            v = v + res.vdot * DT
            k += 1
    out = {key: np.asarray(val) for key, val in rec.items()}
    out["hand_targets"] = np.asarray(hand_targets)
    out["com_target"] = com0
    w = posture_weights(robot)
    params = {
        "dt": DT, "mu": MU, "contact_gamma": CONTACT_GAMMA,
        "sole_frames": [f"{name}_sole" for name in FEET],
        "corner_frames": [[f"{name}_corner{k}" for k in range(len(CORNERS))] for name in FEET],
        "force_regularization": REG_FORCE,
        "sole_length": 2 * SOLE_HALF_SIZE[0], "sole_width": 2 * SOLE_HALF_SIZE[1],
        "hand_frame": HAND_FRAME, "hand_kp": HAND["kp"], "hand_weight": HAND["weight"],
        "com_kp": COM["kp"], "com_weight": COM["weight"], "posture_kp": POSTURE["kp"],
        "joint_names": list(robot.joint_names),
        "posture_target": robot.q_reference[7:].tolist(), "posture_weights": w.tolist(),
        "torque_cost": REG_TAU, "regularization": REG_X, "qdd_safe": QDD_SAFE,
    }
    out["params"] = np.array(json.dumps(params))
    out["urdf"] = np.array(placo_urdf(robot))
    return out


def check_urdf_model(robot: RobotModel, urdf_text: str, q: np.ndarray) -> dict:
    """Compare the model PlaCo will build from ``urdf_text`` with ours at ``q``.

    Returns:
        dict: same joint order, max |M - M_placo|, |mass - mass_placo|.
    """
    other = pin.buildModelFromXML(urdf_text, pin.JointModelFreeFlyer())
    d1, d2 = robot.model.createData(), other.createData()
    same_order = list(other.names[2:]) == list(robot.joint_names)
    m1 = pin.crba(robot.model, d1, q)
    m2 = pin.crba(other, d2, q) if same_order else np.full_like(m1, np.nan)
    return {"same_joint_order": same_order,
            "mass_matrix_max_abs_diff": float(np.max(np.abs(np.triu(m1) - np.triu(m2)))),
            "mass_diff": abs(pin.computeTotalMass(robot.model) - pin.computeTotalMass(other))}
