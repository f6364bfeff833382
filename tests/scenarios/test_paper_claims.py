"""The paper's claims, asserted from ground truth on the scenarios (in-process, lockstep).

Each run plays a scenario file with every node in this process (``run_in_process``), records it
to MCAP and analyses the bag with ``controller_pkg.analysis`` (true state only). The figures are
printed so the log shows what was measured.
"""

import numpy as np
import pytest
import yaml
from scipy.signal import butter, filtfilt

from controller_pkg.analysis.run_analysis import analyze_run
from controller_pkg.ros.scenario_runner import STATE0_TIME, run_in_process
from controller_pkg.scenario import load_scenario, parse_scenario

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
                                  "bound_moving_into_state", "joint_limit_fast_approach",
                                  "hand_into_torso", "left_hand_into_torso",
                                  "hands_into_torso", "head_into_torso", "hand_into_thigh"])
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
    # CoM: the paper reports <= 2 mm brief overshoots on HRP-4 (issue 11 item 5). Measured from
    # ground truth: 1.4 mm. It was 10.9 mm while the right hand's unreachable target pulled at
    # kp |e| without limit (the same run with right_hand max_error 10 m: 10.9 mm): the swing's
    # push on the resting CoM grew with the target's distance. The default task-error
    # saturation (reach / 16, 4.8 cm on JVRC-1) bounds that pull; the rest (ankle flex the base
    # estimate does not see) stays within the paper's figure.
    assert max(r.max_violation for r in com) <= 0.002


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


def high_frequency_rms(trace, row: int) -> float:
    """RMS of true hdd minus its zero-phase 3 Hz low-pass, over h <= h_d (ground truth)."""
    fs = 1.0 / np.median(np.diff(trace.t))
    b, a = butter(2, 3.0 / (0.5 * fs))
    hdd = trace.hdd[:, row]
    hf = hdd - filtfilt(b, a, hdd)
    inside = trace.h[:, row] <= trace.h_d
    return float(np.sqrt(np.mean(hf[inside] ** 2)))


def test_a_fast_joint_limit_approach_with_a_budget_does_not_chatter(tmp_path_factory):
    """Issue 11 item 2: elbows driven past their limit under posture kp 40 (1.8 rad/s at h_d).

    With the paper's rule the row activates at h_d = 0.1 rad and asks hd0^2 / h_d = 33 rad/s^2
    at once: the joint is stopped hard (behind its soft position servo), and the stiff gains
    stay latched at the bound. With a_max = 15 rad/s^2 (and the joints' default rule, the
    binding entry) it activates earlier, where hd^2 / h reaches a_max, with softer gains.
    Measured (lockstep, paper's rule -> budget with the margin rule): high-frequency RMS hdd
    2.07 -> 0.14 rad/s^2 on the elbows (x0.07; viability 1.86, damper 8.45), violation 0.01
    mrad -> 0 (h >= 0.09 mrad).
    """
    raw = yaml.safe_load(open(f"{SCENARIOS}/joint_limit_fast_approach.yaml"))
    budget = run(tmp_path_factory, "joint_limit_fast_approach", "adaptive_gains")
    del raw["formulations"]["adaptive_gains"]["a_max"]
    raw["formulations"]["adaptive_gains"]["activation"] = "margin"  # the paper's rule alone
    out = tmp_path_factory.mktemp("joint_limit_fast_approach_paper")
    run_in_process(parse_scenario(raw, "adaptive_gains"), out)
    paper = analyze_run(out)
    traces = [next(t for t in a.traces if t.name == "arm_limits") for a in (budget, paper)]
    assert budget.metrics.qp_failures == 0
    for row in ("R_ELBOW_P:upper", "L_ELBOW_P:upper"):
        k = traces[0].row_names.index(row)
        hf_budget, hf_paper = (high_frequency_rms(t, k) for t in traces)
        speed = -traces[1].hd[:, k][traces[1].h[:, k] <= 0.1].min()
        print(f"{row}: approach {speed:.2f} rad/s; HF RMS hdd budget {hf_budget:.3f}, paper "
              f"{hf_paper:.3f} rad/s^2 (ratio {hf_budget / hf_paper:.3f}); min h budget "
              f"{1e3 * traces[0].h[:, k].min():.3f}, paper {1e3 * traces[1].h[:, k].min():.3f}"
              " mrad")
        assert speed > 1.5  # a fast approach, as designed
        assert traces[0].h[:, k].min() > -1e-4  # no violation (encoder noise level)
        assert traces[0].h[-1, k] < 0.01  # it still reaches the limit
        assert hf_budget < 0.3 * hf_paper
