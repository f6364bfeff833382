"""Benchmark: a campaign of random scenarios x formulations, the claims table (not a test).

Draws ``--n`` scenarios (default 30, every class in turn) with ``--seed``, plays each with the
four formulations in lockstep in this process (controller library + sim_bridge's simulator,
the nodes' code path without DDS) and prints the claims table, the table per class and the
issue's targets for adaptive gains, with the wall time and the machine's load.

    source ros_ws/env.sh
    python tests/bench/bench_campaign.py [--n 30] [--seed 0] [--duration 4] [--out DIR]
        [--activation auto|margin|binding]

``--activation margin`` (or ``binding``) gives every drawn adaptive-gains row that rule
instead of the default, ``auto`` (each geometry's own: the paper's margin for CoM polygons,
the binding entry for the rest); the default balance and joint-limit rows keep ``auto``.
"""

import argparse
import os
import statistics
from pathlib import Path

from controller_pkg.campaign import run_campaign


def main() -> None:
    """Run the campaign and print its tables."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--n", type=int, default=30)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--duration", type=float, default=4.0)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--activation", choices=("auto", "margin", "binding"), default=None,
                        help="adaptive gains' activation rule of every drawn row (default: "
                             "as drawn, auto: the geometry's rule)")
    args = parser.parse_args()
    load = os.getloadavg()[0]
    campaign = run_campaign(args.n, args.seed, args.duration,
                            progress=lambda line: print(line, flush=True),
                            activation=args.activation)
    print(campaign.text())
    walls = [s.wall_time for s in campaign.scores]
    print(f"\n{len(campaign.scores)} runs of {args.duration:g} s in {campaign.wall_time:.0f} s "
          f"(median {statistics.median(walls):.2f} s a run), load average {load:.1f} at start,"
          f" {os.getloadavg()[0]:.1f} at end, {os.cpu_count()} cores")
    if args.out is not None:
        campaign.write(args.out)


if __name__ == "__main__":
    main()
