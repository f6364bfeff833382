"""Joint orders of other interfaces (a ros2_control forward controller's, a driver's)."""

from collections.abc import Sequence


def permutation_problem(known: Sequence[str], order: Sequence[str]) -> str:
    """What keeps ``order`` from being a permutation of ``known`` ("" when it is one).

    Each joint of ``known`` must appear once: an unknown, repeated or missing joint would drive
    the wrong motor, or none.
    """
    known, order = tuple(known), tuple(order)
    unknown = [j for j in order if j not in known]
    repeated = sorted({j for j in order if order.count(j) > 1})
    missing = [j for j in known if j not in order]
    if not (unknown or repeated or missing):
        return ""
    return f"unknown {unknown[:5]}, repeated {repeated[:5]}, missing {missing[:5]}"
