"""``run_scenario``: play a scenario headless in lockstep, record it, analyse it.

    run_scenario scenarios/iva_collision.yaml --formulation viability --out runs/iva_viability

Starts sim_bridge, qp_controller and mcap_recorder as processes (``--in-process``: one
executor in this process, as the tests do), plays the timeline against the simulator's
/clock, shows progress, then stops the recorder cleanly and runs the analysis. The output
folder holds ``scenario.yaml`` (resolved), ``params/`` (the nodes' params files), ``bag/``
(MCAP, rosbag2 layout), ``logs/``, ``timeline.json`` (the events sent and what the controller
rejected), ``metrics.json`` and the plots. A non-empty output folder is refused unless
``--force`` (which replaces its contents). Exit codes: 0 done; 1 the run failed; 2 bad
arguments, scenario or output folder; 3 the controller rejected inputs (a timeline event, ...).
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import rclpy
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from constraint_msgs.msg import BoundCommand, ControllerStatus
from controller_pkg.errors import ConfigurationError
from controller_pkg.qp.proxsuite_build import REPRODUCIBLE_ENV
from controller_pkg.ros.executors import make_executor
from controller_pkg.ros.process_priority import (
    DEFAULT_PRIORITY,
    can_promote,
    loop_cpus,
    make_background,
    pin,
    promote,
)
from controller_pkg.ros.stop_signals import StopSignals
from controller_pkg.scenario import Scenario, load_scenario, node_parameters

#: Sim time of control state 0: the simulator settles this long first (its settle_time).
STATE0_TIME = 1.0
#: Exit codes of run_scenario (see the module docstring).
EXIT_FAILED, EXIT_USAGE, EXIT_REJECTED = 1, 2, 3
#: How long the runner waits for the controller's /diagnostics after a run with rejections [s]
#: (they come at 1 Hz and name every rejection by kind).
DIAGNOSTICS_WAIT = 2.5

#: Topics the recorder must be subscribed to before control starts (nothing is lost).
SIM_TOPICS = ("/joint_states", "/imu", "/sim/ground_truth/base", "/sim/ground_truth/joints")
#: Topics whose publishers (simulator and controller) the recorder's readers must have matched
#: before state 0 is published, whatever the runner's own view of the graph is yet.
LOOP_TOPICS = (*SIM_TOPICS, "/clock", "/joint_commands", "/controller/status")

#: What a run records from state 0 on (the recorder matched their publishers before state 0).
RECORDED_TOPICS = {
    "/clock": "rosgraph_msgs/msg/Clock",
    "/joint_states": "sensor_msgs/msg/JointState",
    "/imu": "sensor_msgs/msg/Imu",
    "/sim/ground_truth/base": "nav_msgs/msg/Odometry",
    "/sim/ground_truth/joints": "sensor_msgs/msg/JointState",
    "/joint_commands": "sensor_msgs/msg/JointState",
    "/controller/constraints": "constraint_msgs/msg/ConstraintStateArray",
    "/controller/status": "constraint_msgs/msg/ControllerStatus",
    "/controller/estimated_base": "nav_msgs/msg/Odometry",
    "/controller/bounds": "constraint_msgs/msg/BoundCommand",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/controller/markers": "visualization_msgs/msg/MarkerArray",
}
# /robot_description (latched) is recorded by discovery: its late subscription is
# transient-local like the publisher's offer, so the one message is kept.


def recorded_topics(scenario: Scenario) -> dict[str, str]:
    """RECORDED_TOPICS plus the target topic of each task the timeline drives."""
    topics = dict(RECORDED_TOPICS)
    for e in scenario.timeline:
        if e.task:
            topics[f"/controller/targets/{e.task}"] = (
                "sensor_msgs/msg/JointState" if e.kind == "posture"
                else "geometry_msgs/msg/PointStamped")
    return topics


class TimelinePlayer(Node):
    """Publishes the scenario's events stamped with their sim times, and tracks progress.

    Every event is sent once the controller is subscribed (:attr:`armed`), ahead of its time
    and stamped with it: the controller applies it at the control cycle of that stamp
    (:mod:`controller_pkg.schedule`), so a lockstep run is the same however late messages
    travel. The reliable, keep-all publishers hold the whole timeline until delivered.
    """

    def __init__(self, scenario: Scenario, **kwargs):
        super().__init__("scenario_player", **kwargs)
        self.scenario = scenario
        self.pending = list(scenario.timeline)
        self.t_end = STATE0_TIME + scenario.duration
        self.sim_time = 0.0
        self.status: ControllerStatus | None = None
        #: the controller's latest /diagnostics values (key -> text) and message
        self.diagnostics: dict[str, str] = {}
        #: the simulator's latest /diagnostics values, and how many reports came
        self.sim_diagnostics: dict[str, str] = {}
        self.sim_reports = 0
        self.create_subscription(Clock, "/clock", self.on_clock, 100)
        self.create_subscription(ControllerStatus, "/controller/status", self.on_status, 10)
        self.create_subscription(DiagnosticArray, "/diagnostics", self.on_diagnostics, 10)
        keep_all = QoSProfile(depth=1, history=HistoryPolicy.KEEP_ALL,
                              reliability=ReliabilityPolicy.RELIABLE)
        self.bounds = self.create_publisher(BoundCommand, "/controller/bounds", keep_all)
        self.pause_client = self.create_client(SetBool, "/sim/pause")
        self.targets = {}
        for e in scenario.timeline:
            if e.task and e.task not in self.targets:
                kind = JointState if e.kind == "posture" else PointStamped
                self.targets[e.task] = self.create_publisher(
                    kind, f"/controller/targets/{e.task}", keep_all)
        self.fired: list[tuple[float, str]] = []
        self.sent: list = []
        #: events fire only once armed (the controller is subscribed): none can be lost
        self.armed = False

    @property
    def done(self) -> bool:
        """True once the simulator reached the end of the scenario (after arming)."""
        return self.armed and self.sim_time >= self.t_end

    def ready(self) -> bool:
        """True when the controller subscribes to every event topic (not just the recorder)."""
        pubs = [self.bounds, *self.targets.values()] if self.scenario.timeline else []
        for p in pubs:
            infos = self.get_subscriptions_info_by_topic(p.topic_name)
            # Seen in the graph, and matched by this publisher (else a message could be lost).
            if not any(i.node_name == "qp_controller" for i in infos) \
                    or p.get_subscription_count() < len(infos):
                return False
        return True

    def on_status(self, msg: ControllerStatus):
        """Keep the controller's latest status for the progress line."""
        self.status = msg

    def on_diagnostics(self, msg: DiagnosticArray):
        """Keep the controller's and the simulator's latest counters by kind."""
        for st in msg.status:
            values = {"message": st.message, **{kv.key: kv.value for kv in st.values}}
            if st.hardware_id == "qp_controller":
                self.diagnostics = values
            elif st.hardware_id == "mujoco":
                self.sim_diagnostics = values
                self.sim_reports += 1

    def rejections(self) -> int:
        """Inputs the controller rejected so far (its status counter; 0 before any status)."""
        return int(self.status.rejected_inputs) if self.status is not None else 0

    def report(self) -> dict:
        """What was sent and what the controller rejected, for ``timeline.json``.

        A lockstep run is reproducible (bit-identical ground truth run to run) unless one of
        its two wall-clock timeouts fired: the simulator advanced without the answering
        command (``lockstep.timeout``: its missed deadlines) or the controller ran a state
        with an earlier IMU sample (``imu_timeout``: ``imu_stale``). Both mean the machine
        stalled the loop; ``reproducible`` says whether that happened.
        """
        events = {k: int(v) for k, v in self.diagnostics.items() if k.startswith("events.")}
        out = {"events_sent": len(self.fired), "rejected_inputs": self.rejections(),
               "controller_events": events,
               "last_error": self.diagnostics.get("message", "") if self.rejections() else ""}
        if self.scenario.sim.get("mode", "lockstep") != "realtime":
            out["lockstep_timeouts"] = int(self.sim_diagnostics.get("missed_deadlines", 0))
            out["imu_stale"] = int(self.status.imu_stale) if self.status is not None else 0
            out["reproducible"] = out["lockstep_timeouts"] == 0 and out["imu_stale"] == 0
        return out

    def on_clock(self, msg: Clock):
        """Track the sim time; log the events whose time has come."""
        self.sim_time = msg.clock.sec + 1e-9 * msg.clock.nanosec
        while self.sent and self.sent[0].t + STATE0_TIME <= self.sim_time + 1e-9:
            e = self.sent.pop(0)
            self.get_logger().info(f"t = {e.t:.3f} s: {e.kind} event due")

    def arm(self):
        """Send the whole timeline, each event stamped with its sim time (see the class)."""
        self.armed = True
        for e in self.pending:
            self.fire(e)
        self.sent, self.pending = self.pending, []

    def fire(self, e):
        """Publish one event, stamped with its sim time."""
        t_ns = round((STATE0_TIME + e.t) * 1e9)
        stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
        if e.kind == "posture":
            msg = JointState(name=list(e.joints), position=[float(v) for v in e.joints.values()])
            msg.header.stamp = stamp
            self.targets[e.task].publish(msg)
        elif e.kind == "target":
            msg = PointStamped()
            msg.header.frame_id = "world"
            msg.header.stamp = stamp
            msg.point.x, msg.point.y, msg.point.z = e.point
            self.targets[e.task].publish(msg)
        else:
            msg = BoundCommand(constraint_name=e.constraint, row=e.row, bound=e.value,
                               rate=e.rate)
            msg.header.stamp = stamp
            self.bounds.publish(msg)
        self.fired.append((e.t, e.kind))


