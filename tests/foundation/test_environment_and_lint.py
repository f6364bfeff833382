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


def test_ruff_passes():
    ruff = shutil.which("ruff")
    assert ruff, "ruff not installed in the venv"
    out = subprocess.run([ruff, "check", str(ROOT)], capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
