"""A short campaign (fixed seed, one scenario per class, 2 s each, four formulations).

The campaign plays each drawn scenario in lockstep in this process (controller library and
sim_bridge's simulator, no DDS) and scores it from the ground truth. The first test checks that
this harness is the nodes' code path: on IV-A, the ground truth it gives equals the one of
``run_in_process`` (the three nodes over DDS). The invariants asserted are the issue's targets
for adaptive gains (after the relaxed QP of issue 11 item 1); those that do not hold today are
strict xfails naming why.
"""

import dataclasses

import numpy as np
import pytest

from controller_pkg.analysis.run import load_run
from controller_pkg.campaign import (
    CAMPAIGN_FORMULATIONS,
    SCENARIO_CLASSES,
    claim_checks,
    claims_table,
    class_table,
    generate,
    ratio_median,
    run_campaign,
    run_lockstep,
    score_run,
)
from controller_pkg.campaign.claims_table import ADAPTIVE, claims_text
from controller_pkg.campaign.generate import posture_distance
from controller_pkg.campaign.run_score import RunScore, base_motion
from controller_pkg.ros.scenario_runner import run_in_process
from controller_pkg.scenario import load_scenario, parse_scenario

SEED, N, DURATION = 7, len(SCENARIO_CLASSES), 2.0


@pytest.fixture(scope="module")
def campaign():
    c = run_campaign(N, SEED, DURATION)
    print("\n" + c.text())
    return c


def adaptive(campaign, compatible=True):
    return [s for s in campaign.scores if s.formulation == ADAPTIVE
            and s.compatible == compatible]


def test_lockstep_harness_gives_the_ground_truth_of_the_nodes(tmp_path):
    scenario = dataclasses.replace(
        load_scenario("scenarios/iva_collision.yaml", "adaptive_gains"), duration=1.2)
    run_in_process(scenario, tmp_path / "nodes")
    nodes = load_run(tmp_path / "nodes").truth
    harness = run_lockstep(scenario).truth
    index = {round(t * 1e9): i for i, t in enumerate(harness.t)}
    common = [(i, index[round(t * 1e9)]) for i, t in enumerate(nodes.t)
              if round(t * 1e9) in index]
    assert len(common) >= round(scenario.duration / 0.005)  # every state from state 1 on
    a = np.array([nodes.q[i] for i, _ in common])
    b = np.array([harness.q[j] for _, j in common])
    worst = float(np.abs(a - b).max())
    moved = float(np.abs(b[-1, 7:] - b[0, 7:]).max())
    print(f"{len(common)} common states, largest difference {worst:.3g}, motion {moved:.3g}")
    assert moved > 0.1  # the shoulder targets moved the arms: the comparison is not trivial
    assert worst < 1e-9


def test_a_seed_reproduces_the_campaign(campaign):
    again = generate(N, SEED, DURATION)
    assert [g.raw for g in again] == [g.raw for g in campaign.scenarios]
    assert [g.raw for g in generate(N, SEED + 1, DURATION)] != [g.raw for g in again]
    # and a run is deterministic: the same scenario scores the same, to the last bits (with
    # ProxSuite's AVX builds a rerun differed by 1e-11 relative once: their answers depend on
    # where their memory lies; the suite runs the generic build, qp/proxsuite_build.py)
    g = campaign.scenarios[0]
    first = next(s for s in campaign.scores if s.scenario == g.name)
    rerun = score_run(run_lockstep(parse_scenario(g.raw, first.formulation)),
                      g.scenario_class, g.compatible)
    a, b = dataclasses.asdict(rerun), dataclasses.asdict(first)
    a.pop("wall_time"), b.pop("wall_time")
    numbers = [k for k, v in b.items() if isinstance(v, float)]
    assert {k: a[k] for k in numbers} == pytest.approx({k: b[k] for k in numbers}, rel=1e-8)
    assert {k: v for k, v in a.items() if k not in numbers} == \
        {k: v for k, v in b.items() if k not in numbers}


