"""The test process runs on loopback DDS, and the code base passes ruff."""

import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_dds_is_kept_on_loopback():
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert 0 <= int(os.environ["ROS_DOMAIN_ID"]) <= 101
    profile = Path(os.environ["FASTDDS_DEFAULT_PROFILES_FILE"])
    assert profile.is_file()
    tree = ET.parse(profile)
    ns = {"d": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    addresses = [a.text for a in tree.getroot().iterfind(".//d:address", ns)]
    assert addresses, "the profile names no address"
    assert all(a.startswith("127.") for a in addresses), addresses
    assert tree.getroot().find(".//d:useBuiltinTransports", ns).text == "false"


def test_the_profile_is_in_effect_dds_receives_on_loopback_only():
    """A node's DDS receive sockets (the domain's well-known ports) are bound to 127.0.0.1.

    Fails when the profile is not read (Fast DDS 2.14 reads FASTRTPS_DEFAULT_PROFILES_FILE):
    the built-in transports then listen on 0.0.0.0.
    """
    assert os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] == \
        os.environ["FASTDDS_DEFAULT_PROFILES_FILE"]
    code = ("import os, subprocess, time, rclpy\n"
            "rclpy.init(); from rclpy.node import Node; n = Node('socket_probe'); "
            "time.sleep(1.0)\n"
            "out = subprocess.run(['ss', '-lunp'], capture_output=True, text=True).stdout\n"
            "print('\\n'.join(l.split()[3] for l in out.splitlines() "
            "if f'pid={os.getpid()},' in l))")
    if shutil.which("ss") is None:
        import pytest
        pytest.skip("ss (iproute2) is not installed")
    out = subprocess.run([shutil.which("python") or "python", "-c", code], capture_output=True,
                         text=True, timeout=60, check=True).stdout.split()
    domain = int(os.environ["ROS_DOMAIN_ID"])
    base = 7400 + 250 * domain
    wellknown = [a for a in out if base + 10 <= int(a.rsplit(":", 1)[1]) < base + 250]
    print("UDP sockets of a node:", out)
    assert wellknown, out
    assert all(a.startswith("127.0.0.1:") for a in wellknown), wellknown


def test_ruff_passes():
    ruff = shutil.which("ruff")
    assert ruff, "ruff not installed in the venv"
    out = subprocess.run([ruff, "check", str(ROOT)], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
