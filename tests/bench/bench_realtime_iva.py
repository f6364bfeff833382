"""Benchmark: IV-A in real time against lockstep, sim + controller + recorder + player.

Prints the simulator's missed deadlines, late commands and pacing, the ground-truth ratios of
RMS hdd and high-frequency RMS hdd (real time / lockstep) per elbow row, and the base's drop
(fall check), over ``--runs`` runs. Targets (issue 10): missed < 0.5 %, pacing 1.00x, ratios
within 1.2; with two background busy loops (``--busy 2``): missed < 2 %, the robot up.
``--rt-priority 0`` runs the loop at normal priority (run_scenario's default in real time is
SCHED_FIFO, see controller_pkg.ros.process_priority), to show what the priority does.

    python tests/bench/bench_realtime_iva.py [--runs 3] [--duration 5] [--busy 2]
        [--rt-priority 0]
"""

import argparse
import dataclasses
import subprocess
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
    parser.add_argument("--busy", type=int, default=0,
                        help="background busy loops (one process each) during the real-time runs")
    parser.add_argument("--rt-priority", type=int, default=None, help="SCHED_FIFO priority "
                        "of sim_bridge and qp_controller in the real-time runs (0: normal "
                        "scheduling; default: run_scenario's)")
    args = parser.parse_args()
    lockstep = dataclasses.replace(
        load_scenario("scenarios/iva_collision.yaml", "adaptive_gains"), duration=args.duration)
    realtime = dataclasses.replace(lockstep, sim={**lockstep.sim, "mode": "realtime"})
    missed, rms, hf, drops = [], [], [], []
    with tempfile.TemporaryDirectory() as folder:
        base = {r.row: r for r in analyze_run(
            _run(lockstep, Path(folder) / "lockstep")).metrics.rows if r.constraint == "elbows"}
        for k in range(args.runs):
            out = Path(folder) / f"realtime{k}"
            busy = [subprocess.Popen([sys.executable, "-c", "while True: pass"])
                    for _ in range(args.busy)]
            try:
                bag = run_processes(realtime, out, priority=args.rt_priority)
            finally:
                for p in busy:
                    p.kill()
                    p.wait()
            c = sim_counters(bag)
            steps, m = int(c["steps"]), int(c["missed_deadlines"])
            missed.append(100.0 * m / max(steps, 1))
            metrics = analyze_run(out).metrics
            drops.append(metrics.fall.max_drop)
            for r in metrics.rows:
                if r.constraint == "elbows":
                    rms.append(r.rms_hdd / base[r.row].rms_hdd)
                    hf.append(r.rms_hdd_hf / base[r.row].rms_hdd_hf)
            print(f"run {k}: {steps} periods, missed {missed[-1]:.2f} %, late commands "
                  f"{c['late_commands']}, pacing {float(c['pacing_ratio_total']):.4f}x, base "
                  f"drop {1e3 * drops[-1]:.1f} mm{' (FELL)' if metrics.fall.fell else ''}")
    print(f"IV-A real time vs lockstep, {args.runs} runs, {args.busy} busy loops: missed "
          f"deadlines median {np.median(missed):.2f} % (target < {2 if args.busy else 0.5}); "
          f"RMS hdd ratio median {np.median(rms):.2f}, HF RMS hdd ratio median "
          f"{np.median(hf):.2f} (targets <= 1.2); largest base drop {1e3 * max(drops):.1f} mm")


def _run(scenario, out):
    run_processes(scenario, out)
    return out


if __name__ == "__main__":
    main()
