"""Cross-check of python-fcl and of the controller's distances against coal, every JVRC-1 pair.

``python tests/bench/bench_fcl_vs_coal.py [--configs 100000] [--seed 0]``

At random joint configurations within the limits (seeded, one generator per configuration),
every pair of collision bodies on different joints (JVRC-1: 35 geometries, 553 pairs, convex
hulls) is queried by

* ``reference``: coal on the same hulls, placed by Pinocchio (``updateGeometryPlacements``),
  a fresh result per query, duality gap 1e-12 m, 1000 GJK iterations, EPA 1e-6 m (and the
  fallback of ``controller_pkg.collision.coal_distance`` when coal fails, counted);
* ``fcl``: python-fcl on the same hulls at the same placements (what the controller used
  before the engine choice of ``controller_pkg.collision.distance_query``);
* ``controller``: the pair's own engine at the pair's own placements
  (``CollisionPair._world_poses``, ``CollisionPair.query``), what the per-cycle kinematics use.

For each engine and pair it prints the worst signed-distance error, the number of samples off
by more than 1e-6 m, the worst error of the separation vector p2 - p1 (unique, unlike the
witness points themselves on parallel features), the worst witness-point difference, and the
worst optimality gap of the witness points apart (:meth:`CrossCheck.certificate`: a bound on
the error that needs no other solver, so that a failure common to the controller and the
reference, both coal, cannot hide). Penetrating, the controller is compared with python-fcl's
EPA too (libccd, another implementation). The worst disagreements are then adjudicated by
solvers that share no code with either engine: a QP on the hull vertices (apart) and the
separating-axis depth over face normals and edge-pair directions (penetrating). Timing is that
of a shared machine: medians.
"""

import argparse
import itertools
import multiprocessing
import sys
import time
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin

from controller_pkg.collision import CollisionBodies, CollisionPair
from controller_pkg.collision.coal_distance import distance_request
from controller_pkg.qp.proxsuite_build import proxsuite  # the build QP_REPRODUCIBLE asks for
from controller_pkg.robot_model import RobotModel

#: Distance error in [m] counted as a disagreement.
TOLERANCE = 1e-6

ENGINES = ("fcl", "controller")


def random_configuration(robot: RobotModel, seed: int, index: int) -> np.ndarray:
    """Configuration ``index`` of the sequence ``seed``: joints uniform within their limits."""
    rng = np.random.default_rng((seed, index))
    q = robot.q_reference.copy()
    q[7:] = rng.uniform(robot.limits.q_min, robot.limits.q_max)
    return q


