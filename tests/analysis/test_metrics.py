"""Metrics on synthetic signals whose answers are known in closed form."""

import math

import numpy as np
import pytest

from controller_pkg.analysis.comparison_table import comparison_table
from controller_pkg.analysis.metrics import (
    RowMetrics,
    RunMetrics,
    row_metrics,
    sample_durations,
    segments,
    sign_changes,
)

OMEGA = 2.0 * math.pi  # 1 Hz
A, C, H_D = 0.03, 0.02, 0.04  # h = C + A sin(w t): dips to -0.01, active when sin <= 2/3


def sinusoid(rate=1000.0, duration=4.0):
    t = np.arange(0.0, duration, 1.0 / rate)
    h = C + A * np.sin(OMEGA * t)
    hd = A * OMEGA * np.cos(OMEGA * t)
    return t, h, hd, np.gradient(hd, t)  # hdd by central differences, as the replay does


def test_sinusoid_crossing_the_bound():
    t, h, hd, hdd = sinusoid()
    m = row_metrics(t, h, hd, hdd, margin=H_D, noise_floor=1e-3)
    assert m["min_h"] == pytest.approx(-0.01, abs=1e-6)
    assert m["max_violation"] == pytest.approx(0.01, abs=1e-6)
    # active where sin(wt) <= 2/3: a fraction 1/2 + asin(2/3)/pi of each period
    fraction = 0.5 + math.asin(2.0 / 3.0) / math.pi
    assert m["time_active"] == pytest.approx(4.0 * fraction, abs=2e-3)
    # hd changes sign at each trough (active) and each crest (inactive): 4 counted
    assert m["sign_changes"] == 4
    assert m["sign_changes_per_s"] == pytest.approx(4 / (4.0 * fraction), rel=1e-3)
    # RMS of hdd = A w^2 sqrt(mean sin^2 over the active phases)
    theta = np.linspace(0.0, 2.0 * math.pi, 2_000_001)
    s = np.sin(theta)
    expected = A * OMEGA ** 2 * math.sqrt(np.mean(s[s <= 2.0 / 3.0] ** 2))
    assert m["rms_hdd"] == pytest.approx(expected, rel=2e-3)
    assert m["velocity_at_bound"] > 0.0  # it keeps crossing: never at rest at the bound


def test_rest_at_the_bound_with_jitter():
    rng = np.random.default_rng(1)
    t = np.arange(0.0, 3.0, 0.005)
    h = np.where(t < 1.0, H_D * (1.0 - t) ** 2, 0.0)  # stops at the bound at t = 1
    hd = np.where(t < 1.0, -2.0 * H_D * (1.0 - t), 0.0)
    quiet = hd + 1e-4 * rng.standard_normal(t.size)  # below the noise floor
    m = row_metrics(t, h, quiet, np.gradient(quiet, t), margin=H_D, noise_floor=1e-3)
    assert m["max_violation"] == 0.0 and m["min_h"] == 0.0
    assert m["sign_changes"] == 0
    assert m["velocity_at_bound"] < 1e-3
    noisy = hd + 1e-2 * rng.standard_normal(t.size)  # above it: jitter counts
    m = row_metrics(t, h, noisy, np.gradient(noisy, t), margin=H_D, noise_floor=1e-3)
    assert m["sign_changes_per_s"] > 50.0


def test_inactive_row_has_undefined_figures():
    t = np.linspace(0.0, 1.0, 201)
    m = row_metrics(t, np.full(201, 1.0), np.zeros(201), np.zeros(201), margin=0.1,
                    noise_floor=1e-3)
    assert m["time_active"] == 0.0
    assert m["sign_changes_per_s"] is None and m["rms_hdd"] is None
    assert m["velocity_at_bound"] is None
    m = row_metrics(t, np.full(201, 1.0), np.zeros(201), np.zeros(201), margin=None,
                    noise_floor=1e-3)
    assert m["time_active"] == pytest.approx(1.0)  # no margin: always active


def test_sign_changes_and_segments():
    x = np.array([1.0, -1.0, 1e-4, -1.0, 1.0, 5.0, -5.0, 1.0])
    active = np.array([1, 1, 1, 1, 1, 0, 1, 1], dtype=bool)
    # segment 1: signs + - (.) - +  -> 2; segment 2: - + -> 1; the gap is not crossed
    assert segments(active) == [(0, 5), (6, 8)]
    assert sign_changes(x, active, 1e-2) == 3
    assert sample_durations(np.array([0.0, 1.0, 3.0])).tolist() == [0.5, 1.5, 1.0]


def test_table_formats_units_and_none():
    row = RowMetrics("elbows", "a/b", "distance", "position", "m", "adaptive_gains", 0.04,
                     -0.0012, 0.0012, 2.5, None, 3, 1.2, 0.05)
    run = RunMetrics("r1", "s", "adaptive_gains", 0, 2, 100, 900.0, 1500.0, 8.0, None, None,
                     (row,))
    table = comparison_table([run])
    assert table.rows[0][3:9] == ("mm", "-1.2", "1.2", "-", "1.2", "50")
    md = table.markdown().splitlines()
    assert md[0].startswith("| run | formulation |") and len(md) == 3
    assert "r1" in table.text()
    assert run.to_dict()["rows"][0]["velocity_at_bound"] is None


def test_high_frequency_rms_keeps_only_the_chattering():
    from controller_pkg.analysis.metrics import row_metrics

    t = np.arange(0.0, 6.0, 0.005)
    slow, fast = 2.0 * np.sin(2 * np.pi * 0.5 * t), 0.3 * np.sin(2 * np.pi * 20.0 * t)
    h = np.full(t.size, -0.01)  # active throughout
    m = row_metrics(t, h, np.zeros_like(t), slow + fast, margin=0.0, noise_floor=1e-3)
    inner = slice(200, -200)  # away from the filter's ends
    assert m["rms_hdd"] == pytest.approx(np.sqrt(np.mean((slow + fast) ** 2)), rel=1e-9)
    assert m["rms_hdd_hf"] == pytest.approx(np.sqrt(np.mean(fast[inner] ** 2)), rel=0.1)
