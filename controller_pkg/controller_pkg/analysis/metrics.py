r"""Evaluation figures of a run, from the ground truth (DESIGN.md, "Evaluation numbers").

Notation per constraint row, on the ground-truth samples ``t_i`` (sim time): ``h`` the true
constraint value (>= 0 feasible), ``hd`` and ``hdd`` its true derivatives
(:mod:`.constraint_replay`), ``dt_i`` the duration a sample stands for (half the gap to each
neighbour), ``m`` the activation margin.

POSITION rows (distance, CoM polygon, joint position, box, field of view), unit ``u``:

- ``m = h_d`` of the row's formulation; none configured: every sample is active.
- active samples: ``h_i <= m``. ``time_active = sum(dt_i over active samples)`` [s].
- ``min_h = min_i h_i`` [u]; ``max_violation = max(0, -min_h)`` [u].
- ``velocity_at_bound`` [u/s]: the median of ``|hd_i|`` over the active samples of the last
  half of the active time (the later half of the active samples, by count) that are also
  within ``0.1 h_d`` of the bound (``h_i < 0.1 h_d``); None when there is no such sample (or
  no h_d). It says whether the row came to rest at its bound (0) or keeps hitting it.
- ``sign_changes`` / ``sign_changes_per_s``: in each contiguous active segment, the signs of
  ``hd`` at the samples that are moving (``|hd_i| > noise_floor``, ``analysis.noise_floor``,
  default 1e-3 u/s) are listed in time order and each change counted (a pass through the
  noise band counts once); the total over all segments divided by ``time_active`` [1/s].
- ``rms_hdd = sqrt(mean(hdd_i^2 over active samples))`` [u/s^2]: the primary chattering
  figure.
- ``rms_hdd_hf``: the same RMS of ``hdd`` minus its zero-phase low-pass at
  ``HF_CUTOFF_HZ`` (3 Hz, a 2nd-order Butterworth run forwards and backwards over the whole
  trace): the high-frequency chattering, without the motion the task itself asks for.

VELOCITY rows (joint velocity, relative velocity; ``h`` is the velocity margin), unit ``u``
the rate's (m/s, rad/s):

- ``m = analysis.velocity_margin`` [u] if set, else ``0.1 max_i |b_i|`` (the bound's scale;
  ``1e-3`` if the bound is 0 throughout): active samples ``h_i <= m``.
- ``min_h``, ``max_violation``, ``time_active`` as above (in u).
- ``velocity_at_bound`` is None (h is already a velocity).
- ``sign_changes`` of ``hd`` (the true h-dot, [u/s]) while active and moving
  (``|hd_i| > analysis.acceleration_noise_floor``, default 1e-2 u/s), per second as above.
- ``rms_hdd`` is the RMS of ``hd`` while active [u/s]: the row's acceleration-level
  quantity, the chattering figure of a velocity bound.

Undefined figures (no active sample) are None. Run-level figures come from
``/controller/status``: ``qp_failures`` and ``missed_deadlines`` are the last cumulative
counts, ``cycles`` the last ``cycle_count``, ``step_time_median_us`` / ``step_time_p99_us``
the median and 99th percentile of ``total_time_us``; ``sim_duration`` is the span of the
ground-truth stamps [s]; ``real_duration`` the wall-clock span of the status messages [s]: of
their publish (DDS source) times, else of their log times, whichever is a wall-clock time
(after 1973; a recorder with ``use_sim_time`` logs sim time), else None;
``real_time_factor = sim_duration / real_duration``; ``fall`` is the base's largest drop and
tilt from its pose at state 0 (:mod:`.fall_check`: a fall beyond 5 cm or 10 degrees).
"""

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from controller_pkg.analysis.constraint_replay import ConstraintTrace
from controller_pkg.analysis.controller_log import ControllerStatusLog
from controller_pkg.analysis.fall_check import FallCheck
from controller_pkg.constraints import ConstraintKind

#: Defaults of the scenario's ``analysis`` section.
DEFAULT_NOISE_FLOOR = 1e-3
DEFAULT_ACCELERATION_NOISE_FLOOR = 1e-2
VELOCITY_MARGIN_FRACTION = 0.1
AT_BOUND_FRACTION = 0.1
_WALL_CLOCK_AFTER_S = 1e8


