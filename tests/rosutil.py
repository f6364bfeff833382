"""Helpers importable by tests: ``from rosutil import spin_until``."""

import time


def spin_until(executor, predicate, timeout: float, step: float = 0.01) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout`` [s] passes; return it."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=step)
    return bool(predicate())
