"""Benchmark of the distance geometries: ``python tests/bench/bench_distance_geometry.py``.

Prints per-pair medians (over many repetitions, timing is noisy on shared cores) of: the fcl
query alone (transforms already set), the pair's distance (placements + query), and
``evaluate`` of CollisionDistance and RelativeVelocity (one pair each, then both on the same
pairs in one cycle, where the second reuses the first's per-cycle pair kinematics). The
"pair_kinematics" row is the per-joint path (getJointJacobian, data.v / data.a per joint) that
evaluate used before the batched one, for comparison on the same machine load.
"""

import argparse
import statistics
import timeit

import fcl
import numpy as np
import pinocchio as pin

from controller_pkg.collision import pair_kinematics
from controller_pkg.constraints import CollisionDistance, RelativeVelocity
from controller_pkg.kinematics import make_kinematics, next_stamp
from controller_pkg.robot_model import RobotModel

PAIRS = [["WAIST_R_S", "R_ELBOW_P_S"], ["WAIST_R_S", "L_ELBOW_P_S"]]


def median_us(fn, number: int, repeat: int) -> float:
    """Median over ``repeat`` runs of the mean time of ``number`` calls, in [us]."""
    return 1e6 * statistics.median(timeit.repeat(fn, number=number, repeat=repeat)) / number


def state(robot):
    """The generic moving state of tests/controller/test_constraint_geometries.py."""
    rng = np.random.default_rng(4)
    q = robot.q_reference.copy()
    q[:3] = (0.1, -0.2, 0.8)
    q[3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.1, -0.05, 0.3)).coeffs()
    q[7:] = np.clip(q[7:] + 0.1 * rng.standard_normal(robot.n_joints),
                    robot.limits.q_min + 0.05, robot.limits.q_max - 0.05)
    return q, rng.standard_normal(robot.nv)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=200)
    parser.add_argument("--repeat", type=int, default=51)
    args = parser.parse_args()
    n, r = args.number, args.repeat
    robot = RobotModel.jvrc1()
    q, v = state(robot)
    kin = make_kinematics(robot, q, v)
    m = len(PAIRS)
    rows = {}
    pair = CollisionDistance("d", robot, PAIRS, 0.06).pairs[0]
    pair.distance(kin.data)
    rows["fcl query alone"] = median_us(
        lambda: fcl.distance(pair._o1, pair._o2, pair._request, fcl.DistanceResult()), n, r)
    rows["pair distance (placements + query)"] = median_us(lambda: pair.distance(kin.data), n, r)
    rows["pair_kinematics (per-joint Pinocchio path)"] = median_us(
        lambda: pair_kinematics(robot.model, kin.data, pair), n, r)

    def fresh():
        # a new cycle at the same state: a new stamp invalidates the pairs' per-cycle cache
        kin.stamp = next_stamp()

    t_kin = median_us(fresh, n, r)
    for drift in ("witness", "points", "numeric"):
        cd = CollisionDistance("d", robot, PAIRS, 0.06, drift=drift)
        rv = RelativeVelocity("rv", robot, PAIRS, min_rate=-0.05, drift=drift)
        t_cd = median_us(lambda cd=cd: (fresh(), cd.evaluate(robot, kin, 0.0)), n, r)
        t_rv = median_us(lambda rv=rv: (fresh(), rv.evaluate(robot, kin, 0.0)), n, r)
        t_both = median_us(lambda cd=cd, rv=rv: (
            fresh(), cd.evaluate(robot, kin, 0.0), rv.evaluate(robot, kin, 0.0)), n, r)
        rows[f"CollisionDistance.evaluate [{drift}]"] = (t_cd - t_kin) / m
        rows[f"RelativeVelocity.evaluate [{drift}]"] = (t_rv - t_kin) / m
        rows[f"both on the same pairs [{drift}]"] = (t_both - t_kin) / m
    print(f"median per pair in [us] ({m} pairs, {r} x {n} calls)")
    for name, t in rows.items():
        print(f"  {name:<42s} {t:8.1f}")


if __name__ == "__main__":
    main()
