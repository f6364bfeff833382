"""sim_bridge and qp_controller on two "machines": network namespaces joined by a veth pair.

Runs only as root with ``ip netns`` (skipped otherwise, with the reason). The simulator and a
probe run in namespace a, the controller in namespace b, each with the README's several-machine
settings (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET, ros_ws/fastdds_veth.xml.in rendered for its
address). The closed loop must run over the link (the robot stands, every period answered in
lockstep), every socket of both nodes must be on the link's address, and the link's packet
counters must carry it. The state-to-command latency across the link is printed. Nodes left on
the project's loopback defaults must not be heard across the link, either way.
"""

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from veth_link import LOOPBACK, VethLink, unavailable

REASON = unavailable()
pytestmark = pytest.mark.skipif(bool(REASON), reason=f"netns test: {REASON}")

PROBE = Path(__file__).resolve().parent / "link_probe.py"
#: Control periods to run across the link (5 s of sim time).
PERIODS = 1000


@pytest.fixture(scope="module")
def link(tmp_path_factory):
    veth = VethLink(tmp_path_factory.mktemp("netns"))
    try:
        yield veth
    finally:
        veth.close()


def _result(link, name: str) -> dict:
    lines = (link.workdir / f"{name}.log").read_text().splitlines()
    return json.loads(next(line for line in reversed(lines) if line.startswith("{")))


def _exe(name: str) -> str:
    path = shutil.which(name)
    assert path, f"{name} not on PATH: is ros_ws/env.sh sourced?"
    return path


def test_closed_loop_runs_across_the_link_and_stays_on_it(link):
    a, b = link.a, link.b
    before = link.packets(a)
    probe = link.start(a, [sys.executable, str(PROBE), "closed_loop", "150", str(PERIODS)],
                       "probe")
    sim = link.start(a, [_exe("sim_bridge"), "--ros-args", "-p", "lockstep.timeout:=2.0"],
                     "sim_bridge")
    controller = link.start(b, [_exe("qp_controller")], "qp_controller")
    try:
        probe.wait(timeout=200)
        sockets = {"sim_bridge": link.udp_sockets(a, sim.pid),
                   "qp_controller": link.udp_sockets(b, controller.pid)}
        alive = sim.poll() is None and controller.poll() is None
    finally:
        link.stop()
    after = link.packets(a)
    out = _result(link, "probe")
    diag = out["sim_diagnostics"]
    lat, back = (np.array(x) * 1e-6 for x in zip(*out["latency_ns"], strict=True))
    print(f"\nacross the veth link: {out['commands']} commands for {out['states']} states; "
          f"state-to-command latency (state written in a -> command received in a, the "
          f"controller's cycle in b included) median {np.median(lat):.2f} ms, p99 "
          f"{np.percentile(lat, 99):.2f} ms; return leg alone (command written in b -> "
          f"received in a) median {np.median(back):.3f} ms, p99 {np.percentile(back, 99):.3f} "
          f"ms; veth a rx/tx {after[0] - before[0]}/{after[1] - before[1]} packets")
    print(f"UDP sockets: {sockets}")
    assert alive, "a node exited during the run (see its log in the test's tmp folder)"
    # the closed loop ran over the link: every period answered, the robot up
    assert out["commands"] >= PERIODS
    assert int(diag["steps"]) >= PERIODS
    assert diag["missed_deadlines"] == "0" and diag["rejected_commands"] == "0"
    heights = np.array(out["heights"])
    assert heights.min() > heights[0] - 0.05 and abs(heights[-1] - heights[0]) < 5e-3
    # the probe listened until it saw PERIODS states and their commands (it may discover the
    # simulator's or the controller's writer seconds late: it matched 463 of 1000 pairs in CI
    # when it stopped at 1000 commands)
    assert len(lat) >= PERIODS and np.all(back > 0) and np.all(lat > back)
    # ... and on it only: nothing but lo and the veth in each namespace, the veth carried every
    # command and state, every socket of both nodes on that side's link address
    assert sorted(link.interfaces(a)) == sorted(["lo", a.interface])
    assert sorted(link.interfaces(b)) == sorted(["lo", b.interface])
    assert after[0] - before[0] >= PERIODS and after[1] - before[1] >= PERIODS
    for name, side in (("sim_bridge", a), ("qp_controller", b)):
        assert sockets[name], f"no UDP socket found for {name}"
        hosts = {s.rsplit(":", 1)[0] for s in sockets[name]}
        assert hosts <= {side.address, "239.255.0.1"}, (name, sockets[name])


def _heard(link, talker_side, talker_dds, listener_side, listener_dds,
           seconds: float = 6.0) -> int:
    """How many messages a listener hears from constraint_talker (50 Hz) in ``seconds``."""
    link.start(talker_side, [_exe("constraint_talker"), "--ros-args", "-p", "rate_hz:=50.0",
                             "-p", "count:=0"], "talker", talker_dds)
    try:
        out = link.run(listener_side, [sys.executable, str(PROBE), "listen", str(seconds)],
                       timeout=seconds + 60, dds=listener_dds)
    finally:
        link.stop()
    return json.loads(out.strip().splitlines()[-1])["status"]


def test_loopback_defaults_are_not_heard_across_the_link(link):
    a, b = link.a, link.b
    # control: over the link, a listener in b hears a talker in a
    assert _heard(link, a, None, b, None) >= 20
    # a talker on the loopback defaults is not heard over the link, and a listener on them
    # hears nothing of a talker on the link
    assert _heard(link, a, LOOPBACK, b, None) == 0
    assert _heard(link, b, None, a, LOOPBACK) == 0


def test_a_participant_on_the_other_interface_is_not_heard(link):
    """On one machine (namespace a: lo and the veth), a participant bound to the veth address
    only that sends its discovery to 127.0.0.1 on purpose is not heard by a node on the loopback
    defaults, nor hears it (packets from another interface are not accepted)."""
    a = link.a
    # SYSTEM_DEFAULT: the rmw adds nothing to the profile (no multicast announcement)
    other = (link.render(a.address, "127.0.0.1"), "SYSTEM_DEFAULT")
    assert _heard(link, a, other, a, other) >= 20  # control: it talks on its interface
    assert _heard(link, a, other, a, LOOPBACK) == 0
    assert _heard(link, a, LOOPBACK, a, other) == 0
