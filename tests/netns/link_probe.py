"""A participant run inside one namespace by tests/netns: it listens, then prints JSON and exits.

``closed_loop`` (next to sim_bridge): for each /joint_states, the DDS source time (when the
simulator wrote it), and for the /joint_commands answering it (matched by stamp), its source
time (when the controller wrote it, on the other side) and its reception time here, as the DDS
layer stamps them (not when Python gets round to the callback). The namespaces share the
host's clock, so ``command received - state written`` is the state-to-command latency across
the link and back (controller included) and ``command received - command written`` the
one-way latency of the return leg. Also the ground-truth base height and the simulator's last
/diagnostics.
``listen``: how many /controller/status messages (constraint_talker's) arrived.

Run: ``python link_probe.py closed_loop|listen SECONDS [MIN_PAIRS]``: ``closed_loop`` listens until
MIN_PAIRS states and their commands were seen (the probe may match the simulator's or the
controller's writer seconds after the loop started, so the first ones can be missed).
"""

import json
import struct
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState

from constraint_msgs.msg import ControllerStatus


class Probe(Node):
    """Arrival times and the values the test judges by (see the module docstring)."""

    def __init__(self, mode: str):
        super().__init__("link_probe")
        self.states, self.commands, self.bases = {}, {}, []
        self.sim_diagnostics = {}
        self.status_count = 0
        self.pairs = 0  # stamps seen both as a state and as its command
        # Every callback only stores bytes (decoded after the run) and the histories hold the
        # whole run, so that the probe keeps up under load: deserialising in the callbacks, it
        # once matched 463 of 1000 pairs, and a reader that falls behind a depth-100 history
        # loses the oldest samples.
        reliable = QoSProfile(depth=10_000, reliability=ReliabilityPolicy.RELIABLE)
        if mode == "listen":
            self.create_subscription(ControllerStatus, "/controller/status", self.on_status,
                                     reliable, raw=True)
            return
        self.create_subscription(JointState, "/joint_states", self.on_state, reliable, raw=True)
        self.create_subscription(JointState, "/joint_commands", self.on_command, reliable,
                                 raw=True)
        self.create_subscription(Odometry, "/sim/ground_truth/base", self.bases.append,
                                 reliable, raw=True)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)

    @staticmethod
    def _key(data: bytes) -> int:
        # CDR: a 4-byte encapsulation header, then the Header's stamp (int32 sec, uint32 nanosec)
        order = "<" if data[1] == 1 else ">"
        sec, nanosec = struct.unpack_from(order + "iI", data, 4)
        return sec * 1_000_000_000 + nanosec

    def on_state(self, msg, info):
        key = self._key(msg)
        if key not in self.states:
            self.states[key] = info["source_timestamp"]
            self.pairs += key in self.commands

    def on_command(self, msg, info):
        key = self._key(msg)
        if key not in self.commands:
            self.commands[key] = (info["source_timestamp"], info["received_timestamp"])
            self.pairs += key in self.states

    def on_status(self, msg):
        self.status_count += 1

    def on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith("sim_bridge"):
                self.sim_diagnostics = {kv.key: kv.value for kv in status.values}


def main() -> int:
    mode, seconds = sys.argv[1], float(sys.argv[2])
    wanted = int(sys.argv[3]) if len(sys.argv) > 3 else 0
    rclpy.init()
    probe = Probe(mode)
    deadline = time.monotonic() + seconds
    try:
        while time.monotonic() < deadline and (not wanted or probe.pairs < wanted):
            rclpy.spin_once(probe, timeout_sec=0.05)
        # the simulator's diagnostics after the run (1 Hz)
        settle = time.monotonic() + 1.5
        while time.monotonic() < settle:
            rclpy.spin_once(probe, timeout_sec=0.05)
        # [ns]: (command received - state written, command received - command written)
        latency = [(probe.commands[k][1] - probe.states[k],
                    probe.commands[k][1] - probe.commands[k][0])
                   for k in sorted(probe.commands) if k in probe.states]
        out = {"states": len(probe.states), "commands": len(probe.commands),
               "status": probe.status_count, "latency_ns": latency,
               "heights": [deserialize_message(raw, Odometry).pose.pose.position.z
                           for raw in probe.bases],
               "sim_diagnostics": probe.sim_diagnostics}
        print(json.dumps(out if mode == "closed_loop" else {"status": probe.status_count}))
    finally:
        probe.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
