"""The fall check: base drop and tilt from the start pose, thresholds 5 cm and 10 degrees."""

import dataclasses
import json

import numpy as np
import pinocchio as pin
import pytest

from controller_pkg.analysis.fall_check import check_fall
from controller_pkg.analysis.ground_truth import GroundTruth


def _truth(z, pitch, start_pitch=0.0):
    """A base at heights z [m], pitched by ``start_pitch + pitch`` [rad], over 1 s."""
    n = len(z)
    q = np.zeros((n, 7))
    q[:, 2] = z
    for i, a in enumerate(pitch):
        q[i, 3:7] = pin.Quaternion(pin.rpy.rpyToMatrix(0.0, start_pitch + a, 0.0)).coeffs()
    return GroundTruth(np.linspace(0.0, 1.0, n), q, np.zeros((n, 6)), ())


@pytest.mark.parametrize(("drop", "tilt_deg", "fell"), [
    (0.04, 9.0, False), (0.06, 0.0, True), (0.0, 11.0, True), (0.049, 9.9, False)])
def test_drop_and_tilt_against_the_thresholds(drop, tilt_deg, fell):
    check = check_fall(_truth([0.8, 0.8 - drop, 0.8], [0.0, np.deg2rad(tilt_deg), 0.0]))
    assert check.max_drop == pytest.approx(drop)
    assert np.rad2deg(check.max_tilt) == pytest.approx(tilt_deg, abs=1e-6)
    assert check.fell == fell
    assert json.loads(json.dumps(dataclasses.asdict(check)))["fell"] == fell  # metrics.json


def test_tilt_is_relative_to_the_start_pose_and_samples_before_start_are_ignored():
    # a base pitched 20 deg at rest is not tilted; what happened before t_start does not count
    check = check_fall(_truth([0.5, 0.8, 0.8], [0.5, 0.0, 0.0], start_pitch=0.35), t_start=0.5)
    assert check.max_drop == 0.0 and check.max_tilt == pytest.approx(0.0, abs=1e-7)
    assert not check.fell
    rising = check_fall(_truth([0.8, 0.9, 0.85], [0.0, 0.0, 0.0]))
    assert rising.max_drop == 0.0  # above the start is not a drop
