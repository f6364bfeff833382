"""PlaCo's side of ``bench_peers.py``: runs in ``.venv-peers`` (numpy + placo only).

    .venv-peers/bin/python tests/bench/placo_worker.py STATES.npz [corners|planar]

Builds PlaCo's ``DynamicsSolver`` on the matched problem described by the ``.npz`` (written
by ``peer_problem.generate``), then reads commands on stdin, one a line:
``run OUT.npz`` solves every state once, in order, and saves per-state times (and on request
the solutions) to OUT.npz, then prints ``done``; ``quit`` ends. Blocks are started by the
driver, which alternates them with ours, so that the two never run at the same time.

The matched problem in PlaCo's terms:

- tasks (soft, 0.5 w ||A qdd - b||^2 as ours): a joints task per posture-weight group (PlaCo's
  joints task has one weight), the right hand's position task, the CoM task masked to x, y;
  gains kp and kd = 2 sqrt(kp) as ours;
- contacts: per foot, a hard frame task on the sole frame with kp = 0 and kd = gamma, i.e.
  J qdd + dJ qd = -gamma J qd as our ``FootContact`` (PlaCo's rows are world-aligned, ours
  local: the same up to the drift's w x v term, 0 with the feet still), and the forces either
  as ours (``corners``: 4 unilateral point contacts at the sole's corners, a friction pyramid
  mu each, in world axes, forces regularised as ours) or PlaCo's own foot (``planar``: a 6D
  wrench, CoP in the sole rectangle, pyramid on the resultant, no yaw-moment limit);
- torque limits (the URDF's effort); PlaCo's joint limits (qd + dt qdd <= sqrt(2 (q_max - q)
  qdd_safe)) in place of our ODI rows, qdd_safe from the npz (see peer_problem.QDD_SAFE);
- torque cost and Problem.regularization as given.
"""

import json
import math
import os
import shutil
import sys
import tempfile
import time
from importlib import metadata

import numpy as np
import placo

#: "corners": as ours, 4 unilateral point contacts per sole (friction pyramid each, in world
#: axes: the soles are flat) with the force regularisation of ours; "planar": PlaCo's own
#: foot model, a 6D wrench (CoP in the rectangle, pyramid on the resultant, no yaw-moment limit)
CONTACT_MODELS = ("corners", "planar")


class PlacoProblem:
    """PlaCo's robot, solver and the handles the benchmark touches, from the npz contents."""

    def __init__(self, data, contact_model: str = "corners"):
        if contact_model not in CONTACT_MODELS:
            raise ValueError(f"contact model {contact_model!r}: one of {CONTACT_MODELS}")
        self.contact_model = contact_model
        (self.robot, self.solver, self.hand, self.contacts,
         self.limit_margins) = _build(data, contact_model)


