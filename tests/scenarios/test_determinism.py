"""A lockstep scenario run is reproducible: two runs give bit-identical ground truth.

Both runs start sim_bridge, qp_controller and mcap_recorder as processes (the real thing: a
timeline event that travels late, or an IMU sample paired with the wrong state, would change
the trajectory). The timeline's event is stamped and applied at its state
(controller_pkg.schedule); each cycle uses the IMU sample of its own state.
"""

import dataclasses
import hashlib

from controller_pkg.recording import BagReader
from controller_pkg.ros.scenario_runner import STATE0_TIME, run_processes
from controller_pkg.scenario import load_scenario

TOPICS = ("/sim/ground_truth/joints", "/sim/ground_truth/base")


def truth_by_stamp(bag):
    """{topic: {stamp bytes: sha256 of the CDR message}} (the stamp is the first 8 bytes)."""
    out = {t: {} for t in TOPICS}
    for m in BagReader(bag).messages(TOPICS):
        out[m.topic][m.data[4:12]] = hashlib.sha256(m.data).hexdigest()
    return out


def test_two_lockstep_runs_give_bit_identical_ground_truth(tmp_path):
    scenario = load_scenario("scenarios/iva_collision.yaml", "adaptive_gains")
    # the shoulder event at 0.5 s, then 1 s of motion into the constraint's margin
    scenario = dataclasses.replace(scenario, duration=1.5)
    runs = [truth_by_stamp(run_processes(scenario, tmp_path / f"run{k}")) for k in range(2)]
    for topic in TOPICS:
        a, b = runs[0][topic], runs[1][topic]
        common = a.keys() & b.keys()
        # every state from state 0 to the end of the scenario is in both bags
        assert len(common) >= round(scenario.duration / 0.005), (topic, len(common))
        differing = sorted(k for k in common if a[k] != b[k])
        assert not differing, f"{topic}: {len(differing)} of {len(common)} states differ"
    assert STATE0_TIME == 1.0
