"""A CoM polygon the CoM cannot reach standing is refused, configured or moved at run time.

Before this check, a CoM polygon outside the feet made the default controller (balance on)
topple the robot in lockstep in every direction tried (+-0.25 m in x, +-0.25 m in y: tilt
above 10 degrees, 0 to 148 held cycles): the relaxation keeps balance above it, but pulls the
CoM against balance's bound as hard as the contacts allow.
"""

import numpy as np
import pytest

from controller_pkg.config import build_controller
from controller_pkg.constraints.com_polygon import common_depth
from controller_pkg.errors import ConfigurationError, ConstraintDefinitionError


def square(cx, cy, half=0.05):
    return [[cx - half, cy - half], [cx + half, cy - half], [cx + half, cy + half],
            [cx - half, cy + half]]


def config(vertices, balance=True):
    return {"constraints": {"com": {"type": "com_polygon", "vertices": vertices,
                                    "formulation": {"type": "adaptive_gains", "h_d": 0.03}}},
            "balance": {"enabled": balance}}


def test_common_depth_of_two_squares():
    # unit normals inward: x >= 0, x <= 1, and a second square shifted by s in x
    N = np.array([[1.0, 0], [-1, 0], [0, 1], [0, -1]])
    b = np.array([0.0, -1.0, 0.0, -1.0])
    for s, depth in ((0.5, 0.25), (1.0, 0.0), (1.4, -0.2)):
        shifted = np.array([s, -1.0 - s, 0.0, -1.0])
        assert common_depth(np.vstack([N, N]), np.concatenate([b, shifted])) == \
            pytest.approx(depth, abs=1e-9)


@pytest.mark.parametrize("centre", [(0.3, 0.0), (-0.25, 0.0), (0.04, 0.25), (0.04, -0.25)])
@pytest.mark.parametrize("balance", [True, False])
def test_a_polygon_outside_the_feet_is_a_configuration_error(centre, balance):
    with pytest.raises(ConfigurationError, match="com.vertices: the polygon shares no point "
                       "with the feet's support polygon"):
        build_controller(config(square(*centre), balance))


def test_a_polygon_inside_the_feet_margin_band_only_is_refused_with_balance():
    # the feet's hull reaches x = 0.181 m; balance keeps the CoM 2 cm inside it
    inside_band = [[0.165, -0.05], [0.18, -0.05], [0.18, 0.05], [0.165, 0.05]]
    build_controller(config(inside_band, balance=False))
    with pytest.raises(ConfigurationError, match="shrunk by 0.02 m"):
        build_controller(config(inside_band, balance=True))


def test_a_bound_command_that_moves_the_polygon_off_the_feet_is_refused():
    controller = build_controller(config(square(0.05, 0.0)))
    polygon = next(p.geometry for p in controller.builder.constraints if p.name == "com")
    bound, normals = polygon.bound, polygon.normals
    back = int(np.argmax(normals[:, 0]))  # inward normal +x: x >= b
    front = int(np.argmin(normals[:, 0]))  # inward normal -x: x <= -b
    bound.set(0.09, 0.0, 0.0, back)  # narrower, still on the feet: accepted
    assert bound.value(0.0)[back] == pytest.approx(0.09)
    with pytest.raises(ConstraintDefinitionError, match="the edges cross"):
        bound.set(0.2, 0.1, 0.0, back)  # a ramp of the back edge past the front one (x <= 0.1)
    bound.set(-0.4, 0.0, 0.0, front)  # wider ahead (x <= 0.4): accepted
    with pytest.raises(ConstraintDefinitionError, match="CoM cannot get there standing"):
        bound.set(0.3, 0.0, 0.0, back)  # 0.3 <= x <= 0.4: off the feet (x <= 0.161)
    after = bound.value(1.0)
    assert after[back] == pytest.approx(0.09) and after[front] == pytest.approx(-0.4)