def _build(data, contact_model: str):
    p = json.loads(str(data["params"]))
    folder = tempfile.mkdtemp(prefix="placo_jvrc1_")
    path = os.path.join(folder, "robot.urdf")
    with open(path, "w", encoding="utf-8") as f:
        f.write(str(data["urdf"]))
    robot = placo.RobotWrapper(path, placo.Flags.ignore_collisions)
    shutil.rmtree(folder, ignore_errors=True)
    names = list(robot.joint_names())
    if names != p["joint_names"]:
        raise RuntimeError(f"joint order differs: {names[:4]}... vs {p['joint_names'][:4]}...")
    robot.state.q = data["q"][0]
    robot.state.qd = data["v"][0]
    robot.update_kinematics()
    solver = placo.DynamicsSolver(robot)
    solver.dt = p["dt"]
    solver.mask_fbase(False)
    solver.enable_torque_limits(True)
    solver.enable_joint_limits(True)
    solver.enable_velocity_limits(False)
    solver.torque_cost = p["torque_cost"]
    solver.problem.regularization = p["regularization"]
    qdd_safe = p["qdd_safe"]
    for name in p["joint_names"]:
        solver.set_qdd_safe(name, qdd_safe)
    kd = 2.0 * math.sqrt(p["posture_kp"])
    groups = {}
    for name, target, w in zip(p["joint_names"], p["posture_target"], p["posture_weights"],
                               strict=True):
        groups.setdefault(w, {})[name] = target
    for w, joints in sorted(groups.items()):
        task = solver.add_joints_task()
        task.set_joints(joints)
        task.configure(f"posture_w{w:g}", "soft", w)
        task.kp, task.kd = p["posture_kp"], kd
    hand = solver.add_position_task(p["hand_frame"], data["hand_targets"][0])
    hand.configure("right_hand", "soft", p["hand_weight"])
    hand.kp, hand.kd = p["hand_kp"], 2.0 * math.sqrt(p["hand_kp"])
    com = solver.add_com_task(data["com_target"])
    com.mask.set_axises("xy")
    com.configure("com", "soft", p["com_weight"])
    com.kp, com.kd = p["com_kp"], 2.0 * math.sqrt(p["com_kp"])
    contacts = []
    for frame, corners in zip(p["sole_frames"], p["corner_frames"], strict=True):
        ft = solver.add_frame_task(frame, robot.get_T_world_frame(frame))
        ft.configure(frame, "hard", 1.0, 1.0)
        for sub in (ft.position(), ft.orientation()):
            sub.kp, sub.kd = 0.0, p["contact_gamma"]
        if contact_model == "planar":
            contact = solver.add_planar_contact(ft)
            contact.mu = p["mu"]
            contact.length, contact.width = p["sole_length"], p["sole_width"]
            contacts.append(contact)
            continue
        for corner in corners:
            # the corner's position task only gives the force its Jacobian: weight 0
            task = solver.add_position_task(corner, robot.get_T_world_frame(corner)[:3, 3])
            task.configure(corner, "soft", 0.0)
            contact = solver.add_unilateral_point_contact(task)
            contact.mu = p["mu"]
            contact.weight_forces = p["force_regularization"]
            contacts.append(contact)
    model = robot.model
    q_max, q_min = model.upperPositionLimit[7:].copy(), model.lowerPositionLimit[7:].copy()
    dt = p["dt"]

    def limit_margins(q, v, qdd):
        """Slack of PlaCo's joint-limit rows at the solution, shape (2n,) (0: binding)."""
        qd, qj = v[6:], q[7:]
        upper = np.sqrt(2.0 * qdd_safe * np.maximum(q_max - qj, 0.0)) - (qd + dt * qdd[6:])
        lower = (qd + dt * qdd[6:]) + np.sqrt(2.0 * qdd_safe * np.maximum(qj - q_min, 0.0))
        return np.concatenate([lower, upper])

    return robot, solver, hand, contacts, limit_margins


def run_block(data, pp: PlacoProblem, keep: bool) -> dict:
    """Solve every state once; per-state times in [s] (and solutions when ``keep``).

    With ``keep``, also ``qdd`` (N, nv), ``wrenches`` (N, contacts, 6 or 3) (the contact
    forces: a planar contact's [force, moment] in its sole frame, a point's force in the world
    axes) and ``limit_margins`` (N, 2n) (slack of the joint-limit rows).
    """
    robot, solver, hand = pp.robot, pp.solver, pp.hand
    qs, vs, seg, targets = data["q"], data["v"], data["segment"], data["hand_targets"]
    n = qs.shape[0]
    total, kin = np.empty(n), np.empty(n)
    ok = np.ones(n, dtype=bool)
    qdd = np.full((n, robot.model.nv), np.nan) if keep else None
    margins = np.full((n, 2 * (robot.model.nv - 6)), np.nan) if keep else None
    size = 6 if pp.contact_model == "planar" else 3
    wrenches = np.full((n, len(pp.contacts), size), np.nan) if keep else None
    current = -1
    perf = time.perf_counter
    for k in range(n):
        if seg[k] != current:
            current = int(seg[k])
            hand.target_world = targets[current]
        t0 = perf()
        robot.state.q = qs[k]
        robot.state.qd = vs[k]
        robot.update_kinematics()
        t1 = perf()
        res = solver.solve(False)
        t2 = perf()
        total[k], kin[k] = t2 - t0, t1 - t0
        ok[k] = res.success
        if keep:
            qdd[k] = res.qdd
            margins[k] = pp.limit_margins(qs[k], vs[k], res.qdd)
            for i, contact in enumerate(pp.contacts):
                wrenches[k, i] = np.ravel(contact.wrench)
    out = {"total": total, "kinematics": kin, "success": ok}
    if keep:
        out["qdd"], out["limit_margins"], out["wrenches"] = qdd, margins, wrenches
    return out


def main() -> None:
    """Serve ``run OUT.npz [keep]`` / ``quit`` commands on stdin."""
    data = dict(np.load(sys.argv[1]))
    problem = PlacoProblem(data, sys.argv[2] if len(sys.argv) > 2 else "corners")
    print(f"ready placo {metadata.version('placo')}", flush=True)
    for line in sys.stdin:
        words = line.split()
        if not words or words[0] == "quit":
            break
        if words[0] == "run":
            out = run_block(data, problem, keep="keep" in words)
            np.savez(words[1], **out)
            print("done", flush=True)


if __name__ == "__main__":
    main()
