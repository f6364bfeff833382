"""A lockstep scenario run is reproducible: two runs give the same ground truth, also when one
of them starts while another run plays (``run_sequence``, as ``make demo`` runs).

Both runs start sim_bridge, qp_controller and mcap_recorder as processes (the real thing: a
timeline event applied one state late, or an IMU sample paired with the wrong state, moves the
joints by about 1e-4 rad within a fraction of a second). The timeline's event is stamped and
applied at its state (controller_pkg.schedule); each cycle uses the IMU sample of its state.

Bit-identical: run_scenario starts lockstep nodes with ProxSuite's generic build
(``QP_REPRODUCIBLE``, controller_pkg.qp.proxsuite_build). With the AVX builds, identical inputs
and an identical QP gave answers that differed between processes in the last bits (1e-22 rad on
the first command, 3e-13 rad after 1.5 s): their results depend on where their memory lies.
"""

import dataclasses

import numpy as np
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from controller_pkg.recording import BagReader
from controller_pkg.ros.scenario_runner import run_processes, run_sequence
from controller_pkg.scenario import load_scenario

TOPIC = "/sim/ground_truth/joints"


def by_stamp(bag, topic=TOPIC):
    """{(sec, nanosec): positions} of a JointState topic of a bag."""
    out = {}
    for m in BagReader(bag).messages([topic]):
        msg = deserialize_message(m.data, JointState)
        out[(msg.header.stamp.sec, msg.header.stamp.nanosec)] = np.asarray(msg.position)
    return out


def test_two_lockstep_runs_give_the_same_ground_truth(tmp_path):
    scenario = load_scenario("scenarios/iva_collision.yaml", "adaptive_gains")
    # the shoulder event at 0.5 s, then 1 s of motion into the constraint's margin
    scenario = dataclasses.replace(scenario, duration=1.5)
    other = dataclasses.replace(load_scenario("scenarios/iva_collision.yaml", "viability"),
                                duration=1.5)
    # the second run's nodes start while another run plays (run_scenario --formulation a,b)
    bags = [run_processes(scenario, tmp_path / "run0"),
            run_sequence([(other, tmp_path / "other"), (scenario, tmp_path / "run1")])[1]]
    for bag in bags:  # the recorder matched every publisher first: all from state 0
        assert min(by_stamp(bag, "/joint_commands")) == (1, 0)
        assert min(by_stamp(bag)) == (1, 0)
    a, b = (by_stamp(bag) for bag in bags)
    common = sorted(a.keys() & b.keys())
    assert len(common) >= round(scenario.duration / 0.005)
    worst = max(float(np.abs(a[k] - b[k]).max()) for k in common)
    print(f"{len(common)} states in both runs, largest difference {worst:.3g} rad")
    assert worst == 0.0