def set_paused(executor, player: TimelinePlayer, paused: bool, timeout: float = 30.0):
    """Pause or resume the simulator.

    The controller starts while the simulator is paused, so the timeline is armed before
    state 0 is answered: no event is late or lost.
    """
    _wait_for(executor, player.pause_client.service_is_ready, timeout, "the /sim/pause service")
    future = player.pause_client.call_async(SetBool.Request(data=paused))
    _wait_for(executor, future.done, timeout, "the /sim/pause answer")


def wait_for_matches(executor, player: TimelinePlayer, topics, timeout: float = 30.0,
                     required=(), stop=None):
    """Until the recorder's subscription on every topic with a publisher has matched one.

    Asks ``/mcap_recorder/matched`` (JSON: topic -> matched publishers); topics that nobody
    publishes yet (a target topic of a later event) are not waited for, but the ``required``
    ones are, whether or not this node has discovered their publishers yet.
    """
    import json

    from std_srvs.srv import Trigger

    client = player.create_client(Trigger, "/mcap_recorder/matched")
    _wait_for(executor, client.service_is_ready, timeout, "the recorder's matched service")
    deadline = time.monotonic() + timeout
    while True:
        future = client.call_async(Trigger.Request())
        _wait_for(executor, future.done, timeout, "the recorder's matched answer")
        matched = json.loads(future.result().message or "{}")
        missing = [t for t in topics if (t in required or player.count_publishers(t) > 0)
                   and matched.get(t, 0) < 1]
        if not missing:
            break
        if stop:
            raise Interrupted(stop.name)
        if time.monotonic() > deadline:
            raise TimeoutError(f"the recorder did not match the publishers of {missing}")
        executor.spin_once(timeout_sec=0.02)
    player.destroy_client(client)