@dataclass
class EngineStats:
    """Per-pair worst errors of one engine against the reference (arrays of shape (pairs,))."""

    n: int
    distance: np.ndarray = field(init=False)
    count: np.ndarray = field(init=False)
    worst_config: np.ndarray = field(init=False)
    separation: np.ndarray = field(init=False)
    witness: np.ndarray = field(init=False)
    sign_flips: np.ndarray = field(init=False)
    failures: np.ndarray = field(init=False)
    gap: np.ndarray = field(init=False)
    gap_count: np.ndarray = field(init=False)
    times: list = field(default_factory=list)

    def __post_init__(self):
        self.distance = np.zeros(self.n)
        self.count = np.zeros(self.n, dtype=int)
        self.worst_config = np.full(self.n, -1)
        self.separation = np.zeros(self.n)
        self.witness = np.zeros(self.n)
        self.sign_flips = np.zeros(self.n, dtype=int)
        self.failures = np.zeros(self.n, dtype=int)
        self.gap = np.zeros(self.n)
        self.gap_count = np.zeros(self.n, dtype=int)

    def certified(self, sel, gap):
        """Fold the certificate gaps (NaN: not apart) of one configuration in."""
        apart = ~np.isnan(gap)
        self.gap[sel[apart]] = np.maximum(self.gap[sel[apart]], gap[apart])
        self.gap_count[sel[apart]] += gap[apart] > TOLERANCE

    def update(self, sel, config, ref, out):
        """Fold one configuration's results (d, p1, p2 arrays over ``sel``) in."""
        d_ref, p1_ref, p2_ref = ref
        d, p1, p2 = out
        # an engine's failure: -DBL_MAX, NaN or infinite distance or points
        self.failures[sel] += ~(np.isfinite(p1).all(axis=1) & np.isfinite(p2).all(axis=1)
                                & (np.abs(d) < 1e300))
        err = np.abs(d - d_ref)
        worse = err > self.distance[sel]
        self.worst_config[sel[worse]] = config
        self.distance[sel] = np.maximum(self.distance[sel], err)
        self.count[sel] += err > TOLERANCE
        sep = np.linalg.norm((p2 - p1) - (p2_ref - p1_ref), axis=1)
        self.separation[sel] = np.maximum(self.separation[sel], sep)
        wit = np.maximum(np.abs(p1 - p1_ref).max(axis=1), np.abs(p2 - p2_ref).max(axis=1))
        self.witness[sel] = np.maximum(self.witness[sel], wit)
        self.sign_flips[sel] += (d * d_ref < 0.0) & (np.abs(d_ref) > TOLERANCE)

    def merge(self, other: "EngineStats"):
        """Fold the stats of other configurations in."""
        worse = other.distance > self.distance
        self.worst_config[worse] = other.worst_config[worse]
        self.distance = np.maximum(self.distance, other.distance)
        self.count += other.count
        self.separation = np.maximum(self.separation, other.separation)
        self.witness = np.maximum(self.witness, other.witness)
        self.sign_flips += other.sign_flips
        self.failures += other.failures
        self.gap = np.maximum(self.gap, other.gap)
        self.gap_count += other.gap_count
        self.times += other.times


