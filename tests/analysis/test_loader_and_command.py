"""The loader and the ``analyze`` command on a real bag of a short closed loop."""

import json

import numpy as np
import pytest
from bag_factory import SCENARIO, TYPES, clock_cdr, make_run

from controller_pkg.analysis import analyze_run, load_run
from controller_pkg.analysis.analyze import main
from controller_pkg.analysis.errors import AnalysisError
from controller_pkg.recording import BagWriter, MessageDefinitionSource

STEPS = round(SCENARIO["duration"] / 0.005) + 1


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("analysis") / "run")


def test_loader_gives_aligned_ground_truth(run_dir):
    run = load_run(run_dir)
    gt = run.truth
    assert run.bag == run_dir / "bag" and run.t0 == 1.0
    assert gt.size == STEPS and gt.t[0] == pytest.approx(1.0)
    assert np.all(np.diff(gt.t) == pytest.approx(0.005))
    assert gt.q.shape == (STEPS, run.robot.nq) and gt.v.shape == (STEPS, run.robot.nv)
    np.testing.assert_allclose(np.linalg.norm(gt.q[:, 3:7], axis=1), 1.0)
    j = run.robot.joint_index("L_SHOULDER_R")
    assert gt.q[0, 7 + j] == pytest.approx(0.3, abs=0.02)  # the initial posture, by name
    assert 0.7 < gt.q[0, 2] < 0.9  # base height of the standing robot
    assert run.status.cycle_count[-1] == STEPS and run.formulation == "adaptive_gains"


def test_only_the_scenario_duration_is_scored(run_dir, tmp_path):
    # the same bag read with a scenario 0.2 s shorter: what the recorder kept after the end
    # of the scenario (a run shutting down) is left out of the truth and the status
    import shutil

    import yaml

    short = tmp_path / "short"
    shutil.copytree(run_dir, short)
    raw = yaml.safe_load((short / "scenario.yaml").read_text())
    raw["duration"] = SCENARIO["duration"] - 0.2
    (short / "scenario.yaml").write_text(yaml.safe_dump(raw))
    run = load_run(short)
    kept = round(raw["duration"] / 0.005) + 1
    assert run.truth.size == kept and run.truth.t[-1] == pytest.approx(1.0 + raw["duration"])
    assert run.status.t.size == kept and run.status.cycle_count[-1] == kept
    metrics = analyze_run(short).metrics
    assert metrics.sim_duration == pytest.approx(raw["duration"])
    assert metrics.cycles == kept


def test_replay_matches_the_controller_on_its_own_stamps(run_dir):
    analysis = analyze_run(run_dir)
    rows = analysis.run.controller_rows
    elbows, shoulder = analysis.traces
    for tr in analysis.traces:
        for j, row in enumerate(tr.row_names):
            log = rows[f"{tr.name}/{row}" if tr.n_rows > 1 else tr.name]
            idx = np.searchsorted(tr.t, log.t)
            # the same bound events at the same sim times: the same b(t) exactly
            np.testing.assert_allclose(tr.bound[idx, j], log.bound, atol=1e-12)
            # true h against the controller's estimate: close (estimation error only)
            assert np.max(np.abs(tr.h[idx, j] - log.h)) < 5e-3
    assert elbows.bound[-1, 0] == pytest.approx(0.08) and elbows.bound[-1, 1] == 0.06
    assert shoulder.bound[-1, 1] == 0.5
    m = analysis.metrics
    assert m.qp_failures == 0 and m.cycles == STEPS and m.step_time_median_us > 0
    assert [r.row for r in m.rows] == list(elbows.row_names + shoulder.row_names)
    assert m.rows[3].min_h == pytest.approx(0.2, abs=0.02)  # 0.5 - q(L_SHOULDER_R)


def test_analyze_writes_metrics_table_and_figures(run_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([str(run_dir), str(run_dir / "bag"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "elbows/WAIST_R_S/R_ELBOW_P_S" in printed and "min h" in printed
    data = json.loads((out / "metrics.json").read_text())
    assert len(data["runs"]) == 2 and data["runs"][0]["rows"][0]["unit"] == "m"
    table = (out / "results.md").read_text()
    assert table.count("| adaptive_gains |") == 8
    assert "HF RMS hdd" in table.splitlines()[2]
    for name in ("elbows", "left_shoulder"):
        png = out / f"analysis_test_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_table_shows_the_high_frequency_chattering():
    from controller_pkg.analysis.comparison_table import comparison_table
    from controller_pkg.analysis.metrics import RowMetrics, RunMetrics

    row = RowMetrics("elbows", "a/b", "distance", "position", "m", "viability", 0.04, 0.01,
                     0.0, 1.0, 0.0, 0, 0.0, 0.5, rms_hdd_hf=0.0123)
    run = RunMetrics("r", "s", "viability", 0, 0, 10, 1.0, 2.0, 1.0, None, None, (row,))
    table = comparison_table([run])
    assert table.rows[0][table.header.index("HF RMS hdd")] == "12.3"  # mm/s^2
    assert table.rows[0][table.header.index("RMS hdd")] == "500"


def _bag_with_clock_only(folder):
    writer = BagWriter(folder)
    cid = writer.add_topic("/clock", MessageDefinitionSource().get(TYPES["/clock"]))
    writer.write(cid, 1_000_000_000, clock_cdr(1_000_000_000))
    writer.close()


def test_clear_errors_exit_code_2(run_dir, tmp_path, capsys):
    assert main([str(tmp_path / "missing")]) == 2
    assert "no such run folder" in capsys.readouterr().err
    bad = tmp_path / "bad"
    _bag_with_clock_only(bad / "bag")
    (bad / "scenario.yaml").write_text((run_dir / "scenario.yaml").read_text())
    assert main([str(bad)]) == 2
    err = capsys.readouterr().err
    assert "/sim/ground_truth/base" in err and str(bad / "bag") in err
    assert "Traceback" not in err
    no_scenario = tmp_path / "no_scenario"
    _bag_with_clock_only(no_scenario / "bag")
    with pytest.raises(AnalysisError, match="scenario.yaml"):
        load_run(no_scenario)
    (bad / "bag" / "bag_0.mcap").write_bytes(b"not an mcap")
    assert main([str(bad)]) == 2
    assert "cannot read the bag" in capsys.readouterr().err
