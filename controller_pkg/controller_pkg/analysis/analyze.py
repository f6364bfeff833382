"""``analyze RUN [RUN ...] [--out DIR] [--scenario FILE] [--video]``: metrics, table, figures.

For each run (a ``run_scenario`` output folder, or a bag folder with ``scenario.yaml``) the
scenario's constraints are evaluated on the simulator's ground truth. The command prints the
comparison table and writes into ``--out`` (default: the run folder for one run,
``./analysis`` for several):

- ``metrics.json``: ``{"runs": [RunMetrics as a dict, ...]}`` (definitions in
  :mod:`controller_pkg.analysis.metrics`);
- ``results.md``: the comparison table as markdown;
- ``<scenario>_<constraint>.png``: one figure per constraint, runs side by side;
- with ``--video``: ``<run>.mp4`` per run (``.gif`` where imageio-ffmpeg is not installed)
  rendered from the ground truth with MuJoCo's offscreen renderer (EGL, else OSMesa), the
  distance witness segments coloured by h and the rows' h and bound as text, plus
  ``side_by_side.mp4`` for several runs (:mod:`controller_pkg.analysis.run_videos`).

Exit codes: 0 done, 2 a run cannot be analysed (the message names the file and what is missing).
"""

import argparse
import json
import sys
from collections import Counter
from pathlib import Path

from controller_pkg.analysis.comparison_table import comparison_table
from controller_pkg.analysis.errors import AnalysisError
from controller_pkg.analysis.plots import PlotPanel, constraint_figure, save_figure
from controller_pkg.analysis.run_analysis import RunAnalysis, analyze_run
from controller_pkg.analysis.run_videos import VideoOptions, write_videos
from controller_pkg.analysis.video_writer import FORMATS
from controller_pkg.errors import ControllerError


def _labels(paths: list[Path]) -> list[str]:
    names = [p.resolve().name for p in paths]
    repeated = [n for n, c in Counter(names).items() if c > 1]
    return [f"{p.resolve().parent.name}/{n}" if n in repeated else n
            for p, n in zip(paths, names, strict=True)]


def _size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"'{text}' is not WIDTHxHEIGHT, e.g. 640x480") from None
    return width, height


def write_outputs(analyses: list[RunAnalysis], out: Path, plots: bool = True) -> dict:
    """Write metrics.json, results.md and the figures into ``out``.

    Returns:
        dict with the paths written (``metrics``, ``results``, ``figures``) and the table.
    """
    out.mkdir(parents=True, exist_ok=True)
    table = comparison_table([a.metrics for a in analyses])
    metrics = out / "metrics.json"
    metrics.write_text(json.dumps({"runs": [a.metrics.to_dict() for a in analyses]}, indent=2)
                       + "\n")
    results = out / "results.md"
    scenarios = sorted({a.metrics.scenario for a in analyses})
    results.write_text(f"Scenario {', '.join(scenarios)}, from the simulator's ground truth "
                       "(controller_pkg.analysis).\n\n" + table.markdown() + "\n")
    figures = []
    if plots:
        names = [t.name for t in analyses[0].traces]
        for name in names:
            panels = []
            for a in analyses:
                tr = next((t for t in a.traces if t.name == name), None)
                if tr is not None:
                    label = a.metrics.formulation if len(analyses) > 1 else \
                        f"{a.metrics.run} ({a.metrics.formulation})"
                    panels.append(PlotPanel(label, tr, a.run.controller_rows, a.run.t0))
            fig = constraint_figure(panels)
            figures.append(save_figure(fig, out / f"{analyses[0].metrics.scenario}_{name}.png"))
    return {"metrics": metrics, "results": results, "figures": figures, "table": table}


def main(argv: list[str] | None = None) -> int:
    """Console entry point; returns the exit code."""
    parser = argparse.ArgumentParser(
        prog="analyze", description="Metrics, comparison table and paper-style figures of "
        "recorded runs, from the simulator's ground truth.",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example:\n  analyze runs/iva_adaptive_gains runs/iva_viability --out "
        "runs/compare --video\n  (table, metrics.json, figures, one video per run and "
        "side_by_side.mp4 in runs/compare)")
    parser.add_argument("runs", nargs="+", type=Path, metavar="RUN",
                        help="run folder (run_scenario --out) or bag folder")
    parser.add_argument("--out", type=Path, default=None,
                        help="output folder (default: the run folder, or ./analysis)")
    parser.add_argument("--scenario", type=Path, default=None,
                        help="scenario file to use instead of each run's scenario.yaml")
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.add_argument("--video", action="store_true",
                        help="also render each run (and several side by side) to a video")
    parser.add_argument("--video-fps", type=float, default=VideoOptions.fps, metavar="FPS",
                        help="video frame rate (default %(default)s)")
    parser.add_argument("--video-size", type=_size, default=(VideoOptions.width,
                        VideoOptions.height), metavar="WxH",
                        help="size of one run's image (default 640x480)")
    parser.add_argument("--video-format", choices=FORMATS, default="auto",
                        help="mp4, gif, or auto: mp4 when imageio-ffmpeg is installed")
    args = parser.parse_args(argv)
    out = args.out or (args.runs[0] if len(args.runs) == 1 else Path("analysis"))
    try:
        analyses = [analyze_run(p, args.scenario, label)
                    for p, label in zip(args.runs, _labels(args.runs), strict=True)]
        written = write_outputs(analyses, out, plots=not args.no_plots)
        if args.video:
            options = VideoOptions(args.video_fps, *args.video_size, args.video_format)
            written["figures"] += write_videos(analyses, _labels(args.runs), out, options)
    except AnalysisError as exc:
        print(f"analyze: error: {exc}", file=sys.stderr)
        return 2
    except (ControllerError, OSError) as exc:
        print(f"analyze: error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return 2
    print(written["table"].text())
    print(f"\nwrote {written['metrics']}, {written['results']}"
          + "".join(f", {f}" for f in written["figures"]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
