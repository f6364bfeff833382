"""Our controller step against PlaCo's DynamicsSolver on one matched problem, interleaved.

    python tests/bench/bench_peers.py [--install] [--rounds 5] [--placo corners,planar]
    make bench-peers                  # the same with --install

The problem (``peer_problem.py``): reduced JVRC-1 (nq 39, nv 38), two foot contacts (mu 0.7),
posture + right-hand position + horizontal CoM tasks, torque bounds and joint-position bounds.
Its 2000 states come once from our kinematic closed loop (4 segments, each reaching the hand to
another target) and are saved to an ``.npz``; PlaCo (``placo_worker.py``, in its own venv
``.venv-peers/``, pinned in requirements/peers.txt) solves the same states. PlaCo is installed
only with ``--install``; without its venv this benchmark says so and exits 0.

Our side is the real ``Controller.step`` (estimate from encoders + IMU, Pinocchio, assembly,
ProxQP, integration), replayed from a reset on the recorded sensor inputs so that every block
sees the same states; PlaCo's side is ``state.q, state.qd =``, ``update_kinematics()`` and
``solve()`` (its solve computes M, nle and the Jacobians it needs). Blocks (one pass over the
2000 states) alternate between our process and PlaCo's, in alternating order, so the two never
run at once; medians are over all blocks but the first (warm-up) of each side, skipping the
first steps of each segment (solver initialisation, estimator start-up).

PlaCo's contact models: ``corners`` (4 unilateral point contacts per sole, as our FootContact:
the matched problem, the headline ratio) and ``planar`` (its own 6D-wrench foot, CoP in the
rectangle, no yaw-moment limit: a different problem where the feet's torsion friction binds).
"""

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
VENV = os.path.join(ROOT, ".venv-peers")
PEER_PYTHON = os.path.join(VENV, "bin", "python")
REQUIREMENTS = os.path.join(ROOT, "requirements", "peers.txt")
WORKER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "placo_worker.py")
#: steps at the start of each segment left out of the timing (solver init, estimator start)
SKIP = 10


def install() -> None:
    """Create ``.venv-peers`` and install requirements/peers.txt (nothing when up to date)."""
    with open(REQUIREMENTS, "rb") as f:
        want = hashlib.sha256(f.read()).hexdigest()
    stamp = os.path.join(VENV, ".requirements.sha256")
    if os.path.isfile(stamp) and open(stamp, encoding="utf-8").read().strip() == want:
        print(f"[peers] {VENV}: up to date")
        return
    python = shutil.which("python3.11") or sys.executable
    if not os.path.isfile(PEER_PYTHON):
        print(f"[peers] creating {VENV} with {python}")
        subprocess.run([python, "-m", "venv", VENV], check=True)
    print("[peers] installing requirements/peers.txt (PlaCo and its cmeel wheels, about 600 MB)")
    pip = [PEER_PYTHON, "-m", "pip", "--disable-pip-version-check", "-q"]
    subprocess.run([*pip, "install", "--no-deps", "-r", REQUIREMENTS], check=True)
    subprocess.run([*pip, "check"], check=True)
    with open(stamp, "w", encoding="utf-8") as f:
        f.write(want + "\n")


def peers_available() -> bool:
    """Whether the peers' venv exists and imports placo."""
    if not os.path.isfile(PEER_PYTHON):
        return False
    return subprocess.run([PEER_PYTHON, "-c", "import placo"], capture_output=True,
                          check=False).returncode == 0


