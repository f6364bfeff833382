"""``run_campaign``: draw random scenarios, run each with every formulation, print the claims.

    run_campaign --n 30 --seed 0 --out runs/campaign

Each scenario is played in lockstep in this process (:mod:`.lockstep_run`: the controller
library and sim_bridge's simulator, no DDS) with each formulation, scored from the ground
truth (:mod:`.run_score`), and the claims table printed (:mod:`.claims_table`). ``--out``
receives ``scores.json``, ``claims.md`` and the drawn scenarios as ``scenarios/*.yaml``
(each one runs with ``run_scenario`` too). The same ``--seed`` draws the same scenarios.

Exit codes: 0 done, 2 bad arguments or a scenario that does not build.
"""

import argparse
import sys
from pathlib import Path

from controller_pkg.campaign.campaign import run_campaign
from controller_pkg.campaign.generate import CAMPAIGN_FORMULATIONS, SCENARIO_CLASSES
from controller_pkg.errors import ConfigurationError


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog="run_campaign", description="Random scenarios x formulations in lockstep, scored "
        "from the simulator's ground truth; prints the claims table.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example:\n  run_campaign --n 30 --seed 0 --duration 4 --out runs/campaign\n"
        "  (30 scenarios drawn with seed 0, each played with every formulation; the scenarios, "
        "runs and\n  claims table are written under runs/campaign)")
    parser.add_argument("--n", type=int, default=30, help="number of scenarios (default 30)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the draw (default 0)")
    parser.add_argument("--duration", type=float, default=4.0,
                        help="duration of each scenario [s] (default 4)")
    parser.add_argument("--formulations", nargs="+", default=list(CAMPAIGN_FORMULATIONS),
                        choices=CAMPAIGN_FORMULATIONS, help="formulations to run (default all)")
    parser.add_argument("--classes", nargs="+", default=None, choices=list(SCENARIO_CLASSES),
                        help="scenario classes to draw from (default all)")
    parser.add_argument("--out", type=Path, default=None,
                        help="folder for scores.json, claims.md and the scenarios")
    parser.add_argument("--activation", choices=("auto", "margin", "binding"), default=None,
                        help="activation rule of every drawn adaptive-gains row (default: as "
                             "drawn, auto: the geometry's rule; margin: the paper's; binding: "
                             "the binding entry, see formulations/adaptive_gains.py; the "
                             "scenarios written to --out are as drawn)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    args = parser.parse_args(argv)
    try:
        campaign = run_campaign(
            args.n, args.seed, args.duration, args.formulations,
            tuple(args.classes) if args.classes else None,
            None if args.quiet else lambda line: print(line, flush=True),
            activation=args.activation)
    except ConfigurationError as exc:
        print(f"run_campaign: error: {exc}", file=sys.stderr)
        return 2
    print(campaign.text())
    print(f"\n{len(campaign.scores)} runs in {campaign.wall_time:.0f} s")
    if args.out is not None:
        written = campaign.write(args.out)
        print(f"wrote {written['scores']}, {written['claims']}, {written['scenarios']}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
