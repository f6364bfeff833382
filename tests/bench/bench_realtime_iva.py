"""Benchmark: IV-A in real time against lockstep, sim + controller + recorder + player.

Prints the simulator's missed deadlines, late commands and pacing, and the ground-truth ratios
of RMS hdd and high-frequency RMS hdd (real time / lockstep) per elbow row, over ``--runs``
runs. Targets (issue 10): missed < 0.5 %, pacing 1.00x, ratios within 1.2.

    python tests/bench/bench_realtime_iva.py [--runs 3] [--duration 5]
"""

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scenarios"))

from test_realtime import sim_counters  # noqa: E402

from controller_pkg.analysis.run_analysis import analyze_run  # noqa: E402
from controller_pkg.ros.scenario_runner import run_processes  # noqa: E402
from controller_pkg.scenario import load_scenario  # noqa: E402


def main() -> None:
    """Run and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--duration", type=float, default=5.0)
    parser.add_argument("--rt-priority", type=int, default=None, help="SCHED_FIFO priority "
                        "of sim_bridge and qp_controller in the real-time runs (0: normal "
                        "scheduling; default: run_scenario's)")
    args = parser.parse_args()
    lockstep = dataclasses.replace(
        load_scenario("scenarios/iva_collision.yaml", "adaptive_gains"), duration=args.duration)
    realtime = dataclasses.replace(lockstep, sim={**lockstep.sim, "mode": "realtime"})
    missed, rms, hf = [], [], []
    with tempfile.TemporaryDirectory() as folder:
        base = {r.row: r for r in analyze_run(
            _run(lockstep, Path(folder) / "lockstep")).metrics.rows if r.constraint == "elbows"}
        for k in range(args.runs):
            out = Path(folder) / f"realtime{k}"
            bag = run_processes(realtime, out, priority=args.rt_priority)
            c = sim_counters(bag)
            steps, m = int(c["steps"]), int(c["missed_deadlines"])
            missed.append(100.0 * m / max(steps, 1))
            for r in analyze_run(out).metrics.rows:
                if r.constraint == "elbows":
                    rms.append(r.rms_hdd / base[r.row].rms_hdd)
                    hf.append(r.rms_hdd_hf / base[r.row].rms_hdd_hf)
            print(f"run {k}: {steps} periods, missed {missed[-1]:.2f} %, late commands "
                  f"{c['late_commands']}, pacing {float(c['pacing_ratio_total']):.4f}x")
    print(f"IV-A real time vs lockstep, {args.runs} runs: missed deadlines median "
          f"{np.median(missed):.2f} % (target < 0.5); RMS hdd ratio median {np.median(rms):.2f}, "
          f"HF RMS hdd ratio median {np.median(hf):.2f} (targets <= 1.2)")


def _run(scenario, out):
    run_processes(scenario, out)
    return out


if __name__ == "__main__":
    main()