class CrossCheck:
    """The bodies, pairs and engines of the cross-check on one robot.

    Args:
        robot: the robot model.
        engines: the engines compared with the reference, among ``ENGINES``.
    """

    def __init__(self, robot: RobotModel, engines=ENGINES):
        self.robot = robot
        self.engines = tuple(engines)
        bodies = CollisionBodies(robot, "convex")
        cm = robot.collision_model
        self.bodies = [bodies.body(g.name) for g in cm.geometryObjects]
        self.index = [(i, j) for i, j in itertools.combinations(range(len(self.bodies)), 2)
                      if self.bodies[i].joint_id != self.bodies[j].joint_id]
        self.names = [(self.bodies[i].name, self.bodies[j].name) for i, j in self.index]
        self.controller = [CollisionPair(self.bodies[i], self.bodies[j]) for i, j in self.index]
        self.fcl = [CollisionPair(self.bodies[i], self.bodies[j], engine="fcl").query
                    for i, j in self.index]
        # the reference's own placements: a GeometryModel of the same hulls
        self.geometry_model = pin.GeometryModel()
        for b in self.bodies:
            self.geometry_model.addGeometryObject(
                pin.GeometryObject(b.name, b.joint_id, b.placement, b.coal_geometry))
        self.geometry_data = pin.GeometryData(self.geometry_model)
        self.request = distance_request(gjk_max_iterations=1000)
        self.fallback = distance_request(1e-9, 1e-5)
        self.pairs = np.array(self.index)
        # penetrating samples where the controller and python-fcl's EPA (an independent
        # implementation) differ by more than TOLERANCE: (configuration, pair, controller, fcl)
        self.disagreements: list[tuple[int, int, float, float]] = []
        # queries answered by the fallback: [reference, controller] x [apart, penetrating]
        self.fallbacks = np.zeros((2, 2), dtype=int)
        self.run_fallbacks = self.fallbacks.copy()
        self.geometries = [b.coal_geometry for b in self.bodies]
        self.data = robot.model.createData()

    def place(self, q: np.ndarray):
        """Forward kinematics and geometry placements at ``q``; world 4x4 poses of the bodies."""
        model = self.robot.model
        pin.forwardKinematics(model, self.data, q)
        pin.updateGeometryPlacements(model, self.data, self.geometry_model, self.geometry_data)
        return [M.homogeneous for M in self.geometry_data.oMg]

    def reference(self, poses, sel):
        """Reference (d, p1, p2) over the pairs ``sel`` at ``poses``."""
        tfs = [coal.Transform3s(H[:3, :3], H[:3, 3]) for H in poses]
        geoms, index, request = self.geometries, self.index, self.request
        out = []
        for k in sel:
            i, j = index[k]
            res = coal.DistanceResult()
            d = coal.distance(geoms[i], tfs[i], geoms[j], tfs[j], request, res)
            if not -1e300 < d < 1e300 or d == 0.0:  # coal failed (see coal_distance.py)
                res = coal.DistanceResult()
                d = coal.distance(geoms[i], tfs[i], geoms[j], tfs[j], self.fallback, res)
                self.fallbacks[0, int(d < 0.0)] += 1
            out.append((d, res.getNearestPoint1(), res.getNearestPoint2()))
        return _arrays(out)

    def query(self, engine: str, poses, sel):
        """(d, p1, p2) of ``engine`` over the pairs ``sel``, and the time per query in [s]."""
        out = []
        t0 = time.perf_counter()
        if engine == "controller":
            data = self.data
            for k in sel:
                pair = self.controller[k]
                H1, H2 = pair._world_poses(data)
                query = pair.query
                query.set_poses(H1, H2)
                before = getattr(query, "fallbacks", 0)
                out.append(query.query())
                if getattr(query, "fallbacks", 0) != before:
                    self.fallbacks[1, int(out[-1][0] < 0.0)] += 1
        else:
            for k in sel:
                i, j = self.index[k]
                query = self.fcl[k]
                query.set_poses(poses[i], poses[j])
                out.append(query.query())
        return _arrays(out), (time.perf_counter() - t0) / len(sel)

    def run(self, configs: range, seed: int, stride: int = 1):
        """Compare the engines with the reference at the configurations ``configs``.

        Configuration k queries the pairs p with (p - k) % stride == 0, so that each pair gets
        len(configs) / stride samples.

        Returns:
            (stats by engine, number of samples by pair, number of penetrating samples by pair).
        """
        n = len(self.index)
        stats = {e: EngineStats(n) for e in self.engines}
        samples, penetrating = np.zeros(n, dtype=int), np.zeros(n, dtype=int)
        fallbacks = self.fallbacks.copy()
        self.disagreements = []
        for k in configs:
            sel = np.arange(k % stride, n, stride)
            poses = self.place(random_configuration(self.robot, seed, k))
            world = [b.vertices @ H[:3, :3].T + H[:3, 3] for b, H in zip(self.bodies, poses,
                                                                           strict=True)]
            ref = self.reference(poses, sel)
            samples[sel] += 1
            pen = ref[0] < 0.0
            penetrating[sel] += pen
            outs = {}
            for e in self.engines:
                outs[e], dt = self.query(e, poses, sel)
                stats[e].update(sel, k, ref, outs[e])
                stats[e].certified(sel, self.certificate(world, sel, outs[e]))
                stats[e].times.append(dt)
            if "controller" in outs and pen.any():
                d_fcl = (outs["fcl"][0][pen] if "fcl" in outs
                         else self.query("fcl", poses, sel[pen])[0][0])
                d_ctl = outs["controller"][0][pen]
                for m in np.flatnonzero(np.abs(d_ctl - d_fcl) > TOLERANCE):
                    self.disagreements.append((k, int(sel[pen][m]), d_ctl[m], d_fcl[m]))
        self.run_fallbacks = self.fallbacks - fallbacks
        return stats, samples, penetrating

    def certificate(self, world, sel, out) -> np.ndarray:
        r"""Optimality gap of the witness points of the samples apart (NaN for the others).

        With n = (p2 - p1)/|p2 - p1|, the plane of normal n separates the hulls by at least
        :math:`L = \min_{y \in B_2} n^T y - \max_{x \in B_1} n^T x` (hull vertices in the
        world), so :math:`L \le d \le \|p_2 - p_1\|` when p_i lies in hull i: the gap
        :math:`\|p_2 - p_1\| - L` bounds the answer's error without another solver.
        """
        d, p1, p2 = out
        diff = p2 - p1
        norm = np.linalg.norm(diff, axis=1)
        apart = (d > 0.0) & (norm > 1e-12)
        n = np.zeros_like(diff)
        n[apart] = diff[apart] / norm[apart, None]
        first, second = self.pairs[sel, 0], self.pairs[sel, 1]
        high, low = np.zeros(len(sel)), np.zeros(len(sel))
        for b in np.unique(self.pairs[sel]):
            rows = first == b
            if rows.any():
                high[rows] = (world[b] @ n[rows].T).max(axis=0)
            rows = second == b
            if rows.any():
                low[rows] = (world[b] @ n[rows].T).min(axis=0)
        return np.where(apart, norm - (low - high), np.nan)

    def world_vertices(self, poses, pair: int):
        """Hull vertices of both bodies of ``pair`` in the world frame."""
        out = []
        for b in self.index[pair]:
            H = poses[b]
            out.append(self.bodies[b].vertices @ H[:3, :3].T + H[:3, 3])
        return out