def pause_at_end(executor, player: TimelinePlayer) -> None:
    """Pause the simulator at the scenario's end and take its final counters.

    The simulator publishes its diagnostics on a pause (its periodic report would miss up to
    its last period).
    """
    seen = player.sim_reports
    set_paused(executor, player, True)
    deadline = time.monotonic() + DIAGNOSTICS_WAIT
    while player.sim_reports == seen and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)


def finish_timeline(executor, player: TimelinePlayer, out: Path) -> None:
    """Write ``timeline.json``; say on stderr when a lockstep run is not reproducible.

    After rejections, first wait for the diagnostics naming them. Reproducible: see
    :meth:`TimelinePlayer.report`.
    """
    if player.rejections():
        before = dict(player.diagnostics)
        deadline = time.monotonic() + DIAGNOSTICS_WAIT
        while player.diagnostics == before and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    report = player.report()
    (out / "timeline.json").write_text(json.dumps(report, indent=1) + "\n")
    if report.get("reproducible") is False:
        print(f"[run_scenario] {player.scenario.name}: this lockstep run is not reproducible: "
              f"{report['lockstep_timeouts']} command(s) came after the simulator's "
              f"lockstep.timeout, {report['imu_stale']} state(s) ran with an earlier IMU "
              "sample (imu_timeout): the machine stalled the loop; rerun on a quieter "
              "machine, or raise both timeouts", file=sys.stderr)