def test_the_tables_cover_every_class_and_formulation(campaign):
    assert {g.scenario_class for g in campaign.scenarios} == set(SCENARIO_CLASSES)
    assert len(campaign.scores) == N * len(CAMPAIGN_FORMULATIONS)
    table = claims_table(campaign.scores)
    assert [r[0] for r in table.rows] == list(CAMPAIGN_FORMULATIONS)
    assert all(r[1] == str(N) for r in table.rows)
    assert len(class_table(campaign.scores).rows) == N * len(CAMPAIGN_FORMULATIONS)
    text = claims_text(campaign.scores)
    assert "Targets for adaptive gains:" in text and "HF ratio adaptive/f" in text
    # every analysed constraint was reached by the drive of its class, for every formulation
    inactive = [(s.scenario, s.formulation) for s in campaign.scores if s.time_active <= 0.0]
    assert not inactive, inactive


def test_adaptive_gains_do_not_fall_on_compatible_sets(campaign):
    runs = adaptive(campaign)
    assert len(runs) == N - 1
    fallen = [(s.scenario, round(s.base_drop, 3), round(s.max_tilt, 3)) for s in runs if s.fell]
    assert not fallen, fallen


def test_adaptive_gains_chatter_less_than_every_baseline(campaign):
    for f, target in (("velocity_damper", 0.5), ("viability", 1 / 3),
                      ("viability_delprete", 1 / 3)):
        r = ratio_median(campaign.scores, f, "hf_chattering")
        print(f"HF chattering median adaptive/{f}: {r:.3g} (asserted <= {target:.2g})")
        assert r <= target


def test_adaptive_gains_chatter_10x_less_than_the_damper(campaign):
    # 0.15 on this short campaign with the iteration caps alone (then a strict xfail); 0.098
    # with the QP solve budget (qp.time_budget), which changes the baselines' relaxed cycles;
    # 0.178 with the default joint-limit rows under the paper's rule (the damper's figure fell
    # where a posture target beyond a joint limit was no longer clipped by the guard; a strict
    # xfail); 0.095 with the activation rule per geometry (activation: auto, the binding entry
    # on every row but the CoM polygons'; see bench_campaign for 30 x 4 s)
    assert ratio_median(campaign.scores, "velocity_damper", "hf_chattering") <= 0.1


def by_class(campaign, cls):
    return [s for s in campaign.scores if s.formulation == ADAPTIVE and s.scenario_class == cls]


def test_adaptive_gains_hold_compatible_sets_within_2mm(campaign):
    beyond = [(s.scenario, s.violation_m, s.violation_rad) for s in adaptive(campaign)
              if not s.violation_ok]
    assert not beyond, beyond


def test_adaptive_gains_track_moving_bounds_within_1mm(campaign):
    # a bound moved into a resting elbow, and the edges of a shrinking CoM polygon
    runs = by_class(campaign, "bound_into_state") + by_class(campaign, "com_polygon_shrinking")
    lags = [(s.scenario, s.tracking_error) for s in runs]
    print(f"moving bounds: adaptive lag {lags}")
    assert runs and all(lag is not None and lag <= 1e-3 for _, lag in lags)


def test_no_qp_failure_is_left_unhandled(campaign):
    # adaptive gains: none at all. A baseline that falls is scored as a fall; once its robot
    # is going over, the contacts the QP holds are no longer true and a held cycle is the
    # fall's consequence (a damper run failed 55 cycles from t = 1.73 s on one machine, 0 on
    # another, in a run that fell on both)
    failed = [(s.scenario, s.formulation, s.qp_failures, s.first_failure)
              for s in campaign.scores if s.qp_failures and s.formulation != "viability"
              and (s.formulation == ADAPTIVE or not s.fell)]
    assert not failed, failed