@dataclass(frozen=True)
class RowMetrics:
    """Figures of one constraint row (definitions: module docstring).

    Attributes:
        constraint: constraint name.
        row: row name.
        geometry: geometry type.
        kind: "position" or "velocity".
        unit: unit u of h.
        formulation: formulation type.
        margin: activation margin m in [u], or None (every sample active).
        min_h: in [u].
        max_violation: in [u], >= 0.
        time_active: in [s].
        velocity_at_bound: in [u/s], or None.
        sign_changes: count over the active time.
        sign_changes_per_s: in [1/s], or None.
        rms_hdd: in [u/s^2] (VELOCITY rows: RMS of h-dot in [u/s]), or None.
    """

    constraint: str
    row: str
    geometry: str
    kind: str
    unit: str
    formulation: str
    margin: float | None
    min_h: float
    max_violation: float
    time_active: float
    velocity_at_bound: float | None
    sign_changes: int
    sign_changes_per_s: float | None
    rms_hdd: float | None
    rms_hdd_hf: float | None = None


@dataclass(frozen=True)
class RunMetrics:
    """Figures of one run (definitions: module docstring).

    Attributes:
        run: run label (its folder).
        scenario: scenario name.
        formulation: the scenario's selected formulation.
        qp_failures: last cumulative count.
        missed_deadlines: last cumulative count.
        cycles: last cycle count.
        step_time_median_us: controller step time median in [us].
        step_time_p99_us: 99th percentile in [us].
        sim_duration: in [s].
        real_duration: in [s], or None.
        real_time_factor: sim / real, or None.
        rows: the constraint rows.
        fall: base drop and tilt from the start pose (ground truth), or None.
    """

    run: str
    scenario: str
    formulation: str
    qp_failures: int
    missed_deadlines: int
    cycles: int
    step_time_median_us: float | None
    step_time_p99_us: float | None
    sim_duration: float
    real_duration: float | None
    real_time_factor: float | None
    rows: tuple[RowMetrics, ...]
    fall: FallCheck | None = None

    def to_dict(self) -> dict:
        """A JSON-serialisable dict (NaN and inf become None)."""
        return json_ready(dataclasses.asdict(self))


def json_ready(x):
    """``x`` with NaN and inf as None and numpy scalars as Python numbers (nested)."""
    if isinstance(x, dict):
        return {k: json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_ready(v) for v in x]
    if isinstance(x, float | np.floating):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def sample_durations(t: np.ndarray) -> np.ndarray:
    """The time each sample stands for: half the gap to each neighbour [s], shape (N,)."""
    t = np.asarray(t, dtype=float)
    if t.size < 2:
        return np.zeros_like(t)
    gaps = np.diff(t)
    return 0.5 * (np.concatenate([[0.0], gaps]) + np.concatenate([gaps, [0.0]]))