def _arrays(results):
    """(d (n,), p1 (n, 3), p2 (n, 3)) from a list of (d, p1, p2)."""
    d, p1, p2 = zip(*results, strict=True)
    return np.array(d), np.array(p1), np.array(p2)


def qp_distance(V1: np.ndarray, V2: np.ndarray) -> float:
    r"""Distance of the hulls of two point sets: min |V1^T l - V2^T m| over two simplices.

    .. math:: \min_{l, m} \tfrac12 \|V_1^T l - V_2^T m\|^2, \quad \textstyle\sum l = \sum m = 1,
        \quad 0 \le l, m \le 1

    (ProxSuite dense; about 1e-8 m accurate, enough to tell which engine is right).
    """
    k1, k2 = len(V1), len(V2)
    M = np.hstack([V1.T, -V2.T])
    A = np.zeros((2, k1 + k2))
    A[0, :k1] = A[1, k1:] = 1.0
    qp = proxsuite.proxqp.dense.QP(k1 + k2, 2, k1 + k2)
    qp.settings.eps_abs = 1e-12
    qp.settings.eps_rel = 0.0
    qp.settings.max_iter = 100000
    qp.init(M.T @ M, np.zeros(k1 + k2), A, np.ones(2), np.eye(k1 + k2), np.zeros(k1 + k2),
            np.ones(k1 + k2))
    qp.solve()
    return float(np.linalg.norm(M @ qp.results.x))


def _edges(triangles: np.ndarray) -> np.ndarray:
    e = np.vstack([triangles[:, [0, 1]], triangles[:, [1, 2]], triangles[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def sat_depth(V1: np.ndarray, T1: np.ndarray, V2: np.ndarray, T2: np.ndarray) -> float:
    """Penetration depth of two convex polytopes (vertices V, triangles T) by separating axes.

    The smallest translation that separates them is along a face normal of their Minkowski
    difference: a face normal of either body or the cross product of an edge of each.
    """
    dirs = [np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]]) for V, T in
            ((V1, T1), (V2, T2))]
    E1, E2 = _edges(T1), _edges(T2)
    e1, e2 = V1[E1[:, 1]] - V1[E1[:, 0]], V2[E2[:, 1]] - V2[E2[:, 0]]
    dirs.append(np.cross(e1[:, None, :], e2[None, :, :]).reshape(-1, 3))
    D = np.vstack(dirs)
    norm = np.linalg.norm(D, axis=1)
    D = D[norm > 1e-12] / norm[norm > 1e-12, None]
    D = np.vstack([D, -D])
    return float(((V1 @ D.T).max(axis=0) - (V2 @ D.T).min(axis=0)).min())


