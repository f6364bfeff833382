"""The paper's claims, asserted from ground truth on the scenarios (in-process, lockstep).

Each run plays a scenario file with every node in this process (``run_in_process``), records it
to MCAP and analyses the bag with ``controller_pkg.analysis`` (true state only). The figures are
printed so the log shows what was measured.
"""

import numpy as np
import pytest

from controller_pkg.analysis.run_analysis import analyze_run
from controller_pkg.ros.scenario_runner import STATE0_TIME, run_in_process
from controller_pkg.scenario import load_scenario

SCENARIOS = "scenarios"
RUNS = {}


def run(tmp_path_factory, name, formulation):
    """Play a scenario once per session and formulation; returns its analysis."""
    key = (name, formulation)
    if key not in RUNS:
        scenario = load_scenario(f"{SCENARIOS}/{name}.yaml", formulation)
        out = tmp_path_factory.mktemp(f"{name}_{formulation}")
        run_in_process(scenario, out)
        RUNS[key] = analyze_run(out)
    return RUNS[key]


def rows(analysis, constraint):
    return [r for r in analysis.metrics.rows if r.constraint == constraint]


def test_iva_adaptive_holds_the_distance_without_chattering(tmp_path_factory):
    adaptive = run(tmp_path_factory, "iva_collision", "adaptive_gains")
    damper = run(tmp_path_factory, "iva_collision", "velocity_damper")
    viability = run(tmp_path_factory, "iva_collision", "viability")
    for a in (adaptive, damper, viability):
        m = a.metrics
        for r in rows(a, "elbows"):
            print(f"{m.formulation:16s} {r.row:26s} min h {1e3 * r.min_h:7.3f} mm, viol "
                  f"{1e3 * r.max_violation:6.3f} mm, v@bound {1e3 * r.velocity_at_bound:6.3f}"
                  f" mm/s, sign ch. {r.sign_changes_per_s:5.2f}/s, RMS hdd "
                  f"{1e3 * r.rms_hdd:6.1f} mm/s^2, QP failures {m.qp_failures}")
    assert adaptive.metrics.qp_failures == 0
    for r, rd, rv in zip(rows(adaptive, "elbows"), rows(damper, "elbows"),
                         rows(viability, "elbows"), strict=True):
        assert r.time_active > 3.0  # the elbows were driven into the margin and held there
        assert r.max_violation <= 2e-3
        assert r.velocity_at_bound < 1e-3  # [m/s]: stopped at the bound
        # chattering: clearly below both baselines
        ratio_sc = r.sign_changes_per_s / min(rd.sign_changes_per_s, rv.sign_changes_per_s)
        ratio_damper, ratio_viab = r.rms_hdd / rd.rms_hdd, r.rms_hdd / rv.rms_hdd
        print(f"{r.row}: sign changes adaptive/best baseline {ratio_sc:.3f}; RMS hdd "
              f"adaptive/damper {ratio_damper:.2f}, adaptive/viability {ratio_viab:.2f}")
        assert ratio_sc < 0.2
        assert ratio_damper < 0.8
        assert ratio_viab < 0.4


def test_iva_variable_bound_is_tracked_from_a_violated_start(tmp_path_factory):
    a = run(tmp_path_factory, "iva_variable_bound", "adaptive_gains")
    assert a.metrics.qp_failures == 0
    trace = next(t for t in a.traces if t.name == "elbows")
    t = trace.t - STATE0_TIME
    h0 = trace.h[np.searchsorted(t, 0.0)]
    print(f"h at t = 0: {1e3 * h0.round(4)} mm (violated start)")
    assert np.all(h0 < 0.0)
    # delta_min >= delta_target (about 4.6 cm): delta converges to delta_min
    for t_check, bound in ((7.5, 0.06), (10.8, 0.08)):
        i = np.searchsorted(t, t_check)
        delta = trace.value[i]
        print(f"t = {t_check} s: delta_min {bound} m, delta {delta.round(4)} m")
        np.testing.assert_allclose(trace.bound[i], bound, atol=1e-9)
        assert np.all(np.abs(delta - bound) < 4e-3)
    # delta_min (3 cm) below delta_target: delta settles above the bound, at the target
    end = trace.value[-1]
    print(f"end: delta_min 0.03 m, delta {end.round(4)} m")
    assert np.all(end > 0.03 + 5e-3) and np.all(end < 0.06)


