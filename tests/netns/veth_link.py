"""Two "machines" on one host: network namespaces joined by a veth pair, and DDS processes in them.

Each namespace has only ``lo`` and its end of the veth, with an address of 127.0.0.0/8 (the
only addresses this project targets: ``route_localnet`` lets the kernel route them over the
veth inside these namespaces), so whatever a process in one says to the other crosses that link
and nothing else (no route leaves a namespace). Processes run through ``ip netns exec`` with
the documented several-machine settings (ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET and
ros_ws/fastdds_veth.xml.in rendered for the side's address), or with other DDS settings (the
project's loopback defaults, to check they are not heard).
"""

import os
import shutil
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
TEMPLATE = ROOT / "ros_ws" / "fastdds_veth.xml.in"
#: The project's defaults: loopback profile, LOCALHOST discovery.
LOOPBACK = (ROOT / "ros_ws" / "fastdds_loopback.xml", "LOCALHOST")


def unavailable() -> str:
    """Why the link cannot be built here ("" when it can)."""
    if os.geteuid() != 0:
        return "needs root (network namespaces and a veth pair)"
    if shutil.which("ip") is None:
        return "needs iproute2's ip"
    probe = f"agq_probe_{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", probe], check=False, capture_output=True,
                          text=True)
    if made.returncode != 0:
        return f"ip netns add failed: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", probe], check=False, capture_output=True)
    return ""