def hull_triangles(body) -> np.ndarray:
    """Triangles (f, 3) of a body's coal hull."""
    h = body.coal_geometry
    return np.array([[h.polygons(i)[k] for k in range(3)] for i in range(h.num_polygons)])


def adjudicate(check: CrossCheck, seed: int, config: int, pair: int) -> dict:
    """Reference, fcl, controller and the independent solver at one sample."""
    q = random_configuration(check.robot, seed, config)
    poses = check.place(q)
    sel = np.array([pair])
    out = {"reference": check.reference(poses, sel)[0][0]}
    for e in ENGINES:
        out[e] = check.query(e, poses, sel)[0][0][0]
    V1, V2 = check.world_vertices(poses, pair)
    if out["reference"] >= 0.0:
        out["independent"], out["method"] = qp_distance(V1, V2), "QP"
    else:
        i, j = check.index[pair]
        out["independent"] = -sat_depth(V1, hull_triangles(check.bodies[i]), V2,
                                        hull_triangles(check.bodies[j]))
        out["method"] = "SAT"
    return out


def query_times(robot: RobotModel, number: int = 2000, repeat: int = 15) -> dict:
    """Median time in [us] of one query (placements set) on the controller's pairs."""
    import timeit

    bodies = CollisionBodies(robot)
    q = robot.q_reference.copy()
    q[7:] = np.clip(q[7:] + 0.1 * np.random.default_rng(4).standard_normal(robot.n_joints),
                    robot.limits.q_min + 0.05, robot.limits.q_max - 0.05)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q)
    out = {}
    for names in (("WAIST_R_S", "R_ELBOW_P_S"), ("WAIST_R_S", "L_ELBOW_P_S")):
        for engine in ("fcl", "coal"):
            pair = CollisionPair(bodies.body(names[0]), bodies.body(names[1]), engine=engine)
            H1, H2 = pair._world_poses(data)

            def one(pair=pair, H1=H1, H2=H2):
                pair.query.set_poses(H1, H2)
                pair.query.query()

            ts = timeit.repeat(one, number=number, repeat=repeat)
            out[f"{names[0]}/{names[1]} {engine}"] = 1e6 * float(np.median(ts)) / number
    return out


#: Configurations per work item of the worker processes.
CHUNK = 500

_CHECK: CrossCheck | None = None


def _work(item):
    """A worker's share: the cross-check at a range of configurations."""
    global _CHECK  # noqa: PLW0603 - one CrossCheck per worker process
    if _CHECK is None:
        _CHECK = CrossCheck(RobotModel.jvrc1())
    configs, seed = item
    return *_CHECK.run(configs, seed), _CHECK.run_fallbacks, _CHECK.disagreements