def test_no_qp_failure_with_eq21_viability(campaign):
    # 36 (then 149) failed cycles on the CoM polygon scenarios with the iteration caps alone (a
    # strict xfail); none since the solve budget (a capped solve keeps its iterate, a level out
    # of time degrades instead of failing the cycle)
    assert not any(s.qp_failures for s in campaign.scores if s.formulation == "viability")


def test_incompatible_sets_are_relaxed_and_reported_without_a_fall(campaign):
    runs = [s for s in campaign.scores if not s.compatible]
    for s in runs:
        print(f"{s.scenario} {s.formulation}: relaxed {s.relaxed_cycles} cycles (largest "
              f"{s.max_relaxation:.3g}), QP failures {s.qp_failures}, fell {s.fell}, "
              f"violation {s.violation_m}")
    assert runs and all(s.relaxed_cycles > 0 and s.qp_failures == 0 and not s.fell
                        for s in runs)


def test_collision_posture_targets_cross_delta_min():
    # every drawn drive's target posture lies 3-5 cm inside delta_min (the unconstrained motion,
    # 1.3-2.2 cm short of the target, reaches the bound); the class drew delta_min apart from
    # the target before, and 2 of the 4 drives of the seed-0 campaign rested 3-6 mm above it
    drawn = [g for g in generate(40, 0, 4.0) if g.scenario_class == "collision_posture"]
    assert len(drawn) >= 4
    for g in drawn:
        cfg = g.raw["controller"]["constraints"]["collision"]
        start = dict(zip(*g.raw["sim"]["initial_posture"].values(), strict=True))
        target = dict(start, **g.raw["timeline"][0]["posture"])
        depth = cfg["delta_min"][0] - posture_distance(tuple(cfg["pairs"][0]), target)
        assert 0.03 - 1e-4 <= depth <= 0.05 + 1e-4, (g.name, depth)


def _score(formulation, scenario="s", hf=1.0, fell=False, compatible=True):
    return RunScore(scenario, "c", compatible, formulation, fell, 0.0, 0.0, 0, "", 0, 0.0, 0.0,
                    None, hf, 1.0, None, None, 1.0)


def test_claims_judge_the_figures():
    scores = [_score(ADAPTIVE, "a", 0.05), _score("velocity_damper", "a", 1.0),
              _score(ADAPTIVE, "b", 0.3), _score("velocity_damper", "b", 1.0),
              _score(ADAPTIVE, "c", 2.0), _score("velocity_damper", "c", 1.0)]
    assert ratio_median(scores, "velocity_damper", "hf_chattering") == pytest.approx(0.3)
    checks = {c.text: c.holds for c in claim_checks(scores)}
    assert checks["0 falls (compatible sets)"] is True
    assert checks["HF chattering median adaptive/velocity_damper <= 0.1"] is False
    assert checks["HF chattering median adaptive/viability <= 0.33"] is None
    scores[0] = dataclasses.replace(scores[0], fell=True)
    assert not next(c for c in claim_checks(scores) if "falls" in c.text).holds


def test_tracking_counts_ramps_moving_the_bound_into_the_state():
    from types import SimpleNamespace

    from controller_pkg.campaign.run_score import _ramp_lag

    # two lower-bound rows (h = value - bound) 1 mm behind their bounds during a ramp
    t = np.linspace(0.0, 1.0, 201)
    trace = SimpleNamespace(name="c", t=t, n_rows=2, sign=np.array([1.0, 1.0]),
                            h=np.full((t.size, 2), -1e-3), bound=np.zeros((t.size, 2)))

    def event(row, value):
        return SimpleNamespace(kind="bound", constraint="c", rate=0.1, t=0.2, row=row,
                               value=value)
    into, away = event(0, 0.02), event(1, -0.02)  # raised: into the state; lowered: away
    assert _ramp_lag(trace, SimpleNamespace(timeline=[into]), 0.0) == pytest.approx(1e-3)
    assert _ramp_lag(trace, SimpleNamespace(timeline=[away]), 0.0) is None
    assert _ramp_lag(trace, SimpleNamespace(timeline=[into, away]), 0.0) == pytest.approx(1e-3)
    trace.sign[0] = -1.0  # an upper bound raised moves away from the state
    assert _ramp_lag(trace, SimpleNamespace(timeline=[into]), 0.0) is None


