"""Every JVRC-1 pair: the controller's distances against coal, and coal against itself.

The smaller, seeded version of tests/bench/bench_fcl_vs_coal.py (same CrossCheck): 2000
random configurations within the joint limits, each querying an eighth of the 553 pairs, so
every pair gets 250 samples (about 3 s of CPU).
"""

import numpy as np
import pytest
from bench.bench_fcl_vs_coal import (
    CrossCheck,
    hull_triangles,
    qp_distance,
    random_configuration,
    sat_depth,
)

from controller_pkg.robot_model import RobotModel

SEED = 7
CONFIGS = 2000
STRIDE = 8


@pytest.fixture(scope="module")
def check():
    return CrossCheck(RobotModel.jvrc1(), engines=("controller",))


@pytest.fixture(scope="module")
def run(check):
    return check.run(range(CONFIGS), SEED, stride=STRIDE)


def test_every_pair_agrees_with_the_coal_reference(check, run):
    """Within 1e-6 m of the reference, certified apart, and python-fcl's EPA agrees inside.

    Apart, the witness points' optimality gap (CrossCheck.certificate, no solver involved)
    bounds the error: GJK stops at a 1e-12 m duality gap, but within 0.1 mm of contact the
    bench saw gaps up to 6.2e-7 m. Penetrating, EPA stops at 1e-6 m and is compared with
    python-fcl's (libccd), since the reference is coal too.
    """
    stats, samples, penetrating = run
    s = stats["controller"]
    assert samples.min() == CONFIGS // STRIDE and len(samples) == 553
    assert penetrating.sum() > 1000  # adjacent links overlap: EPA is exercised too
    bad = {"/".join(check.names[k]): float(s.distance[k]) for k in np.flatnonzero(
        s.distance > 1e-6)}
    assert not bad
    assert s.gap.max() < 1e-6 and s.gap_count.sum() == 0
    assert np.median(s.gap) < 1e-12  # the usual case: GJK's own 1e-12 m
    assert not check.disagreements
    assert s.separation.max() < 1e-5  # p2 - p1: 2.6e-6 m at worst, penetrating (EPA at 1e-6)
    assert s.sign_flips.sum() == 0 and s.failures.sum() == 0


def test_witness_points_lie_on_the_hulls(check):
    """The controller's p1, p2 are on the surfaces of their hulls (apart and penetrating).

    Apart that is to rounding; EPA's points (penetrating) are off by up to 2.3e-8 m.
    """
    planes = {}
    for b in check.bodies:
        V, T = b.vertices, hull_triangles(b)
        n = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]])
        keep = np.linalg.norm(n, axis=1) > 1e-12
        n = n[keep] / np.linalg.norm(n[keep], axis=1)[:, None]
        o = np.einsum("ij,ij->i", n, V[T[keep, 0]])
        inward = (V.mean(axis=0) @ n.T - o) > 0.0  # orient every plane outwards
        planes[b.name] = (np.where(inward[:, None], -n, n), np.where(inward, -o, o))
    sel = np.arange(len(check.index))
    worst = 0.0
    for k in range(6):
        poses = check.place(random_configuration(check.robot, SEED, k))
        (_, p1, p2), _ = check.query("controller", poses, sel)
        for row, (i, j) in enumerate(check.index):
            for b, p in ((i, p1[row]), (j, p2[row])):
                H = poses[b]
                local = H[:3, :3].T @ (p - H[:3, 3])
                n, o = planes[check.bodies[b].name]
                worst = max(worst, abs(float((n @ local - o).max())))  # 0 on the surface
    assert worst < 1e-7


@pytest.mark.parametrize("config", range(3))
def test_reference_agrees_with_independent_solvers(check, config):
    """coal itself, against a QP on the hull vertices (apart) and separating axes (overlap)."""
    poses = check.place(random_configuration(check.robot, SEED, config))
    sel = np.arange(len(check.index))
    d_ref = check.reference(poses, sel)[0]
    rng = np.random.default_rng(config)
    apart = rng.choice(np.flatnonzero(d_ref > 1e-3), 4, replace=False)
    overlap = rng.choice(np.flatnonzero(d_ref < -1e-3), 2, replace=False)
    for k in apart:
        V1, V2 = check.world_vertices(poses, k)
        assert qp_distance(V1, V2) == pytest.approx(d_ref[k], abs=1e-7)
    for k in overlap:
        V1, V2 = check.world_vertices(poses, k)
        i, j = check.index[k]
        depth = sat_depth(V1, hull_triangles(check.bodies[i]), V2,
                          hull_triangles(check.bodies[j]))
        assert -depth == pytest.approx(d_ref[k], abs=1e-6)  # EPA at 1e-6 m