def check_output(out: Path, force: bool = False) -> None:
    """Refuse a non-empty output folder, or (``force``) empty it.

    Raises:
        FileExistsError: ``out`` holds files and ``force`` is false (nothing is touched).
    """
    if out.exists() and not out.is_dir():
        raise FileExistsError(f"--out {out} is a file")
    if out.exists() and any(out.iterdir()):
        if not force:
            raise FileExistsError(f"--out {out} is not empty ({len(list(out.iterdir()))} "
                                  "entries): choose another folder, or --force to replace it")
        shutil.rmtree(out)


def prepare_output(scenario: Scenario, out: Path, force: bool = False) -> dict:
    """Create the output folder (:func:`check_output`), the resolved scenario, the params."""
    check_output(out, force)
    (out / "params").mkdir(parents=True, exist_ok=True)
    (out / "logs").mkdir(exist_ok=True)
    (out / "scenario.yaml").write_text(yaml.safe_dump(scenario.to_dict(), sort_keys=False))
    sim = dict(scenario.sim)
    sim.setdefault("mode", "lockstep")
    sim.setdefault("start_paused", True)  # state 0 at the runner's resume (run_processes)
    sim.setdefault("settle_time", STATE0_TIME)
    if float(sim["settle_time"]) != STATE0_TIME:
        raise ConfigurationError("sim.settle_time", f"scenarios start control at "
                                 f"{STATE0_TIME} s of sim time; leave it unset")
    params = {
        "sim_bridge": node_parameters("sim_bridge", sim),
        "qp_controller": node_parameters("qp_controller", {
            "lockstep": sim["mode"] == "lockstep", **scenario.controller}),
        "mcap_recorder": node_parameters("mcap_recorder", {
            "output": str(out / "bag"), "use_sim_time": True, "discovery_period": 0.1,
            "stats_period": 0.0,
            "expected_topics": [f"{t}:{k}" for t, k in recorded_topics(scenario).items()]}),
    }
    files = {}
    for name, p in params.items():
        files[name] = out / "params" / f"{name}.yaml"
        files[name].write_text(yaml.safe_dump(p, sort_keys=False))
    return {"params": params, "files": files}


def _progress(player: TimelinePlayer, t_wall0: float, final: bool = False):
    sim_t = max(player.sim_time - STATE0_TIME, 0.0)
    wall = time.monotonic() - t_wall0
    st = player.status
    extra = (f", QP failures {st.qp_failures}, missed deadlines {st.missed_deadlines}, "
             f"step {st.total_time_us:.0f} us") if st else ""
    end = "\n" if final else "\r"
    print(f"[run_scenario] {player.scenario.name}: t = {sim_t:5.2f} / "
          f"{player.scenario.duration:.2f} s sim, {sim_t / max(wall, 1e-9):4.2f}x real time"
          f"{extra}   ", end=end, flush=True)


class Interrupted(Exception):
    """A stop signal arrived during the run (its nodes were then stopped cleanly)."""

    def __init__(self, signal_name: str):
        super().__init__(f"interrupted by {signal_name}")
        self.exit_code = 128 + signal.Signals[signal_name].value


def _wait_for(executor, predicate, timeout: float, what: str, player=None, t0=None,
              stop=None):
    deadline = time.monotonic() + timeout
    last = 0.0
    while not predicate():
        if stop:
            raise Interrupted(stop.name)
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout:.0f} s waiting for {what}")
        executor.spin_once(timeout_sec=0.05)
        if player is not None and time.monotonic() - last > 0.5:
            _progress(player, t0)
            last = time.monotonic()