def test_ivc_velocity_bound_holds_with_gamma_10(tmp_path_factory):
    g10 = run(tmp_path_factory, "ivc_relative_velocity", "adaptive_gains")
    g200 = run(tmp_path_factory, "ivc_relative_velocity", "velocity_damper")
    for a, label in ((g10, "gamma 10"), (g200, "gamma 1/dt = 200")):
        for r in rows(a, "elbow_speed"):
            print(f"{label:16s} {r.row:26s} min margin {1e3 * r.min_h:7.2f} mm/s, viol "
                  f"{1e3 * r.max_violation:6.2f} mm/s, RMS h-dot {1e3 * (r.rms_hdd or 0):7.1f}"
                  f" mm/s^2, QP failures {a.metrics.qp_failures}")
    assert g10.metrics.qp_failures == 0
    for r in rows(g10, "elbow_speed"):
        assert r.time_active > 1.0
        assert r.max_violation < 5e-3  # [m/s]


@pytest.mark.parametrize("name", ["iva_collision", "iva_variable_bound",
                                  "ivb_com_joint_limits", "ivc_relative_velocity",
                                  "bound_moving_into_state"])
def test_scenario_files_are_valid(name):
    s = load_scenario(f"{SCENARIOS}/{name}.yaml")
    assert s.duration > 0 and s.timeline


def test_ivb_com_polygon_and_shoulder_limits_together(tmp_path_factory):
    a = run(tmp_path_factory, "ivb_com_joint_limits", "adaptive_gains")
    m = a.metrics
    com = rows(a, "com_polygon")
    shoulder = rows(a, "left_shoulder")
    for r in com + shoulder:
        v = r.velocity_at_bound
        print(f"{r.constraint}/{r.row}: min h {r.min_h:.5f} {r.unit}, violation "
              f"{r.max_violation:.5f} {r.unit}, v@bound {v if v is None else round(v, 5)}, "
              f"active {r.time_active:.2f} s")
    assert m.qp_failures == 0
    base_z = a.run.truth.q[:, 2]
    assert base_z.min() > base_z[0] - 0.02  # no fall
    # Joint limits: reached (active) and held within the paper's 0.01 rad, at rest.
    hit = [r for r in shoulder if r.time_active > 1.0]
    assert {r.row for r in hit} == {"L_SHOULDER_R:upper", "L_SHOULDER_P:lower"}
    for r in hit:
        assert r.max_violation <= 0.01
        assert r.velocity_at_bound is not None and r.velocity_at_bound < 0.01
    # CoM: the paper reports <= 2 mm brief overshoots on HRP-4; here the left-arm swing with
    # ankle compliance gives about 10 mm (a known gap, see the scenario file): bound it.
    assert max(r.max_violation for r in com) < 0.015


def test_a_bound_moving_into_the_state_is_followed_within_1mm(tmp_path_factory):
    """Issue 11 item 3: resting on delta_min, the bound moves 3 cm into the state at 0.1 m/s.

    Measured (lockstep): adaptive 0 mm behind (0.2 mm ahead; 7.3 mm behind with the gains
    latched at rest, before bound events re-latched), velocity damper 0.5 mm, viability 0.6 mm.
    """
    a = run(tmp_path_factory, "bound_moving_into_state", "adaptive_gains")
    assert a.metrics.qp_failures == 0
    trace = next(t for t in a.traces if t.name == "elbows")
    t = trace.t - STATE0_TIME
    rest, moving = np.searchsorted(t, 3.95), t >= 4.0
    print(f"h at rest before the ramp: {1e3 * trace.h[rest].round(5)} mm")
    assert np.all(np.abs(trace.h[rest]) < 3e-3)  # resting on the bound when it starts
    behind = (trace.bound - trace.value)[moving].max(axis=0)
    print(f"behind the moving bound: {1e3 * behind.round(5)} mm")
    np.testing.assert_allclose(trace.bound[-1], 0.09, atol=1e-9)  # the ramp was played
    assert np.all(behind < 1e-3)
