"""Between two local processes the data go over shared memory, not as UDP datagrams.

The project's profile (ros_ws/fastdds_loopback.xml) registers Fast DDS's shared-memory transport;
it carries the data only if the participants announce shared-memory locators, which an explicit
``defaultUnicastLocatorList`` of UDP addresses prevents (the previous profile: every message went
out as UDP datagrams on 127.0.0.1, once per UDP transport: 812 datagrams for 400 messages). The
publisher runs under ``strace``; its ``sendto`` calls to user-traffic ports (RTPS well-known
unicast ports 7400 + 250 domain + 11 + 2 participant) are counted: over shared memory there are
none, discovery (to the metatraffic ports) aside.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(shutil.which("strace") is None, reason="strace not installed")

MESSAGES = 400

#: Publisher: waits for its subscriber, publishes MESSAGES raw JointStates, waits for the echo.
PUBLISHER = f"""
import time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt32
rclpy.init()
node = rclpy.create_node('shm_probe_pub')
qos = QoSProfile(depth={MESSAGES}, reliability=ReliabilityPolicy.RELIABLE)
pub = node.create_publisher(JointState, '/shm_probe', qos)
got = []
node.create_subscription(UInt32, '/shm_probe_count', lambda m: got.append(m.data), 10)
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
time.sleep(0.5)
msg = JointState(name=[f'joint_{{i}}' for i in range(32)], position=[0.1] * 32)
for k in range({MESSAGES}):
    msg.header.stamp.nanosec = k
    pub.publish(msg)
    time.sleep(0.002)
while (not got or got[-1] < {MESSAGES}) and time.monotonic() < deadline + 30.0:
    rclpy.spin_once(node, timeout_sec=0.05)
print('received', got[-1] if got else 0, flush=True)
"""

#: Subscriber: counts the messages and says when it has them all (nothing else is sent back, so
#: the publisher's own traffic is the data and DDS's bookkeeping).
SUBSCRIBER = f"""
import time, rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt32
rclpy.init()
node = rclpy.create_node('shm_probe_sub')
qos = QoSProfile(depth={MESSAGES}, reliability=ReliabilityPolicy.RELIABLE)
count = [0]
node.create_subscription(JointState, '/shm_probe', lambda m: count.__setitem__(0, count[0] + 1),
                         qos)
echo = node.create_publisher(UInt32, '/shm_probe_count', 10)
deadline = time.monotonic() + 90.0
while time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.05)
    if count[0] >= {MESSAGES}:
        for _ in range(40):
            echo.publish(UInt32(data=count[0]))
            rclpy.spin_once(node, timeout_sec=0.05)
        break
"""


def _user_datagrams(strace_log: Path, domain: int) -> int:
    """sendto calls to a user-traffic unicast port of ``domain`` (not discovery)."""
    ports = [int(p) for p in re.findall(r"sin_port=htons\((\d+)\)", strace_log.read_text())]
    offsets = [p - 7400 - 250 * domain for p in ports]
    return sum(11 <= o < 250 and o % 2 == 1 for o in offsets)


def test_data_between_local_processes_do_not_go_out_as_udp_datagrams(tmp_path):
    log = tmp_path / "strace.txt"
    sub = subprocess.Popen([sys.executable, "-c", SUBSCRIBER])
    try:
        pub = subprocess.run(
            ["strace", "-f", "-e", "trace=sendto", "-o", str(log), sys.executable,
             "-c", PUBLISHER], check=False, capture_output=True, text=True, timeout=120)
    finally:
        sub.kill()
        sub.wait()
    if pub.returncode != 0 and "ptrace" in pub.stderr:
        pytest.skip(f"strace cannot trace here: {pub.stderr.strip()[:200]}")
    assert f"received {MESSAGES}" in pub.stdout, (pub.stdout, pub.stderr[-2000:])
    sends = _user_datagrams(log, int(os.environ["ROS_DOMAIN_ID"]))
    print(f"{MESSAGES} messages published, {sends} UDP datagrams to user-traffic ports")
    assert sends < MESSAGES / 10, f"{sends} datagrams for {MESSAGES} messages: data over UDP"