class PlacoWorker:
    """A ``placo_worker.py`` process (idle, blocked on stdin, between blocks)."""

    def __init__(self, states: str, contact_model: str):
        self.name = f"placo-{contact_model}"
        self.proc = subprocess.Popen(
            [PEER_PYTHON, WORKER, states, contact_model], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True, cwd=ROOT)
        line = self.proc.stdout.readline()
        if not line.startswith("ready"):
            raise RuntimeError(f"{self.name} did not start: {line!r}")

    def block(self, out: str, keep: bool = False) -> dict:
        """Run one pass over the states; its results (see placo_worker.run_block)."""
        self.proc.stdin.write(f"run {out}{' keep' if keep else ''}\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if line.strip() != "done":
            raise RuntimeError(f"{self.name} failed: {line!r}")
        return dict(np.load(out))

    def close(self) -> None:
        """Ask the worker to quit and wait for it."""
        if self.proc.poll() is None:
            self.proc.stdin.write("quit\n")
            self.proc.stdin.flush()
            self.proc.wait(timeout=30)


class OurSide:
    """Our controllers, one per segment (its hand target), replaying the recorded inputs."""

    def __init__(self, data: dict):
        from peer_problem import our_config

        from controller_pkg.config import build_controller
        from controller_pkg.robot_model import RobotModel

        robot = RobotModel.jvrc1()
        self.data = data
        self.controllers = [build_controller(our_config(robot, target, data["com_target"]),
                                             robot)
                            for target in data["hand_targets"]]

    def block(self, keep: bool = False) -> dict:
        """One pass: per-state step time [s], its phases, and vdot when ``keep``."""
        d = self.data
        n = d["t"].shape[0]
        total = np.empty(n)
        phases = np.empty((n, 4))
        iterations = np.empty(n, dtype=int)
        vdot = np.empty((n, d["q"].shape[1] - 1)) if keep else None
        enforced = np.zeros(n, dtype=int)
        perf = time.perf_counter
        current = -1
        ctl = None
        for k in range(n):
            if d["segment"][k] != current:
                current = int(d["segment"][k])
                ctl = self.controllers[current]
                ctl.reset()
            t0 = perf()
            res = ctl.step(float(d["t"][k]), d["encoders"][k], (d["quat"][k], d["gyro"][k]))
            total[k] = perf() - t0
            ts = res.times
            phases[k] = ts.estimate, ts.kinematics, ts.assembly, ts.solve
            iterations[k] = res.qp_iterations
            if keep:
                vdot[k] = res.vdot
                enforced[k] = sum(int(np.sum(c.active)) for c in res.constraints)
        out = {"total": total, "phases": phases, "iterations": iterations}
        if keep:
            out["vdot"], out["enforced"] = vdot, enforced
        return out


def timed_mask(segment: np.ndarray) -> np.ndarray:
    """States whose times count: all but the first SKIP of each segment."""
    mask = np.ones(segment.size, dtype=bool)
    for s in np.unique(segment):
        mask[np.flatnonzero(segment == s)[:SKIP]] = False
    return mask


def compare(ours: np.ndarray, theirs: np.ndarray) -> str:
    """Relative error of accelerations where they are not tiny, and the absolute error."""
    norm = np.linalg.norm(ours, axis=1)
    rel = np.linalg.norm(theirs - ours, axis=1) / np.maximum(norm, 1e-12)
    big = norm >= 1.0
    absolute = np.max(np.abs(theirs - ours), axis=1)
    return (f"|dvdot|/|vdot| over the {big.sum()} states with |vdot| >= 1 rad/s^2: median "
            f"{np.median(rel[big]):.1e}, p99 {np.percentile(rel[big], 99):.1e}, max "
            f"{rel[big].max():.1e}; max |dvdot| over all states {absolute.max():.1e} "
            f"(median {np.median(absolute):.1e}) rad/s^2; states > 1 %: "
            f"{int(np.sum(rel[big] > 0.01))}")


def uptime() -> str:
    """``uptime``'s line (load averages)."""
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True,
                              check=False).stdout.strip()
    except OSError:
        return "load average: {:.2f}, {:.2f}, {:.2f}".format(*os.getloadavg())


