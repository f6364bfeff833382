"""Run a robot's scenarios with every formulation (in-process, lockstep) and print its table.

Example (inside ros_ws/env.sh):
    python scripts/robot_results.py scenarios/g1 --out runs/robots/g1

One row per scenario and formulation: falls (ground truth: base drop > 5 cm or tilt > 10 deg
from the start pose), the largest violation over the analysed constraint rows, QP failures.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from controller_pkg.analysis.run_analysis import analyze_run
from controller_pkg.ros.scenario_runner import run_in_process
from controller_pkg.scenario import load_scenario

FORMULATIONS = ("adaptive_gains", "velocity_damper", "viability")
HEADER = ("| robot | scenario | formulation | falls | max drop [mm] | max tilt [deg] | "
          "max violation | QP failures |\n|---|---|---|---:|---:|---:|---:|---:|")


def table_row(robot: str, analysis) -> str:
    """One markdown row of a run's analysis."""
    m = analysis.metrics
    worst = max(m.rows, key=lambda r: r.max_violation)
    scale, unit = (1e3, "mm") if worst.unit == "m" else (1.0, worst.unit)
    return (f"| {robot} | {m.scenario} | {m.formulation} | {int(m.fall.fell)} | "
            f"{1e3 * m.fall.max_drop:.1f} | {np.rad2deg(m.fall.max_tilt):.2f} | "
            f"{scale * worst.max_violation:.3g} {unit} | {m.qp_failures} |")


def main(argv=None) -> int:
    """Command line: see the module docstring."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenarios", type=Path, help="folder of a robot's scenario files")
    parser.add_argument("--out", type=Path, required=True, help="folder for the runs")
    parser.add_argument("--formulations", nargs="+", default=list(FORMULATIONS))
    args = parser.parse_args(argv)
    robot = args.scenarios.resolve().name
    lines = [HEADER]
    for path in sorted(args.scenarios.glob("*.yaml")):
        for formulation in args.formulations:
            scenario = load_scenario(path, formulation)
            out = args.out / f"{scenario.name}_{formulation}"
            run_in_process(scenario, out)
            lines.append(table_row(robot, analyze_run(out)))
            print(lines[-1], flush=True)
    table = "\n".join(lines) + "\n"
    (args.out / "results.md").write_text(table)
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