def run_in_process(scenario: Scenario, out: Path, timeout: float | None = None,
                   force: bool = False) -> Path:
    """Play ``scenario`` with every node in this process (tests); returns the bag folder."""
    from controller_pkg.parameter_tree import flatten
    from controller_pkg.ros.mcap_recorder import McapRecorder
    from controller_pkg.ros.qp_controller import QpControllerNode
    from sim_bridge.sim_bridge_node import SimBridgeNode

    prep = prepare_output(scenario, out, force)
    context = rclpy.context.Context()
    rclpy.init(context=context)
    executor = make_executor("events", context)
    nodes = []

    def overrides(name):
        flat = flatten(prep["params"][name][name]["ros__parameters"])
        return [rclpy.parameter.Parameter(k, value=v) for k, v in flat.items()]

    try:
        recorder = McapRecorder(context=context, parameter_overrides=overrides("mcap_recorder"))
        sim = SimBridgeNode(context=context, parameter_overrides=overrides("sim_bridge"))
        player = TimelinePlayer(scenario, context=context)
        for n in (recorder, sim, player):
            executor.add_node(n)
            nodes.append(n)
        _wait_for(executor, lambda: all(sim.count_subscribers(t) > 0 for t in SIM_TOPICS),
                  30.0, "the recorder to subscribe")
        set_paused(executor, player, True)
        controller = QpControllerNode(context=context,
                                      parameter_overrides=overrides("qp_controller"))
        executor.add_node(controller)
        nodes.append(controller)
        t0 = time.monotonic()
        _wait_for(executor, player.ready, 30.0, "the controller's subscriptions")
        player.arm()
        set_paused(executor, player, False)
        _wait_for(executor, lambda: player.done, timeout or 60.0 + 20.0 * scenario.duration,
                  "the end of the scenario", player, t0)
        _progress(player, t0, final=True)
        pause_at_end(executor, player)
        finish_timeline(executor, player, out)
    finally:
        for n in nodes:
            if hasattr(n, "close"):
                n.close()
            executor.remove_node(n)
            n.destroy_node()
        executor.shutdown()
        context.try_shutdown()
    return out / "bag"


def _start(cmd: list[str], log: Path, lockstep: bool, domain_id: int) -> subprocess.Popen:
    env = {**os.environ, "ROS_DOMAIN_ID": str(domain_id)}
    if lockstep:  # reruns bit-identical (controller_pkg.qp.proxsuite_build)
        env.setdefault(REPRODUCIBLE_ENV, "1")
    with open(log, "w") as f:
        return subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=env)