def segments(mask: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous True runs of ``mask`` as [start, stop) index pairs."""
    m = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


def sign_changes(x: np.ndarray, active: np.ndarray, noise_floor: float) -> int:
    """Sign changes of ``x`` over the moving samples (|x| > noise_floor) of each active segment.

    Args:
        x: signal, shape (N,).
        active: where it is counted, shape (N,).
        noise_floor: |x| at or below this is "not moving" [unit of x].
    """
    count = 0
    for a, b in segments(active):
        seg = x[a:b]
        s = np.sign(seg[np.abs(seg) > noise_floor])
        count += int(np.count_nonzero(s[1:] != s[:-1]))
    return count


def row_metrics(
    t: np.ndarray, h: np.ndarray, hd: np.ndarray, chatter: np.ndarray, *,
    margin: float | None, noise_floor: float, at_bound: bool = True,
) -> dict:
    """The figures of one row from its signals (the numbers of :class:`RowMetrics`).

    Args:
        t: sample times in [s], shape (N,).
        h: true h, shape (N,).
        hd: the signal whose sign changes are counted (hd; VELOCITY rows: h-dot), shape (N,).
        chatter: the signal whose RMS is the chattering figure (hdd; VELOCITY rows: h-dot).
        margin: activation margin (h <= margin is active), None: every sample active.
        noise_floor: "moving" threshold on |hd|.
        at_bound: compute the velocity at the bound (POSITION rows with a margin).

    Returns:
        dict with min_h, max_violation, time_active, velocity_at_bound, sign_changes,
        sign_changes_per_s, rms_hdd.
    """
    t, h, hd, chatter = (np.asarray(x, dtype=float) for x in (t, h, hd, chatter))
    active = np.ones(h.size, dtype=bool) if margin is None else h <= margin
    dur = sample_durations(t)
    time_active = float(dur[active].sum())
    min_h = float(np.min(h)) if h.size else math.nan
    changes = sign_changes(hd, active, noise_floor)
    idx = np.flatnonzero(active)
    velocity = None
    if at_bound and margin is not None and idx.size:
        late = idx[idx.size // 2:]
        near = late[h[late] < AT_BOUND_FRACTION * margin]
        if near.size:
            velocity = float(np.median(np.abs(hd[near])))
    c = chatter[idx]
    c = c[np.isfinite(c)]
    hf = high_frequency(t, chatter)[idx]
    hf = hf[np.isfinite(hf)]
    return {
        "min_h": min_h,
        "max_violation": max(0.0, -min_h),
        "time_active": time_active,
        "velocity_at_bound": velocity,
        "sign_changes": changes,
        "sign_changes_per_s": changes / time_active if time_active > 0.0 else None,
        "rms_hdd": float(np.sqrt(np.mean(c ** 2))) if c.size else None,
        "rms_hdd_hf": float(np.sqrt(np.mean(hf ** 2))) if hf.size else None,
    }


#: Cut-off of the low-pass removed from hdd for ``rms_hdd_hf`` [Hz].
HF_CUTOFF_HZ = 3.0


def high_frequency(t: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``x`` minus its zero-phase low-pass at HF_CUTOFF_HZ (NaN where x is not finite)."""
    from scipy.signal import butter, filtfilt

    out = np.full(x.shape, np.nan)
    ok = np.isfinite(x)
    if np.count_nonzero(ok) < 16 or t.size < 2:
        return out
    dt = float(np.median(np.diff(t)))
    if not dt > 0:
        return out
    b, a = butter(2, HF_CUTOFF_HZ * 2.0 * dt)  # normalised to the Nyquist frequency
    xf = np.where(ok, x, 0.0)
    out[ok] = (xf - filtfilt(b, a, xf))[ok]
    return out


def velocity_margin(bound: np.ndarray, analysis: Mapping) -> float:
    """Activation margin of a VELOCITY row (module docstring) [unit]."""
    if analysis.get("velocity_margin") is not None:
        return float(analysis["velocity_margin"])
    scale = float(np.max(np.abs(bound))) if np.size(bound) else 0.0
    return VELOCITY_MARGIN_FRACTION * scale if scale > 0.0 else 1e-3


def constraint_metrics(trace: ConstraintTrace, analysis: Mapping) -> list[RowMetrics]:
    """The figures of every row of one constraint."""
    out = []
    position = trace.kind is ConstraintKind.POSITION
    for j, row in enumerate(trace.row_names):
        if position:
            margin = trace.h_d
            numbers = row_metrics(
                trace.t, trace.h[:, j], trace.hd[:, j], trace.hdd[:, j], margin=margin,
                noise_floor=float(analysis.get("noise_floor", DEFAULT_NOISE_FLOOR)))
        else:
            margin = velocity_margin(trace.bound[:, j], analysis)
            numbers = row_metrics(
                trace.t, trace.h[:, j], trace.hd[:, j], trace.hd[:, j], margin=margin,
                noise_floor=float(analysis.get("acceleration_noise_floor",
                                               DEFAULT_ACCELERATION_NOISE_FLOOR)),
                at_bound=False)
        out.append(RowMetrics(
            constraint=trace.name, row=row, geometry=trace.geometry_type,
            kind=trace.kind.value, unit=trace.unit, formulation=trace.formulation,
            margin=margin, **numbers))
    return out


def run_metrics(
    run: str, scenario: str, formulation: str, status: ControllerStatusLog,
    traces: Sequence[ConstraintTrace], analysis: Mapping, sim_duration: float,
    fall: FallCheck | None = None,
) -> RunMetrics:
    """The figures of a run: counters and step times from the status, rows from the traces."""
    times = status.total_time_us
    has = times.size > 0
    real = None
    for wall in (status.publish_time, status.log_time):
        if wall.size > 1 and float(np.median(wall)) > _WALL_CLOCK_AFTER_S:
            real = float(wall.max() - wall.min())
            break
    rows = tuple(r for tr in traces for r in constraint_metrics(tr, analysis))
    return RunMetrics(
        run=run, scenario=scenario, formulation=formulation,
        qp_failures=int(status.qp_failures[-1]) if has else 0,
        missed_deadlines=int(status.missed_deadlines[-1]) if has else 0,
        cycles=int(status.cycle_count[-1]) if has else 0,
        step_time_median_us=float(np.median(times)) if has else None,
        step_time_p99_us=float(np.percentile(times, 99)) if has else None,
        sim_duration=float(sim_duration), real_duration=real,
        real_time_factor=sim_duration / real if real else None, rows=rows, fall=fall,
    )
