"""The executor the project's nodes spin in, and the loop that spins it until shutdown."""

import gc

from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor


def make_executor(kind: str = "events", context=None):
    """The EventsExecutor when rclpy has it (about 10x less overhead per callback).

    Falls back to the single-threaded executor.

    Args:
        kind: "events" or "single_threaded".
        context: rclpy context (None: the default one).
    """
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor
        except ImportError:
            pass
        else:
            return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def quiet_garbage_collector(threshold: int = 50_000) -> None:
    """Keep Python's cyclic garbage collector out of the control loop's way.

    The objects made at start (models, messages, node) are frozen out of the collector's
    generations and the first generation's threshold is raised, so a full collection (several
    milliseconds with Pinocchio, MuJoCo and rclpy loaded) does not land in a 5 ms cycle. A
    cycle's objects are freed by reference counting; the collector still runs, rarely.
    """
    gc.collect()
    gc.freeze()
    gc.set_threshold(threshold, 50, 100)


def spin_until_shutdown(executor, context) -> None:
    """Spin until the context shuts down (SIGINT/SIGTERM) or KeyboardInterrupt.

    ``spin_once`` in a loop: EventsExecutor.spin() of rclpy 7.1 stalls after a few events.
    The garbage collector is quietened first (:func:`quiet_garbage_collector`).
    """
    quiet_garbage_collector()
    try:
        while context.ok():
            try:
                executor.spin_once(timeout_sec=0.1)
            except Exception:
                if context.ok():
                    raise
                break  # shut down while a callback was publishing
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
