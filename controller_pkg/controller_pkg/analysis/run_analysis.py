"""One run analysed: loaded, its constraints replayed on the ground truth, its figures."""

from dataclasses import dataclass
from pathlib import Path

from controller_pkg.analysis.constraint_replay import ConstraintTrace, replay_constraints
from controller_pkg.analysis.errors import AnalysisError
from controller_pkg.analysis.fall_check import check_fall
from controller_pkg.analysis.metrics import RunMetrics, run_metrics
from controller_pkg.analysis.run import Run, load_run


@dataclass(frozen=True)
class RunAnalysis:
    """A run with its constraint traces and metrics.

    Attributes:
        run: the loaded run.
        traces: one per analysed constraint.
        metrics: the run's figures.
    """

    run: Run
    traces: tuple[ConstraintTrace, ...]
    metrics: RunMetrics


def analysed_constraints(run: Run) -> list[str]:
    """``analysis.constraints`` of the scenario, default every controller constraint."""
    names = run.scenario.analysis.get("constraints")
    if names is None:
        names = list((run.scenario.controller.get("constraints") or {}).keys())
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise AnalysisError(run.scenario.source or "scenario",
                            f"analysis.constraints must be a list of names, got {names!r}")
    return names


def analyze_run(path, scenario=None, label: str | None = None) -> RunAnalysis:
    """Load the run at ``path`` and compute its traces and metrics.

    Args:
        path: run folder or bag folder.
        scenario: scenario file overriding the one next to the bag.
        label: run label in the table (default: the folder's name).

    Raises:
        AnalysisError: naming the file and what is missing.
    """
    run = load_run(path, scenario)
    traces = replay_constraints(run.robot, run.scenario, run.truth, analysed_constraints(run),
                                run.t0)
    t = run.truth.t
    metrics = run_metrics(label or Path(path).resolve().name, run.scenario.name,
                          run.formulation, run.status, traces, run.scenario.analysis,
                          float(t[-1] - t[0]) if t.size else 0.0, check_fall(run.truth, run.t0))
    return RunAnalysis(run, tuple(traces), metrics)