def main() -> None:
    """Run and print the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=100000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--adjudicate", type=int, default=15,
                        help="worst pairs of each engine checked by the independent solver")
    parser.add_argument("--top", type=int, default=0, help="pairs printed (0: all)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    args = parser.parse_args()
    robot = RobotModel.jvrc1()
    check = CrossCheck(robot)
    t0 = time.perf_counter()
    chunks = [range(a, min(a + CHUNK, args.configs)) for a in range(0, args.configs, CHUNK)]
    stats, samples, penetrating, fallbacks, disagreements = None, 0, 0, 0, []
    with multiprocessing.get_context("fork").Pool(args.jobs) as pool:
        for done, (st, sa, pe, fb, dis) in enumerate(
                pool.imap_unordered(_work, [(c, args.seed) for c in chunks]), start=1):
            fallbacks = fallbacks + fb
            disagreements += dis
            if stats is None:
                stats = st
            else:
                for e in ENGINES:
                    stats[e].merge(st[e])
            samples, penetrating = samples + sa, penetrating + pe
            if done % 10 == 0 or done == len(chunks):
                print(f"  {min(done * CHUNK, args.configs)} configurations, "
                      f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    wall = time.perf_counter() - t0
    n = len(check.index)
    print(f"JVRC-1: {len(check.bodies)} bodies, {n} pairs, {args.configs} configurations "
          f"(seed {args.seed}), {samples.sum()} samples, {penetrating.sum()} penetrating; "
          f"wall {wall:.0f} s; queries answered by the fallback tolerances (apart, "
          f"penetrating): reference {fallbacks[0].tolist()}, controller {fallbacks[1].tolist()}")
    f, c = stats["fcl"], stats["controller"]
    print("per query, median over configurations of the mean over the pairs: "
          + ", ".join(f"{e} {1e6 * np.median(stats[e].times):.2f} us" for e in ENGINES))
    order = np.argsort(-f.distance)
    shown = order if args.top <= 0 else order[:args.top]
    print("columns: max|dd| worst |d - d_reference| in [m], n>1e-6 samples off by more, "
          "max|dsep| worst |(p2 - p1) - reference's|, max|dp| worst witness-point difference "
          "(not unique on parallel features), gap worst certificate gap (apart), n gap>1e-6")
    print(f"{'pair':<36}{'pen':>7} | {'fcl: max|dd|':>12}{'n>1e-6':>7}{'max|dsep|':>10}"
          f"{'max|dp|':>9}{'gap':>9}{'n':>6} | {'ctrl: max|dd|':>13}{'n>1e-6':>7}"
          f"{'max|dsep|':>10}{'max|dp|':>9}{'gap':>9}{'n':>4}")
    for k in shown:
        a, b = check.names[k]
        print(f"{a + '/' + b:<36}{penetrating[k]:>7} | {f.distance[k]:>12.2e}{f.count[k]:>7}"
              f"{f.separation[k]:>10.2e}{f.witness[k]:>9.1e}{f.gap[k]:>9.1e}{f.gap_count[k]:>6}"
              f" | {c.distance[k]:>13.2e}{c.count[k]:>7}{c.separation[k]:>10.2e}"
              f"{c.witness[k]:>9.1e}{c.gap[k]:>9.1e}{c.gap_count[k]:>4}")
    for e in ENGINES:
        s = stats[e]
        k = int(np.argmax(s.distance))
        print(f"{e}: {int(s.count.sum())} samples off by > {TOLERANCE:g} m in "
              f"{int(np.sum(s.count > 0))} pairs; worst {s.distance[k]:.3e} m "
              f"({'/'.join(check.names[k])}, configuration {s.worst_config[k]}); worst "
              f"separation-vector error {s.separation.max():.2e} m; sign flips "
              f"{int(s.sign_flips.sum())}; failed answers (-DBL_MAX, NaN) "
              f"{int(s.failures.sum())}; apart: worst certificate gap {s.gap.max():.2e} m, "
              f"{int(s.gap_count.sum())} samples over {TOLERANCE:g} m")
    print(f"penetrating samples where the controller and python-fcl's EPA differ by more than "
          f"{TOLERANCE:g} m: {len(disagreements)}")
    # the worst disagreements of each engine, by the independent solver
    worst = [(stats[e].distance[k], e, int(stats[e].worst_config[k]), k) for e in ENGINES
             for k in np.argsort(-stats[e].distance)[:args.adjudicate]]
    worst += [(abs(dc - df), "ctrl/fcl", config, k)
              for config, k, dc, df in disagreements[:args.adjudicate]]
    if worst:
        print("adjudication (d in [m]):")
    for err, e, config, k in worst:
        a = adjudicate(check, args.seed, config, k)
        print(f"  {e:<10} {'/'.join(check.names[k]):<36} |dd| {err:.2e}: reference "
              f"{a['reference']:.10f}, fcl {a['fcl']:.10f}, controller {a['controller']:.10f}, "
              f"{a['method']} {a['independent']:.10f}")
    print("query on the controller's pairs (placements set), median us: " + ", ".join(
        f"{k} {v:.2f}" for k, v in query_times(robot).items()))


if __name__ == "__main__":
    main()