class ProcessRun:
    """One run: sim_bridge, qp_controller and mcap_recorder as processes, and the player.

    Everything of the run is in ROS domain ``domain_id``, so the nodes of the next run can
    start while this one plays (:func:`run_sequence`). :meth:`launch` starts the nodes at once
    (the simulator paused: ``start_paused``); :meth:`play` arms the timeline once the recorder
    matched every publisher, puts the loop's processes on a CPU each and under SCHED_FIFO (in
    real time), resumes
    the simulator and returns at the scenario's end with the loop paused again (the recorder
    then drains an idle graph); :meth:`stop` sends SIGINT to the nodes, :meth:`close` waits for
    them.

    Args:
        scenario: the scenario.
        out: the run folder (prepared here: refused if not empty unless ``force``).
        force: replace the contents of a non-empty ``out``.
        priority: SCHED_FIFO priority of sim_bridge and qp_controller
            (:mod:`controller_pkg.ros.process_priority`); 0: normal scheduling; None: the
            default in real time, 0 in lockstep.
        domain_id: the run's ROS_DOMAIN_ID (None: this process's).
        stop: the stop flag (SIGINT/SIGTERM) checked while waiting.
        cpus: (simulator's CPU, controller's CPU) while the loop runs
            (:func:`~controller_pkg.ros.process_priority.pin`); None: not pinned; default
            :func:`~controller_pkg.ros.process_priority.loop_cpus`.
    """

    def __init__(self, scenario: Scenario, out: Path, force: bool = False,
                 priority: int | None = None, domain_id: int | None = None,
                 stop: StopSignals | None = None, cpus: tuple[int, int] | None | str = "auto"):
        self.scenario, self.out, self.stop_flag = scenario, out, stop
        self.lockstep = scenario.sim.get("mode", "lockstep") != "realtime"
        default = 0 if self.lockstep else DEFAULT_PRIORITY
        self.priority = default if priority is None else priority
        self.cpus = dict(zip(("sim_bridge", "qp_controller"),
                             loop_cpus() if cpus == "auto" else cpus or (), strict=False))
        self.domain_id = int(os.environ.get("ROS_DOMAIN_ID", "0")) if domain_id is None \
            else domain_id
        self.files = prepare_output(scenario, out, force)["files"]
        self.procs: dict[str, subprocess.Popen] = {}
        self.context = self.player = self.executor = None
        self.background = False  # started at nice 19 beside another run (launch)

    def _cmd(self, exe: str) -> list[str]:
        path = shutil.which(exe)
        if path is None:
            raise FileNotFoundError(f"{exe} is not on PATH: source ros_ws/env.sh first")
        return [path, "--ros-args", "--params-file", str(self.files[exe])]

    def launch(self, background: bool = False) -> None:
        """Start the nodes (returns at once).

        Args:
            background: another run plays meanwhile: the nodes start at nice 19, back to
                nice 0 at :meth:`play` (:mod:`controller_pkg.ros.process_priority`), when that
                can be undone; otherwise at normal priority. Either way SCHED_FIFO comes only
                when the loop starts: a start-up under it (seconds of CPU) would hold a core
                against any other loop at the same priority.
        """
        self.background = background and can_promote()
        for name in ("mcap_recorder", "sim_bridge", "qp_controller"):
            self.procs[name] = _start(self._cmd(name), self.out / "logs" / f"{name}.log",
                                      self.lockstep, self.domain_id)
            if self.background:
                self._refused(name, make_background(self.procs[name].pid))

    def _fifo(self, name: str) -> bool:
        return bool(self.priority) and name != "mcap_recorder"

    def _refused(self, name: str, refused: str) -> None:
        if refused:
            print(f"[run_scenario] {name}: {refused}; it runs at normal priority",
                  file=sys.stderr)

    def _promote(self) -> None:
        """The run's turn: nodes started in the background get nice 0 back."""
        if self.background:
            for name, proc in self.procs.items():
                self._refused(name, promote(proc.pid))
            self.background = False

    def _make_loop_realtime(self) -> None:
        """The loop's processes ready: a CPU each, SCHED_FIFO (real time only), every thread."""
        for name, proc in self.procs.items():
            if name in self.cpus:
                refused = pin(proc.pid, self.cpus[name])
                if refused:
                    print(f"[run_scenario] {name}: {refused}; it runs on any CPU",
                          file=sys.stderr)
            if self._fifo(name):
                self._refused(name, promote(proc.pid, self.priority))

    def _running(self) -> bool:
        for name, p in self.procs.items():
            if p.poll() is not None:
                raise RuntimeError(f"{name} exited with code {p.returncode}; see "
                                   f"{self.out / 'logs' / (name + '.log')}")
        return self.player.done

    def play(self, timeout: float | None = None, on_started=None) -> None:
        """Play the timeline to the scenario's end (see the class).

        Args:
            timeout: wall time allowed in [s] (None: from the scenario's duration).
            on_started: called once the loop runs (the next run's launch).
        """
        # the player is made here, not at launch: rcl's /rosout publisher of a node name is
        # per process, so two players alive at once would log through the first one's domain
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=self.domain_id,
                   signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
        self.player = TimelinePlayer(self.scenario, context=self.context)
        self.executor = make_executor("events", self.context)
        self.executor.add_node(self.player)
        try:
            self._play(timeout, on_started)
        finally:
            self._close_player()

    def _play(self, timeout, on_started) -> None:
        executor, player, stop = self.executor, self.player, self.stop_flag
        self._promote()
        # subscribed to the timeline and spinning (its first /diagnostics): a state 0 published
        # while the controller still starts up waited 50 ms, and the 10 states after it
        _wait_for(executor, lambda: (player.ready() and bool(player.diagnostics))
                  or self._running(), 60.0, "the controller", stop=stop)
        # the recorder's readers must have matched every writer, or the first messages of a
        # publisher are lost
        wait_for_matches(executor, player, list(recorded_topics(self.scenario)), 60.0,
                         LOOP_TOPICS, stop)
        self._make_loop_realtime()
        player.arm()
        t0 = time.monotonic()
        set_paused(executor, player, False)
        if on_started is not None:
            on_started()
        _wait_for(executor, self._running, timeout or 60.0 + 20.0 * self.scenario.duration,
                  "the end of the scenario", player, t0, stop)
        _progress(player, t0, final=True)
        pause_at_end(executor, player)
        finish_timeline(executor, player, self.out)

    def stop(self) -> None:
        """SIGINT to every node still running (returns at once)."""
        for proc in self.procs.values():
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)

    def close(self, timeout: float = 30.0) -> None:
        """Stop the nodes, wait for them (killed after ``timeout`` [s]), shut the player down."""
        self.stop()
        deadline = time.monotonic() + timeout
        for proc in self.procs.values():
            try:
                proc.wait(timeout=max(deadline - time.monotonic(), 0.1))
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        self._close_player()

    def _close_player(self) -> None:
        if self.context is not None:
            self.player.destroy_node()
            self.executor.shutdown()
            self.context.try_shutdown()
            self.context = None


