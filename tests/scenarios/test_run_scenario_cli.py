"""run_scenario's command line: a non-empty --out is refused unless --force, several formulations
need {formulation} in --out (each run its own ROS domain), and a run whose
timeline the controller rejected exits non-zero, naming the rejection."""

import json

import pytest
import yaml

from controller_pkg.ros.scenario_runner import EXIT_REJECTED, EXIT_USAGE, main, sequence_domains


def scenario_file(tmp_path, posture, sim=None):
    path = tmp_path / "short.yaml"
    path.write_text(yaml.safe_dump({
        "name": "short", "duration": 0.4, **({"sim": sim} if sim else {}),
        "controller": {"tasks": {"posture": {"type": "posture", "kp": 10.0}}},
        "timeline": [{"t": 0.1, "posture": posture}]}))
    return str(path)


def test_a_non_empty_out_is_refused_and_left_alone(tmp_path, capfd):
    out = tmp_path / "run"
    out.mkdir()
    (out / "previous.txt").write_text("a previous run")
    code = main([scenario_file(tmp_path, {"L_ELBOW_P": -0.6}), "--out", str(out),
                 "--in-process"])
    err = capfd.readouterr().err
    assert code == EXIT_USAGE
    assert str(out) in err and "not empty" in err and "--force" in err
    assert sorted(p.name for p in out.iterdir()) == ["previous.txt"]
    assert (out / "previous.txt").read_text() == "a previous run"


@pytest.mark.parametrize(("posture", "rejected"), [({"L_ELBOW_P": -0.6}, False),
                                                   ({"L_KNEE": 50.0}, True)])
def test_exit_code_tells_whether_the_controller_rejected_an_event(tmp_path, capfd, posture,
                                                                  rejected):
    out = tmp_path / "run"
    out.mkdir()
    (out / "stale.txt").write_text("")
    code = main([scenario_file(tmp_path, posture), "--out", str(out), "--force",
                 "--in-process", "--no-analysis"])
    err = capfd.readouterr().err
    report = json.loads((out / "timeline.json").read_text())
    assert not (out / "stale.txt").exists() and (out / "bag").is_dir()
    assert report["events_sent"] == 1
    if rejected:
        assert code == EXIT_REJECTED, err
        assert report["rejected_inputs"] == 1 and report["controller_events"]["events.target"]
        assert "L_KNEE" in report["last_error"] and "outside its limits" in err
    else:
        assert code == 0, err
        assert report["rejected_inputs"] == 0 and not report["last_error"]


def test_several_formulations_need_a_formulation_in_out_and_distinct_domains(tmp_path, capfd):
    code = main(["scenarios/iva_collision.yaml", "--formulation", "adaptive_gains,viability",
                 "--out", str(tmp_path / "run")])
    assert code == EXIT_USAGE and "{formulation}" in capfd.readouterr().err
    assert not (tmp_path / "run").exists()
    for base in (1, 57, 100, 101, 200):
        domains = sequence_domains(base, 5)
        lo = 1 if base <= 100 else 101
        assert domains[0] == base and len(set(domains)) == 5
        assert all(lo <= d <= lo + 99 for d in domains)


@pytest.mark.parametrize("timeout", [0.5, 1e-4])
def test_a_lockstep_run_says_whether_it_is_reproducible(tmp_path, capfd, timeout):
    """A lockstep run whose simulator advanced without the answer (its lockstep timeout: a
    stalled machine, here a timeout far below the controller's cycle) is not reproducible,
    and the run says so (timeline.json, stderr); with the default timeout it is."""
    out = tmp_path / "run"
    code = main([scenario_file(tmp_path, {"L_ELBOW_P": -0.6},
                               {"lockstep": {"timeout": timeout}}),
                 "--out", str(out), "--no-analysis"])
    err = capfd.readouterr().err
    report = json.loads((out / "timeline.json").read_text())
    assert code == 0, err
    if timeout == 0.5:
        assert report["reproducible"] and report["lockstep_timeouts"] == 0, report
        assert "not reproducible" not in err
    else:
        assert not report["reproducible"] and report["lockstep_timeouts"] >= 10, report
        assert "not reproducible" in err and "lockstep.timeout" in err
