"""The comparison table of ``analyze``: one line per run x constraint row.

Columns: run, formulation, constraint/row, unit, min h, max violation, velocity at bound,
sign changes/s, RMS hdd, HF RMS hdd (RMS of hdd minus its zero-phase 3 Hz low-pass: the
high-frequency chattering), QP failures, missed deadlines, step time median / p99 [us].
Lengths are shown in mm (and mm/s, mm/s^2), angles in rad; the ``unit`` column gives the unit
of min h and max violation, the others follow as unit/s and unit/s^2 (for velocity rows the
RMS column is the RMS of h-dot, unit/s).
"""

from collections.abc import Sequence
from dataclasses import dataclass

from controller_pkg.analysis.metrics import RowMetrics, RunMetrics

#: Display scaling per base unit: (shown unit, factor).
DISPLAY = {"m": ("mm", 1e3), "m/s": ("mm/s", 1e3), "rad": ("rad", 1.0),
           "rad/s": ("rad/s", 1.0)}
HEADER = ("run", "formulation", "constraint/row", "unit", "min h", "max viol.", "v at bound",
          "sign ch./s", "RMS hdd", "HF RMS hdd", "QP fail", "missed", "step med/p99 [us]")
_RIGHT = frozenset(range(4, len(HEADER)))


@dataclass(frozen=True)
class ComparisonTable:
    """The table as cells, and its two renderings.

    Attributes:
        header: column titles.
        rows: one tuple of cell strings per run x constraint row.
    """

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]

    def text(self) -> str:
        """Aligned plain text (for the terminal)."""
        widths = [max(len(r[i]) for r in (self.header, *self.rows)) for i in
                  range(len(self.header))]

        def line(cells):
            return "  ".join(c.rjust(w) if i in _RIGHT else c.ljust(w)
                             for i, (c, w) in enumerate(zip(cells, widths, strict=True)))

        rule = "  ".join("-" * w for w in widths)
        return "\n".join([line(self.header), rule, *(line(r) for r in self.rows)])

    def markdown(self) -> str:
        """A GitHub markdown table (for README.md / results.md)."""
        align = ["---:" if i in _RIGHT else "---" for i in range(len(self.header))]
        out = ["| " + " | ".join(self.header) + " |", "|" + "|".join(align) + "|"]
        out += ["| " + " | ".join(r) + " |" for r in self.rows]
        return "\n".join(out)


def fmt(x, factor: float = 1.0) -> str:
    """A number with 3 significant digits, '-' for None."""
    if x is None:
        return "-"
    if isinstance(x, int):
        return str(x)
    y = x * factor
    return "0" if y == 0 else f"{y:.3g}"


def _row_cells(run: RunMetrics, r: RowMetrics) -> tuple[str, ...]:
    unit, k = DISPLAY.get(r.unit, (r.unit, 1.0))
    step = f"{fmt(run.step_time_median_us)} / {fmt(run.step_time_p99_us)}"
    return (run.run, run.formulation, f"{r.constraint}/{r.row}", unit, fmt(r.min_h, k),
            fmt(r.max_violation, k), fmt(r.velocity_at_bound, k), fmt(r.sign_changes_per_s),
            fmt(r.rms_hdd, k), fmt(r.rms_hdd_hf, k), str(run.qp_failures),
            str(run.missed_deadlines), step)


def comparison_table(runs: Sequence[RunMetrics]) -> ComparisonTable:
    """The table of several runs (rows grouped by constraint row, then by run)."""
    keys: list[tuple[str, str]] = []
    for run in runs:
        for r in run.rows:
            if (r.constraint, r.row) not in keys:
                keys.append((r.constraint, r.row))
    rows = [_row_cells(run, r) for key in keys for run in runs for r in run.rows
            if (r.constraint, r.row) == key]
    return ComparisonTable(HEADER, tuple(rows))
