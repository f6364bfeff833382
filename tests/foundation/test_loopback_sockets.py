"""Every UDP socket of a node (receive and send) is on 127.0.0.1, except rmw_fastrtps's own pair.

With ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, rmw_fastrtps (Jazzy, rmw_fastrtps_shared_cpp
``participant.cpp``, ``create_participant``) appends to whatever the XML profile configured a
shared-memory transport and a ``UDPv4TransportDescriptor`` with no interface whitelist (only
``maxInitialPeersRange = 32``), and sets ``use_builtin_transports = false``; no XML or
environment setting reaches that descriptor. Fast DDS 2.14's ``UDPTransportInterface::
OpenOutputChannel`` opens, for a transport without whitelist, one *send* socket bound to
0.0.0.0 (its unicast output, multicast out through lo) and one per other interface (its
multicast output): the two non-loopback sockets seen per participant. They are output channels:
Fast DDS never reads them (no receive thread), so a datagram sent to one stays in its queue and
is never processed, which the test checks; every receive socket is on 127.0.0.1. Without
LOCALHOST mode (SYSTEM_DEFAULT, the profile alone) the same node has every socket on
127.0.0.1, which shows the pair is the rmw's.
"""

import json
import os
import shutil
import socket
import subprocess
import time

import pytest

pytestmark = pytest.mark.skipif(shutil.which("ss") is None, reason="ss (iproute2) not installed")

#: A node as the project's are: publishers, subscriptions, discovery done; prints its sockets.
NODE = """
import json, os, subprocess, sys, time
import rclpy
from rclpy.node import Node
from sensor_msgs.msg import JointState
rclpy.init()
node = Node('socket_probe')
node.create_publisher(JointState, '/joint_commands', 10)
node.create_subscription(JointState, '/joint_states', lambda m: None, 10)
deadline = time.monotonic() + 1.0
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
out = subprocess.run(['ss', '-uanp'], capture_output=True, text=True).stdout
mine = [l.split()[3] for l in out.splitlines() if f'pid={os.getpid()},' in l]
print(json.dumps(mine), flush=True)
sys.stdin.readline()  # stay up while the test probes the sockets
"""


def _start_node(discovery: str):
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE=discovery)
    proc = subprocess.Popen([shutil.which("python") or "python", "-c", NODE], env=env,
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    for line in proc.stdout:  # Fast DDS may print its own errors first
        if line.startswith("["):
            return proc, json.loads(line)
    raise AssertionError(f"the probe node printed no socket list (exit {proc.poll()})")


def _stop(proc):
    proc.stdin.close()
    proc.wait(timeout=30)


def _recv_queue(pid: int, local: str) -> int:
    out = subprocess.run(["ss", "-uanp"], capture_output=True, text=True, check=True).stdout
    for line in out.splitlines():
        cols = line.split()
        if f"pid={pid}," in line and cols[3] == local:
            return int(cols[1])
    raise AssertionError(f"socket {local} of pid {pid} not found")


def _poke(local: str) -> None:
    """Send one datagram to the port of the socket bound at ``local``, through 127.0.0.1."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.sendto(b"not rtps", ("127.0.0.1", int(local.rsplit(":", 1)[1])))


def _wellknown(addresses, domain: int):
    base = 7400 + 250 * domain
    return [a for a in addresses if base <= int(a.rsplit(":", 1)[1]) < base + 250]


def test_every_udp_socket_of_a_node_is_on_loopback_but_the_rmw_send_pair():
    """Fails when the profile is not read (Fast DDS 2.14 reads FASTRTPS_DEFAULT_PROFILES_FILE):
    the built-in transports then listen on 0.0.0.0."""
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == \
        os.environ["FASTDDS_DEFAULT_PROFILES_FILE"]
    proc, sockets = _start_node("LOCALHOST")
    try:
        print("UDP sockets of a node (LOCALHOST):", sockets)
        domain = int(os.environ["ROS_DOMAIN_ID"])
        assert _wellknown(sockets, domain), sockets
        outside = [a for a in sockets if not a.startswith("127.0.0.1:")]
        # the rmw's send pair at most: 0.0.0.0 and one other interface, ephemeral ports
        assert len(outside) <= 2, outside
        assert not _wellknown(outside, domain), outside
        assert sum(a.startswith("0.0.0.0:") for a in outside) <= 1, outside
        # receive sockets drain what they get; the 0.0.0.0 one (the only one of the pair that a
        # datagram through loopback reaches) never reads: it is a send socket
        receive = _wellknown(sockets, domain)[0]
        anywhere = [a for a in outside if a.startswith("0.0.0.0:")]
        for local in (receive, *anywhere):
            _poke(local)
        time.sleep(1.0)
        assert _recv_queue(proc.pid, receive) == 0, "a receive socket was not read"
        for local in anywhere:
            assert _recv_queue(proc.pid, local) > 0, f"{local} was read: not a send socket"
    finally:
        _stop(proc)


def test_without_localhost_mode_the_profile_alone_keeps_every_socket_on_loopback():
    proc, sockets = _start_node("SYSTEM_DEFAULT")
    try:
        print("UDP sockets of a node (SYSTEM_DEFAULT + profile):", sockets)
        assert sockets and all(a.startswith("127.0.0.1:") for a in sockets), sockets
    finally:
        _stop(proc)
