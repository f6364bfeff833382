r"""Analysis of recorded runs, from the simulator's ground truth only (no ROS import).

A run's bag is decoded with ``rosbags``; its scenario's constraints are rebuilt and evaluated
at every ground-truth sample, with the bound events replayed at their sim times:

.. math:: h_i = h(q_i, t_i), \quad \dot h_i = J(q_i) v_i - \dot b(t_i), \quad
    \ddot h_i \approx \frac{d}{dt} \dot h \;\text{(central differences)}

then reduced to figures per row (:mod:`.metrics`: min h, violation, velocity at the bound,
sign changes of hd per second while active, RMS of hdd while active) and per run (QP
failures, missed deadlines, step time), a comparison table and paper-style figures.
``analyze`` (:mod:`.analyze`) is the command; ``analyze --video`` renders the runs from the
ground truth (:mod:`.run_videos`).
"""

from controller_pkg.analysis.comparison_table import ComparisonTable, comparison_table
from controller_pkg.analysis.constraint_replay import (
    ConstraintTrace,
    build_geometry,
    regroup_pairs,
    replay_constraints,
)
from controller_pkg.analysis.controller_log import ControllerRowLog, ControllerStatusLog
from controller_pkg.analysis.errors import AnalysisError
from controller_pkg.analysis.ground_truth import GroundTruth
from controller_pkg.analysis.metrics import (
    RowMetrics,
    RunMetrics,
    constraint_metrics,
    row_metrics,
    run_metrics,
    sign_changes,
)
from controller_pkg.analysis.plots import PlotPanel, constraint_figure, save_figure
from controller_pkg.analysis.run import Run, load_run
from controller_pkg.analysis.run_analysis import RunAnalysis, analyze_run
from controller_pkg.analysis.run_videos import VideoOptions, write_videos

__all__ = [
    "AnalysisError",
    "ComparisonTable",
    "ConstraintTrace",
    "ControllerRowLog",
    "ControllerStatusLog",
    "GroundTruth",
    "PlotPanel",
    "RowMetrics",
    "Run",
    "RunAnalysis",
    "RunMetrics",
    "VideoOptions",
    "analyze_run",
    "build_geometry",
    "comparison_table",
    "constraint_figure",
    "constraint_metrics",
    "load_run",
    "regroup_pairs",
    "replay_constraints",
    "row_metrics",
    "run_metrics",
    "save_figure",
    "sign_changes",
    "write_videos",
]
