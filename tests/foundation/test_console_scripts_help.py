"""Every console script of controller_pkg and sim_bridge answers ``--help`` with an example,
exits 0, and does not start ROS (``rclpy.init`` writes a log file into ROS_LOG_DIR: none)."""

import ast
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("controller_pkg", "sim_bridge")


def console_scripts() -> list[str]:
    """The console_scripts names of the packages' setup.py, read from their source."""
    names = []
    for package in PACKAGES:
        tree = ast.parse((ROOT / package / "setup.py").read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Dict):
                for key, value in zip(node.keys, node.values, strict=True):
                    if isinstance(key, ast.Constant) and key.value == "console_scripts":
                        names += [ast.literal_eval(e).split("=")[0].strip() for e in value.elts]
    return names


def test_every_package_has_console_scripts():
    names = console_scripts()
    assert {"qp_controller", "sim_bridge", "analyze", "run_scenario"} <= set(names), names


@pytest.mark.parametrize("script", console_scripts())
def test_help_has_an_example_and_starts_no_ros(script, tmp_path):
    exe = shutil.which(script)
    assert exe, f"{script} not on PATH: run make setup and source ros_ws/env.sh"
    logs = tmp_path / "ros_logs"
    done = subprocess.run([exe, "--help"], env={**os.environ, "ROS_LOG_DIR": str(logs)},
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    text = done.stdout
    assert text.startswith(f"usage: {script}"), text
    example = text.split("example:\n", 1)
    assert len(example) == 2 and example[1].lstrip().startswith(f"{script} "), text
    assert not logs.exists() or not any(logs.iterdir()), "rclpy.init ran (a ROS log was written)"