def _ip(*args: str) -> str:
    out = subprocess.run(["ip", *args], check=False, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {out.stderr.strip()}")
    return out.stdout


@dataclass(frozen=True)
class Side:
    """One end of the link: its namespace, interface, address and rendered profile."""

    namespace: str
    interface: str
    address: str
    profile: Path


class VethLink:
    """Namespaces ``a`` and ``b`` joined by a veth pair (see the module docstring).

    Args:
        workdir: where the rendered profiles and the processes' logs go.
        subnet: the first three octets of the private /24 of the link.

    Always :meth:`close` it (the namespaces, and the veth with them, are deleted).
    """

    def __init__(self, workdir: Path, subnet: str = "127.213.7"):
        tag = f"{os.getpid() % 100000}"
        self.workdir = workdir
        self.processes: list[subprocess.Popen] = []
        self.a = self._side(f"agq_a_{tag}", f"agqa{tag}", f"{subnet}.1", f"{subnet}.2")
        self.b = self._side(f"agq_b_{tag}", f"agqb{tag}", f"{subnet}.2", f"{subnet}.1")
        try:
            for side in (self.a, self.b):
                _ip("netns", "add", side.namespace)
            _ip("link", "add", self.a.interface, "type", "veth", "peer", "name",
                self.b.interface)
            for side in (self.a, self.b):
                _ip("link", "set", side.interface, "netns", side.namespace)
                _ip("-n", side.namespace, "addr", "add", f"{side.address}/24", "dev",
                    side.interface)
                _ip("-n", side.namespace, "link", "set", "lo", "up")
                _ip("-n", side.namespace, "link", "set", side.interface, "up")
                # 127/8 off the loopback interface is martian unless route_localnet is set
                for conf in ("all", side.interface):
                    _sysctl(side.namespace, f"net.ipv4.conf.{conf}.route_localnet=1")
        except Exception:
            self.close()
            raise

    def _side(self, namespace, interface, address, peer) -> Side:
        return Side(namespace, interface, address, self.render(address, peer))

    def render(self, address: str, peer: str) -> Path:
        """The veth profile rendered for ``address`` with ``peer`` as initial peer."""
        profile = self.workdir / f"fastdds_{address}_{peer}.xml"
        profile.write_text(TEMPLATE.read_text().replace("@ADDRESS@", address)
                           .replace("@PEER@", peer))
        return profile

    def env(self, side: Side, dds: tuple[Path, str] | None = None) -> dict:
        """The environment of a process on ``side``: the several-machine settings (``dds``
        None), or ``dds`` = (profile, ROS_AUTOMATIC_DISCOVERY_RANGE), e.g. ``LOOPBACK``."""
        env = os.environ.copy()
        profile, discovery = dds or (side.profile, "SUBNET")
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery
        env["FASTDDS_DEFAULT_PROFILES_FILE"] = env["FASTRTPS_DEFAULT_PROFILES_FILE"] = \
            str(profile)
        env["ROS_LOG_DIR"] = str(self.workdir / "ros_log")
        env.pop("ROS_STATIC_PEERS", None)
        return env

    def start(self, side: Side, argv: list[str], name: str, dds=None):
        """Start ``argv`` in ``side``'s namespace; its output goes to ``workdir/name.log``."""
        log = open(self.workdir / f"{name}.log", "w")  # noqa: SIM115 (closed by the child's end)
        proc = subprocess.Popen(["ip", "netns", "exec", side.namespace, *argv],
                                env=self.env(side, dds), stdout=log,
                                stderr=subprocess.STDOUT, start_new_session=True)
        log.close()
        self.processes.append(proc)
        return proc

    def run(self, side: Side, argv: list[str], timeout: float, dds=None) -> str:
        """Run ``argv`` in ``side``'s namespace to completion; its stdout."""
        out = subprocess.run(["ip", "netns", "exec", side.namespace, *argv], check=False,
                             env=self.env(side, dds), capture_output=True, text=True,
                             timeout=timeout)
        if out.returncode != 0:
            raise RuntimeError(f"{argv[:3]} in {side.namespace} exited {out.returncode}: "
                               f"{out.stderr[-2000:]}")
        return out.stdout

    def interfaces(self, side: Side) -> list[str]:
        """Names of the interfaces of ``side``'s namespace."""
        return [line.split()[0].split("@")[0]
                for line in _ip("-n", side.namespace, "-br", "link").splitlines() if line]

    def packets(self, side: Side) -> tuple[int, int]:
        """(received, sent) packets of ``side``'s veth end."""
        lines = _ip("-n", side.namespace, "-s", "link", "show", side.interface).splitlines()
        heads = [i for i, line in enumerate(lines) if "RX:" in line or "TX:" in line]
        rx, tx = (int(lines[i + 1].split()[1]) for i in heads[:2])
        return rx, tx

    def udp_sockets(self, side: Side, pid: int) -> list[str]:
        """Local addresses of the UDP sockets of process ``pid`` (and its children)."""
        pids = {pid, *_children(pid)}
        out = subprocess.run(["ip", "netns", "exec", side.namespace, "ss", "-uanp"], check=False,
                             capture_output=True, text=True).stdout
        return [line.split()[3] for line in out.splitlines()
                if any(f"pid={p}," in line for p in pids)]

    def stop(self, timeout: float = 10.0) -> list[int]:
        """SIGINT every process started (SIGKILL after ``timeout``); their exit codes."""
        codes = []
        for proc in self.processes:
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
        for proc in self.processes:
            try:
                codes.append(proc.wait(timeout=timeout))
            except subprocess.TimeoutExpired:
                proc.kill()
                codes.append(proc.wait())
        self.processes.clear()
        return codes

    def close(self) -> None:
        """Stop the processes and delete both namespaces (the veth goes with them)."""
        self.stop()
        for side in (self.a, self.b):
            subprocess.run(["ip", "netns", "del", side.namespace], check=False,
                           capture_output=True)


def _sysctl(namespace: str, setting: str) -> None:
    out = subprocess.run(["ip", "netns", "exec", namespace, "sysctl", "-q", "-w", setting],
                         check=False, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"sysctl {setting} in {namespace}: {out.stderr.strip()}")


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], check=False,
                         capture_output=True, text=True).stdout
    kids = [int(p) for p in out.split()]
    return kids + [g for k in kids for g in _children(k)]