def main() -> None:
    """Generate the states, run the blocks interleaved, print the figures."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--install", action="store_true",
                        help="create .venv-peers/ with requirements/peers.txt first")
    parser.add_argument("--rounds", type=int, default=5, help="timed blocks per side")
    parser.add_argument("--steps-per-segment", type=int, default=500)
    parser.add_argument("--placo", default="corners,planar",
                        help="PlaCo contact models to run: corners (matched), planar")
    parser.add_argument("--workdir", help="keep the states and block results here")
    args = parser.parse_args()
    if args.install:
        install()
    if not peers_available():
        print(f"bench_peers: PlaCo is not installed ({VENV} missing or broken); run "
              "`make bench-peers` or this script with --install")
        return
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import peer_problem

    from controller_pkg.robot_model import RobotModel

    scratch = None if args.workdir else tempfile.TemporaryDirectory(prefix="bench_peers_")
    workdir = args.workdir or scratch.name
    os.makedirs(workdir, exist_ok=True)
    print(f"load at start: {uptime()}")
    t0 = time.perf_counter()
    data = peer_problem.generate(args.steps_per_segment)
    states = os.path.join(workdir, "states.npz")
    np.savez(states, **data)
    robot = RobotModel.jvrc1()
    n = data["t"].size
    checks = [peer_problem.check_urdf_model(robot, str(data["urdf"]), data["q"][k])
              for k in range(0, n, max(n // 4, 1))]
    print(f"{n} states from our closed loop in {time.perf_counter() - t0:.1f} s ({states}); "
          f"PlaCo's URDF vs our reduced model: same joint order "
          f"{all(c['same_joint_order'] for c in checks)}, max |M - M_placo| "
          f"{max(c['mass_matrix_max_abs_diff'] for c in checks):.1e} at {len(checks)} states")
    models = [m for m in args.placo.split(",") if m]
    workers = [PlacoWorker(states, m) for m in models]
    ours = OurSide(data)
    mask = timed_mask(data["segment"])
    sides = ["ours"] + [w.name for w in workers]
    blocks = {s: [] for s in sides}
    loads = []
    try:
        # warm-up blocks, which also give the solutions
        first = {"ours": ours.block(keep=True)}
        for w in workers:
            first[w.name] = w.block(os.path.join(workdir, f"{w.name}_0.npz"), keep=True)
        for r in range(args.rounds):
            order = [ours] + workers
            if r % 2:
                order.reverse()
            for side in order:
                if side is ours:
                    blocks["ours"].append(ours.block())
                else:
                    blocks[side.name].append(
                        side.block(os.path.join(workdir, f"{side.name}_{r + 1}.npz")))
            loads.append(os.getloadavg()[0])
    finally:
        for w in workers:
            w.close()
    replay = np.max(np.abs(first["ours"]["vdot"] - data["vdot"]))
    print(f"replay of our step from reset: max |vdot - recorded| {replay:.1e}; our "
          f"joint-limit rows enforced (h <= h_d) in {np.sum(first['ours']['enforced'] > 0)} "
          f"states; "
          f"{args.rounds} timed blocks per side, interleaved; {mask.sum()} timed states per "
          f"block; 1-min load after each round: {', '.join(f'{x:.2f}' for x in loads)}")
    med = {}
    print(f"{'side':<16}{'median ms':>10}{'p99 ms':>9}  block medians ms")
    for s in sides:
        t = np.concatenate([b["total"][mask] for b in blocks[s]]) * 1e3
        per_block = [np.median(b["total"][mask]) * 1e3 for b in blocks[s]]
        med[s] = np.median(t)
        print(f"{s:<16}{med[s]:>10.3f}{np.percentile(t, 99):>9.3f}  "
              + " ".join(f"{x:.3f}" for x in per_block))
    ph = np.concatenate([b["phases"][mask] for b in blocks["ours"]]) * 1e3
    it = np.concatenate([b["iterations"][mask] for b in blocks["ours"]])
    print("ours by phase, median ms: " + ", ".join(
        f"{p} {np.median(ph[:, i]):.3f}"
        for i, p in enumerate(("estimate", "kinematics", "assembly", "solve")))
        + f"; ProxQP iterations median {np.median(it):.0f}, max {it.max()}")
    for w in workers:
        kin = np.concatenate([b["kinematics"][mask] for b in blocks[w.name]]) * 1e3
        fails = int(np.sum(~first[w.name]["success"]))
        binding = int(np.sum((first[w.name]["limit_margins"] < 1e-6).any(axis=1)))
        ratios = [np.median(a["total"][mask]) / np.median(b["total"][mask])
                  for a, b in zip(blocks["ours"], blocks[w.name], strict=True)]
        print(f"ours / {w.name}: {med['ours'] / med[w.name]:.2f} (per round "
              f"{min(ratios):.2f}-{max(ratios):.2f}); its update_kinematics median "
              f"{np.median(kin):.3f} ms; {fails} failed solves; joint-limit rows binding in "
              f"{binding} states")
        diff = compare(first["ours"]["vdot"], first[w.name]["qdd"])
        print(f"  solutions, {w.name} vs ours: {diff}")
    print(f"load at end: {uptime()}")
    if scratch is not None:
        scratch.cleanup()


if __name__ == "__main__":
    main()