def test_tracking_beyond_the_latency_takes_out_only_the_loops_delay():
    from types import SimpleNamespace

    from controller_pkg.campaign.run_score import _ramp_lag, loop_latency

    # a lower-bound row raised at 0.1 from t = 0.2 s, followed exactly but L periods late
    # (a 2-period actuation delay: L = 3), and 0.2 mm more behind for 4 periods mid-ramp
    dt, rate, latency = 0.005, 0.1, loop_latency(2)
    t = np.arange(0.0, 1.0, dt)
    bound = rate * np.clip(t - 0.2, 0.0, 0.05)[:, None]
    value = np.concatenate([np.zeros((latency, 1)), bound[:-latency]])
    value[44:48] -= 2e-4
    trace = SimpleNamespace(name="c", t=t, n_rows=1, sign=np.array([1.0]), h=value - bound,
                            bound=bound)
    ramp = SimpleNamespace(timeline=[SimpleNamespace(kind="bound", constraint="c", rate=rate,
                                                     t=0.2, row=0, value=0.005)])
    assert latency == 3
    assert _ramp_lag(trace, ramp, 0.0) == pytest.approx(rate * latency * dt + 2e-4)
    assert _ramp_lag(trace, ramp, 0.0, latency) == pytest.approx(2e-4)
    assert _ramp_lag(trace, ramp, 0.0, latency - 1) == pytest.approx(rate * dt + 2e-4)


def test_base_motion_is_drop_and_tilt():
    class Truth:
        q = np.zeros((3, 7))
    Truth.q[:, 2] = [0.8, 0.78, 0.72]
    angle = np.deg2rad(12.0)
    Truth.q[:, 3:7] = [[0, 0, 0, 1], [np.sin(angle / 2), 0, 0, np.cos(angle / 2)],
                       [0, 0, np.sin(0.3), np.cos(0.3)]]  # the last: a yaw, no tilt
    drop, tilt = base_motion(Truth)
    assert drop == pytest.approx(0.08) and tilt == pytest.approx(angle)


def test_campaign_writes_scores_claims_and_scenarios(campaign, tmp_path):
    import json

    written = campaign.write(tmp_path / "out")
    data = json.loads(written["scores"].read_text())
    assert data["seed"] == SEED and len(data["runs"]) == len(campaign.scores)
    assert "HF ratio adaptive/f" in written["claims"].read_text()
    files = sorted(p.stem for p in written["scenarios"].glob("*.yaml"))
    assert files == sorted(g.name for g in campaign.scenarios)
    # a written scenario is a scenario file: run_scenario and analyze load it
    load_scenario(written["scenarios"] / f"{files[0]}.yaml", "viability_delprete")


def test_run_campaign_rejects_bad_arguments(capsys):
    from controller_pkg.campaign.run_campaign import main

    assert main(["--n", "0", "--quiet"]) == 2
    assert "n" in capsys.readouterr().err


def test_an_activation_rule_given_to_the_campaign_reaches_every_adaptive_row():
    from controller_pkg.campaign.campaign import _with_activation

    def adaptive(tree):
        if isinstance(tree, dict):
            yield from ([tree] if tree.get("type") == "adaptive_gains" else [])
            for v in tree.values():
                yield from adaptive(v)
        elif isinstance(tree, list):
            for v in tree:
                yield from adaptive(v)

    for g in generate(len(SCENARIO_CLASSES), 0, 2.0):
        out = _with_activation(g.raw, "binding")
        assert list(adaptive(out)) and all(f["activation"] == "binding" for f in adaptive(out))
        assert not any("activation" in f for f in adaptive(g.raw))  # the draw is untouched
        parse_scenario(out, "adaptive_gains")  # still a valid scenario
