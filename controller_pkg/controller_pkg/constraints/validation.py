"""Checks of configuration dicts, one error per bad field, naming it.

The value checks themselves (and their one error format) are :mod:`controller_pkg.value_checks`,
shared with the nodes' parameter tables; these read a field of a dict, with its default.

Used by the controller's configuration (``controller_pkg.config``), its geometries and its
formulations.
Errors are ConstraintDefinitionError unless ``error`` names another ConfigurationError class.
"""

from collections.abc import Iterable, Mapping

import numpy as np

from controller_pkg.errors import ConstraintDefinitionError, JointNotFound
from controller_pkg.params_file import unknown_key_message
from controller_pkg.value_checks import check_bool, check_choice, check_number, check_string

#: Keys a combined constraint config may carry that the class itself does not read.
PASS_THROUGH_KEYS = frozenset({"type", "formulation"})

_MISSING = object()


def _name(where: str, key: str) -> str:
    return f"{where}.{key}" if where else key


def check_keys(cfg, allowed: Iterable[str], where: str) -> Mapping:
    """Raise when ``cfg`` is not a mapping or has keys outside ``allowed`` (and pass-through)."""
    if not isinstance(cfg, Mapping):
        raise ConstraintDefinitionError(
            where, f"config must be a mapping, got {type(cfg).__name__}"
        )
    allowed = set(allowed)
    unknown = sorted(set(cfg) - allowed - PASS_THROUGH_KEYS)
    if unknown:
        raise ConstraintDefinitionError(f"{where}.{unknown[0]}",
                                        unknown_key_message(unknown[0], allowed, "field"))
    return cfg


def get_float(
    cfg: Mapping, key: str, where: str, default=_MISSING, *, low: float = -np.inf,
    high: float = np.inf, low_open: bool = False, high_open: bool = False,
    error=ConstraintDefinitionError,
) -> float:
    """A finite float field within [low, high] (or open ends)."""
    if key not in cfg:
        if default is _MISSING:
            raise error(_name(where, key), "required field is missing")
        return default
    return check_number(cfg[key], _name(where, key), low=low, high=high, low_open=low_open,
                        high_open=high_open, error=error)


def get_bool(cfg: Mapping, key: str, where: str, default: bool,
             error=ConstraintDefinitionError) -> bool:
    """A boolean field."""
    return check_bool(cfg.get(key, default), _name(where, key), error)


def get_choice(cfg: Mapping, key: str, where: str, choices: Iterable[str], default=_MISSING,
               error=ConstraintDefinitionError):
    """A string field among ``choices``."""
    choices = list(choices)
    if key not in cfg:
        if default is _MISSING:
            raise error(
                _name(where, key), f"required field is missing; one of {', '.join(choices)}"
            )
        return default
    return check_choice(cfg[key], _name(where, key), choices, error)


def get_str(cfg: Mapping, key: str, where: str, default=_MISSING) -> str:
    """A non-empty string field."""
    if key not in cfg:
        if default is _MISSING:
            raise ConstraintDefinitionError(f"{where}.{key}", "required field is missing")
        return default
    return check_string(cfg[key], f"{where}.{key}", non_empty=True,
                        error=ConstraintDefinitionError)


def get_str_list(cfg: Mapping, key: str, where: str, default=_MISSING) -> list[str]:
    """A non-empty list of strings without duplicates."""
    if key not in cfg:
        if default is _MISSING:
            raise ConstraintDefinitionError(f"{where}.{key}", "required field is missing")
        return default
    value = cfg[key]
    if isinstance(value, str) or not isinstance(value, Iterable):
        raise ConstraintDefinitionError(
            f"{where}.{key}", f"must be a list of names, got {value!r}"
        )
    value = list(value)
    if not value or not all(isinstance(v, str) and v for v in value):
        raise ConstraintDefinitionError(
            f"{where}.{key}", f"must be a non-empty list of names, got {value!r}"
        )
    if len(set(value)) != len(value):
        raise ConstraintDefinitionError(f"{where}.{key}", f"duplicate names in {value}")
    return value


def as_vector(value, where: str, size: int | None = None, allow_scalar: bool = True):
    """A finite float vector of ``size`` entries (a scalar is broadcast when allowed)."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConstraintDefinitionError(where, f"must be numbers, got {value!r}") from None
    if arr.ndim == 0 and allow_scalar and size is not None:
        arr = np.full(size, float(arr))
    if arr.ndim != 1 or (size is not None and arr.size != size):
        raise ConstraintDefinitionError(
            where, f"must be {'a number or ' if allow_scalar else ''}a list of {size} numbers, "
            f"got {value!r}"
        )
    if not np.all(np.isfinite(arr)):
        raise ConstraintDefinitionError(where, f"must be finite, got {value!r}")
    return arr


def get_vector(
    cfg: Mapping, key: str, where: str, size: int | None, default=_MISSING, *,
    allow_scalar: bool = True,
):
    """A vector field (see :func:`as_vector`); ``default`` may be None."""
    if key not in cfg or cfg[key] is None:
        if default is _MISSING:
            raise ConstraintDefinitionError(f"{where}.{key}", "required field is missing")
        return default
    return as_vector(cfg[key], f"{where}.{key}", size, allow_scalar)


def joint_indices(robot, joints, name: str) -> np.ndarray:
    """Indices of distinct, existing joints in the model's joint vector.

    Raises:
        ConstraintDefinitionError: naming ``<name>.joints`` (and the joints that exist).
    """
    joints = list(joints)
    if not joints or len(set(joints)) != len(joints):
        raise ConstraintDefinitionError(f"{name}.joints", "need distinct joint names")
    try:
        return np.array([robot.joint_index(j) for j in joints], dtype=int)
    except JointNotFound as exc:
        raise ConstraintDefinitionError(f"{name}.joints", str(exc)) from None