def run_processes(scenario: Scenario, out: Path, timeout: float | None = None,
                  force: bool = False, priority: int | None = None, cpus="auto") -> Path:
    """Play ``scenario`` with sim_bridge, qp_controller and mcap_recorder as processes.

    Args:
        scenario: the scenario.
        out: the run folder.
        timeout: wall time allowed for the scenario in [s] (None: from its duration).
        force: replace the contents of a non-empty ``out``.
        priority: see :class:`ProcessRun`.
        cpus: see :class:`ProcessRun`.
    """
    return run_sequence([(scenario, out)], timeout, force, priority, cpus)[0]


def sequence_domains(base: int, n: int) -> list[int]:
    """``n`` distinct ROS domains, ``base`` first, in base's range (1-100, or 101-200)."""
    lo = 1 if base <= 100 else 101
    return [base] + [lo + (base - lo + 37 * k) % 100 for k in range(1, n)]


def run_sequence(runs: list[tuple[Scenario, Path]], timeout: float | None = None,
                 force: bool = False, priority: int | None = None,
                 cpus="auto") -> list[Path]:
    """Play runs one after the other, each one's nodes starting while the previous one plays.

    Each run is a :class:`ProcessRun` in a ROS domain of its own (:func:`sequence_domains`),
    so a run's bag and ground truth are those of the same run alone; the start-up of the next
    run's nodes (about 2 s, 2.5 CPU-s) overlaps the current run's loop, at nice 19 where the
    priority can be restored at its turn (:mod:`controller_pkg.ros.process_priority`). Every
    folder is prepared (and checked) before anything starts.

    Returns:
        the bag folders.
    """
    stop = StopSignals()
    domains = sequence_domains(int(os.environ.get("ROS_DOMAIN_ID", "0")), len(runs))
    plays = [ProcessRun(scenario, out, force, priority, d, stop, cpus)
             for (scenario, out), d in zip(runs, domains, strict=True)]
    launched = []

    def launch(run):
        launched.append(run)
        run.launch(background=bool(len(launched) > 1))

    try:
        launch(plays[0])
        for run, nxt in zip(plays, [*plays[1:], None], strict=True):
            run.play(timeout, on_started=(lambda n=nxt: launch(n)) if nxt else None)
            run.stop()
    finally:
        for run in launched:
            run.close()
    return [out / "bag" for _, out in runs]


def parse_cpus(text: str) -> tuple[int, int] | None | str:
    """``--cpus``: "auto", "none" (None) or two distinct CPUs this process may use."""
    if text in ("auto", "none"):
        return None if text == "none" else text
    try:
        cpus = tuple(int(c) for c in text.split(","))
    except ValueError:
        raise ValueError("expected 'auto', 'none' or two CPU numbers, e.g. 0,1") from None
    allowed = sorted(os.sched_getaffinity(0))
    if len(cpus) != 2 or cpus[0] == cpus[1] or not set(cpus) <= set(allowed):
        raise ValueError(f"expected two distinct CPUs among {allowed}")
    return cpus


def analyze_run(out: Path) -> int:
    """Run the analysis on a finished run folder (metrics.json and plots inside it)."""
    from controller_pkg.analysis.analyze import main as analyze_main

    return analyze_main([str(out), "--out", str(out)])


