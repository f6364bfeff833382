"""Shared fixtures: the loopback DDS environment and in-process ROS helpers.

``make test`` runs pytest inside ``ros_ws/env.sh`` with a fresh ROS_DOMAIN_ID; the defaults below
only make a bare ``pytest`` run safe too (loopback DDS is set before anything loads rclpy).
"""

import os
import random
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
PROFILE = ROOT / "ros_ws" / "fastdds_loopback.xml"
os.environ.setdefault("FASTDDS_DEFAULT_PROFILES_FILE", str(PROFILE))
# what Fast DDS 2.14 reads (see ros_ws/env.sh)
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE",
                      os.environ["FASTDDS_DEFAULT_PROFILES_FILE"])
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(1, 100)))
os.environ.setdefault("MPLBACKEND", "Agg")
# ProxSuite's generic build: lockstep runs bit-identical across processes
# (controller_pkg.qp.proxsuite_build; set before anything imports proxsuite)
os.environ.setdefault("QP_REPRODUCIBLE", "1")
sys.path.insert(0, str(Path(__file__).resolve().parent))


def _private_context():
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context)
    try:
        yield context
    finally:
        context.try_shutdown()


@pytest.fixture
def ros_context():
    """A private rclpy Context, initialised for the test and shut down after it."""
    yield from _private_context()


@pytest.fixture
def peer_context():
    """A second private Context: a participant of its own, so messages cross DDS (a talker,
    or a publisher started later as a process would be)."""
    yield from _private_context()


@pytest.fixture
def executor(ros_context):
    """A SingleThreadedExecutor on the private context; nodes added to it are destroyed after."""
    from rclpy.executors import SingleThreadedExecutor

    ex = SingleThreadedExecutor(context=ros_context)
    try:
        yield ex
    finally:
        for node in list(ex.get_nodes()):
            ex.remove_node(node)
            node.destroy_node()
        ex.shutdown()
