"""docs/foxglove_layout.json matches what the nodes publish and what run_scenario records."""

import json
import re
from pathlib import Path

import yaml

from controller_pkg.recording import message_class
from controller_pkg.ros.scenario_runner import RECORDED_TOPICS
from controller_pkg.ros.visualization_publisher import ESTIMATED_PREFIX
from sim_bridge.parameters import PARAMETER_TABLE

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = json.loads((ROOT / "docs" / "foxglove_layout.json").read_text())


def test_3d_panel_overlays_both_robots_and_the_markers():
    (panel,) = [c for k, c in LAYOUT["configById"].items() if k.startswith("3D!")]
    assert panel["followTf"] == "world"
    urdfs = [la for la in panel["layers"].values() if la["layerId"] == "foxglove.Urdf"]
    assert {la["topic"] for la in urdfs} == {"/robot_description"}
    assert all(la["sourceType"] == "topic" for la in urdfs)
    assert sorted(la["framePrefix"] for la in urdfs) == sorted(
        [PARAMETER_TABLE["tf.frame_prefix"].default, ESTIMATED_PREFIX])
    assert panel["topics"]["/controller/markers"]["visible"]
    assert "/controller/markers" in RECORDED_TOPICS and "/tf" in RECORDED_TOPICS
    assert LAYOUT["layout"]["first"] in LAYOUT["configById"]


def test_plots_read_recorded_fields_of_the_iva_rows():
    scenario = yaml.safe_load((ROOT / "scenarios" / "iva_collision.yaml").read_text())
    pairs = scenario["controller"]["constraints"]["elbows"]["pairs"]
    rows = {f"elbows/{a}/{b}" for a, b in pairs}
    paths = [p["value"] for k, c in LAYOUT["configById"].items() if k.startswith("Plot!")
             for p in c["paths"]]
    assert paths
    for path in paths:
        match = re.fullmatch(r'(/[\w/]+)\.(?:(\w+)\[:\]\{name=="([^"]+)"\}\.)?(\w+)', path)
        assert match, path
        topic, array, row, field = match.groups()
        msg = message_class(RECORDED_TOPICS[topic])()
        if array:
            assert row in rows, row
            msg = message_class("constraint_msgs/msg/ConstraintState")()
            assert array == "states"
        assert hasattr(msg, field), path