def main(argv=None) -> int:
    """Console script entry point."""
    parser = argparse.ArgumentParser(
        prog="run_scenario", description=__doc__.split("\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="example:\n  run_scenario scenarios/iva_collision.yaml --formulation viability "
        "--out runs/iva_viability\n  (writes the bag, params, logs, metrics.json and plots "
        "into runs/iva_viability)")
    parser.add_argument("scenario", help="scenario file (scenarios/*.yaml)")
    parser.add_argument("--formulation", help="formulation of the constraints marked "
                        "'selected' (adaptive_gains, velocity_damper, viability, "
                        "viability_delprete); several, comma-separated: one run each, played "
                        "one after the other, the next run's nodes starting during the current "
                        "one (--out then names the folder with {formulation})")
    parser.add_argument("--out", help="output folder (default runs/<name>_<formulation>); "
                        "refused if not empty, unless --force")
    parser.add_argument("--force", action="store_true",
                        help="replace the contents of a non-empty output folder")
    parser.add_argument("--in-process", action="store_true",
                        help="run every node in this process instead of separate processes")
    parser.add_argument("--realtime", action="store_true",
                        help="run the simulator paced by the wall clock instead of lockstep")
    parser.add_argument("--rt-priority", type=int, default=None, metavar="N",
                        help="SCHED_FIFO priority (1-99) of sim_bridge and qp_controller; 0: "
                        f"normal scheduling (default: {DEFAULT_PRIORITY} with --realtime, "
                        "0 in lockstep; refused without the privilege, then said)")
    parser.add_argument("--cpus", default="auto", metavar="SIM,CONTROLLER",
                        help="CPUs of sim_bridge and qp_controller while the loop runs, e.g. "
                        "0,1; 'none': not pinned (default 'auto': the first two CPUs this "
                        "process may use, none with a single one)")
    parser.add_argument("--no-analysis", action="store_true", help="record only")
    args = parser.parse_args(argv if argv is not None else rclpy.utilities.remove_ros_args()[1:])
    formulations = args.formulation.split(",") if args.formulation else [None]
    if len(formulations) > 1 and args.out and "{formulation}" not in args.out:
        print(f"run_scenario: --out {args.out} must contain {{formulation}} for several "
              "formulations", file=sys.stderr)
        return EXIT_USAGE
    runs = []
    for formulation in formulations:
        try:
            scenario = load_scenario(args.scenario, formulation)
        except ConfigurationError as exc:
            print(f"run_scenario: {args.scenario}: {exc}", file=sys.stderr)
            return EXIT_USAGE
        if args.realtime:
            scenario = Scenario(**{**scenario.__dict__,
                                   "sim": {**scenario.sim, "mode": "realtime"}})
        out = Path(args.out.format(formulation=scenario.formulation) if args.out
                   else f"runs/{scenario.name}_{scenario.formulation}")
        runs.append((scenario, out))
    if args.rt_priority is not None and not 0 <= args.rt_priority <= 99:
        print(f"run_scenario: --rt-priority {args.rt_priority} is not in 0-99", file=sys.stderr)
        return EXIT_USAGE
    try:
        cpus = parse_cpus(args.cpus)
    except ValueError as exc:
        print(f"run_scenario: --cpus {args.cpus}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    try:  # every folder is checked before anything starts
        if args.in_process:
            for scenario, out in runs:
                run_in_process(scenario, out, force=args.force)
        else:
            run_sequence(runs, force=args.force, priority=args.rt_priority, cpus=cpus)
    except FileExistsError as exc:
        print(f"run_scenario: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except Interrupted as exc:
        print(f"\nrun_scenario: {scenario.name} {exc}: the nodes were stopped, the bags hold "
              "the runs up to there", file=sys.stderr)
        return exc.exit_code
    except (TimeoutError, RuntimeError, FileNotFoundError, ConfigurationError) as exc:
        print(f"\nrun_scenario: {scenario.name} failed: {exc}", file=sys.stderr)
        return EXIT_FAILED
    return max(_finish_run(out, args.no_analysis) for _, out in runs)


def _finish_run(out: Path, no_analysis: bool) -> int:
    """A recorded run's analysis and its report of rejected inputs; returns its exit code."""
    print(f"[run_scenario] recorded {out / 'bag'}")
    code = 0 if no_analysis else analyze_run(out)
    report = json.loads((out / "timeline.json").read_text())
    if report["rejected_inputs"]:
        kinds = ", ".join(f"{k[7:]} {v}" for k, v in report["controller_events"].items())
        print(f"run_scenario: the controller rejected {report['rejected_inputs']} input(s) "
              f"of {report['events_sent']} timeline events ({kinds or 'kinds not reported'}); "
              f"last: {report['last_error']} (see {out / 'timeline.json'}, "
              f"{out / 'logs'})", file=sys.stderr)
        return EXIT_REJECTED
    return code


if __name__ == "__main__":
    sys.exit(main())
