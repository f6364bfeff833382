"""The controller library never loads rclpy: it is plain Python, testable without ROS."""

import json
import subprocess
import sys

PROBE = r"""
import importlib, json, pkgutil, sys
import controller_pkg
names = []
for info in pkgutil.walk_packages(controller_pkg.__path__, "controller_pkg."):
    if info.name == "controller_pkg.ros" or info.name.startswith("controller_pkg.ros."):
        continue
    importlib.import_module(info.name)
    names.append(info.name)
ros = sorted(m for m in sys.modules if m.split(".")[0] in ("rclpy", "rosidl_runtime_py"))
print(json.dumps({"modules": names, "ros": ros}))
"""


def test_library_import_does_not_load_rclpy():
    cmd = [sys.executable, "-c", PROBE]
    out = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    expected = {"controller_pkg.robot_model", "controller_pkg.kinematics", "controller_pkg.errors"}
    assert expected <= set(result["modules"]), result["modules"]
    assert result["ros"] == [], f"library modules loaded ROS: {result['ros']}"


def test_probe_detects_rclpy():
    # The probe's detection itself works: the nodes package does load rclpy.
    code = "import sys, controller_pkg.ros.constraint_talker; print('rclpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "True"
