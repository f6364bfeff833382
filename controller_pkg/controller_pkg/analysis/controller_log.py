"""What the controller reported: its status per cycle and its own constraint estimates.

These are the controller's values, never used for the evaluation figures (those come from
the ground truth); they give the run-level counters and the labelled overlays of the plots.
"""

from dataclasses import dataclass

import numpy as np

from controller_pkg.analysis.bag_topics import TopicMessages, stamp_ns

STATUS_TOPIC = "/controller/status"
CONSTRAINTS_TOPIC = "/controller/constraints"


@dataclass(frozen=True)
class ControllerStatusLog:
    """``/controller/status`` as arrays, one entry per message (log-time order).

    Attributes:
        t: header stamps (sim time) in [s], shape (K,).
        log_time: log times in [s], shape (K,) (wall clock unless recorded with sim time).
        publish_time: publish (DDS source) times in [s], shape (K,), or empty when unknown.
        qp_status: QP status codes, shape (K,).
        qp_failures: cumulative failed solves, shape (K,).
        missed_deadlines: cumulative missed deadlines, shape (K,).
        cycle_count: cumulative cycles, shape (K,).
        total_time_us: controller step durations in [us], shape (K,).
    """

    t: np.ndarray
    log_time: np.ndarray
    qp_status: np.ndarray
    qp_failures: np.ndarray
    missed_deadlines: np.ndarray
    cycle_count: np.ndarray
    total_time_us: np.ndarray
    publish_time: np.ndarray

    def during(self, t_start: float, t_end: float) -> "ControllerStatusLog":
        """The messages stamped in [t_start, t_end] [s] (1 us of tolerance on stamps)."""
        keep = (self.t >= t_start - 1e-6) & (self.t <= t_end + 1e-6)
        publish = self.publish_time[keep] if self.publish_time.size == self.t.size \
            else self.publish_time
        return ControllerStatusLog(
            t=self.t[keep], log_time=self.log_time[keep], qp_status=self.qp_status[keep],
            qp_failures=self.qp_failures[keep], missed_deadlines=self.missed_deadlines[keep],
            cycle_count=self.cycle_count[keep], total_time_us=self.total_time_us[keep],
            publish_time=publish)

    @classmethod
    def from_messages(cls, topic: TopicMessages,
                      publish_time_ns=()) -> "ControllerStatusLog":
        """From the decoded status topic (and the publish times of its messages [ns])."""
        m = topic.messages
        return cls(
            t=np.array([stamp_ns(x) for x in m], dtype=float) * 1e-9,
            log_time=np.asarray(topic.log_time_ns, dtype=float) * 1e-9,
            publish_time=np.asarray(publish_time_ns, dtype=float) * 1e-9,
            qp_status=np.array([x.qp_status for x in m], dtype=int),
            qp_failures=np.array([x.qp_failures for x in m], dtype=int),
            missed_deadlines=np.array([x.missed_deadlines for x in m], dtype=int),
            cycle_count=np.array([x.cycle_count for x in m], dtype=int),
            total_time_us=np.array([x.total_time_us for x in m], dtype=float),
        )


@dataclass(frozen=True)
class ControllerRowLog:
    """One constraint row as the controller estimated it, per cycle it was reported.

    Attributes:
        name: message row name (``constraint`` or ``constraint/row``).
        formulation: formulation name the controller reported.
        t: header stamps in [s], shape (K,).
        h: estimated h, shape (K,).
        bound: the controller's bound b(t), shape (K,).
        active: whether the row was in the QP, shape (K,).
    """

    name: str
    formulation: str
    t: np.ndarray
    h: np.ndarray
    bound: np.ndarray
    active: np.ndarray


def constraint_rows_from_messages(topic: TopicMessages) -> dict[str, ControllerRowLog]:
    """Rows of ``/controller/constraints`` by message name."""
    acc: dict[str, tuple[str, list, list, list, list]] = {}
    for msg in topic.messages:
        t = stamp_ns(msg) * 1e-9
        for s in msg.states:
            row = acc.setdefault(s.name, (s.formulation, [], [], [], []))
            row[1].append(t)
            row[2].append(s.h)
            row[3].append(s.bound)
            row[4].append(bool(s.active))
    return {name: ControllerRowLog(name, f, np.asarray(t), np.asarray(h), np.asarray(b),
                                   np.asarray(a, dtype=bool))
            for name, (f, t, h, b, a) in acc.items()}


def message_row_name(constraint: str, row: str, n_rows: int) -> str:
    """The name the controller gives a row in its messages."""
    return f"{constraint}/{row}" if n_rows > 1 else constraint
