"""Checks of one configuration value (type, finiteness, range, choice), one error format.

Every node's parameters (``qp_controller``'s configuration, ``sim_bridge``'s table) and every
field of the library's configuration dicts (``constraints.validation``) are checked here, so a
bad value reads the same wherever it is: ``<parameter>: must be a number in [0.0, 1.0], got
'x'`` or ``<parameter>: 2.0 is outside its range [0.0, 1.0]``. Each check raises ``error``
(a class taking the parameter's name and the message) and returns the value as its type.
Light on purpose (no Pinocchio): ``sim_bridge`` validates its table without loading a model.
"""

from collections.abc import Iterable

import numpy as np

from controller_pkg.errors import ConfigurationError


def _range(low: float, high: float, low_open: bool, high_open: bool) -> str:
    return f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"


def check_number(value, name: str, *, low: float = -np.inf, high: float = np.inf,
                 low_open: bool = False, high_open: bool = False, integer: bool = False,
                 error=ConfigurationError):
    """A finite number (an int where ``integer``; a bool is neither) within its range.

    Returns:
        ``value`` as a float, or as an int where ``integer``.
    """
    rng = _range(low, high, low_open, high_open)
    kind = int if integer else int | float
    if isinstance(value, bool) or not isinstance(value, kind) or not np.isfinite(value):
        what = "an integer" if integer else "a finite number"
        raise error(name, f"must be {what} in {rng}, got {value!r}")
    if value < low or value > high or (low_open and value == low) or (
            high_open and value == high):
        raise error(name, f"{value} is outside its range {rng}")
    return int(value) if integer else float(value)


def check_bool(value, name: str, error=ConfigurationError) -> bool:
    """True or false (not a number)."""
    if not isinstance(value, bool):
        raise error(name, f"must be true or false, got {value!r}")
    return value


def check_choice(value, name: str, choices: Iterable[str], error=ConfigurationError):
    """One of ``choices``."""
    choices = list(choices)
    if not isinstance(value, str) or value not in choices:
        raise error(name, f"{value!r} is not one of {', '.join(choices)}")
    return value


def check_string(value, name: str, *, non_empty: bool = False,
                 error=ConfigurationError) -> str:
    """A string (non-empty where asked)."""
    if not isinstance(value, str) or (non_empty and not value):
        what = "a non-empty string" if non_empty else "a string"
        raise error(name, f"must be {what}, got {value!r}")
    return value


def check_list(value, name: str, error=ConfigurationError) -> list:
    """A list (a tuple is taken as one; a string is not)."""
    if not isinstance(value, list | tuple):
        raise error(name, f"must be a list, got {value!r}")
    return list(value)
