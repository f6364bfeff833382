"""Every figure style renders from replayed traces (synthetic ground truth, two runs)."""

import numpy as np
import pytest
from test_constraint_replay import ROBOT, T0, truth

from controller_pkg.analysis.constraint_replay import replay_constraints
from controller_pkg.analysis.metrics import constraint_metrics
from controller_pkg.analysis.plots import (
    PlotPanel,
    constraint_figure,
    polygon_vertices,
    row_groups,
    save_figure,
)
from controller_pkg.scenario import parse_scenario

AG = {"type": "adaptive_gains", "h_d": 0.05}
CONSTRAINTS = {
    "elbows": {"type": "distance", "pairs": ["WAIST_R_S", "R_ELBOW_P_S"], "delta_min": 0.06,
               "formulation": AG},
    "com": {"type": "com_polygon", "vertices": [-0.1, -0.15, 0.15, -0.15, 0.15, 0.15, -0.1, 0.15],
            "formulation": AG},
    "shoulder": {"type": "joint_position", "joints": ["L_SHOULDER_P", "L_SHOULDER_R"],
                 "formulation": AG},
    "approach": {"type": "relative_velocity", "pairs": [["WAIST_R_S", "L_ELBOW_P_S"]],
                 "min_rate": -0.05, "max_rate": 0.05, "formulation": AG},
}


@pytest.mark.parametrize("name", list(CONSTRAINTS))
def test_figure_of_each_geometry(name, tmp_path):
    sc = parse_scenario({"name": "plots", "duration": 1.0,
                         "controller": {"constraints": CONSTRAINTS},
                         "timeline": [{"t": 0.1, "bound": name, "row": 0,
                                       "value": 0.01 if name == "approach" else 0.07,
                                       "rate": 0.5}]})
    gt = truth(lambda s: (0.3 * np.sin(6 * s), 1.8 * np.cos(6 * s)), rate=100.0, duration=0.3)
    (tr,) = replay_constraints(ROBOT, sc, gt, [name], T0)
    rows = constraint_metrics(tr, {})
    assert len(rows) == tr.n_rows and all(np.isfinite(r.min_h) for r in rows)
    panels = [PlotPanel(label, tr, {}, T0) for label in ("adaptive_gains", "viability")]
    png = save_figure(constraint_figure(panels), tmp_path / f"{name}.png")
    assert png.stat().st_size > 10_000


def test_helpers():
    assert row_groups(["a:lower", "b:lower", "a:upper", "b:upper", "c"]) == [
        ("a", [0, 2]), ("b", [1, 3]), ("c", [4])]
    N = np.array([[0.0, 1.0], [-1.0, 0.0], [0.0, -1.0], [1.0, 0.0]])  # the unit square
    P = polygon_vertices(N, np.array([0.0, -1.0, -1.0, 0.0]))
    assert {tuple(p) for p in P} == {(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)}
