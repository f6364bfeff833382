"""Both nodes' console scripts on bad params files: one line naming the file, the line or the
key, and exit code 2, before any robot is loaded (no traceback, no silently ignored file)."""

import subprocess
import sys

import pytest

NODES = {"qp_controller": "controller_pkg.ros.qp_controller",
         "sim_bridge": "sim_bridge.sim_bridge_node"}


def run_node(node, path):
    return subprocess.run([sys.executable, "-m", NODES[node], "--ros-args", "--params-file",
                           str(path)], check=False, capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize(("node", "text", "expected"), [
    ("qp_controller", "qp_controller:\n  ros__parameters:\n    dt: [0.005\n",
     ["malformed YAML", "line 3"]),
    ("qp_controller", "qp_controler:\n  ros__parameters:\n    dt: 0.005\n",
     ["no section for node 'qp_controller'", "'qp_controler'"]),
    ("qp_controller", "qp_controller:\n  ros__parameters:\n    taskz: {}\n",
     ["taskz", "did you mean 'tasks'"]),
    ("sim_bridge", "sim_bridge:\n  ros__parameters:\n    physics_rat: 500.0\n",
     ["physics_rat", "did you mean 'physics_rate'"]),
    ("sim_bridge", "sim_bridge:\n  ros__parameters:\n    mode: lockstep\n  oops\n",
     ["malformed YAML"]),
])
def test_bad_params_file_is_one_line_and_exit_2(tmp_path, node, text, expected):
    path = tmp_path / "params.yaml"
    path.write_text(text)
    result = run_node(node, path)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    for words in expected:
        assert words in lines[0], lines[0]
