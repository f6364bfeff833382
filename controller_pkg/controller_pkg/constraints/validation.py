"""Checks of configuration dicts, one error per bad field, naming it.

Used by the controller's configuration (``controller_pkg.config``), its geometries and its
formulations.
Errors are ConstraintDefinitionError unless ``error`` names another ConfigurationError class.
"""

from collections.abc import Iterable, Mapping

import numpy as np

from controller_pkg.errors import ConstraintDefinitionError, JointNotFound
from controller_pkg.params_file import unknown_key_message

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
    value = cfg[key]
    rng = f"{'(' if low_open else '['}{low}, {high}{')' if high_open else ']'}"
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise error(
            _name(where, key), f"must be a finite number in {rng}, got {value!r}"
        )
    value = float(value)
    if value < low or value > high or (low_open and value == low) or (
        high_open and value == high
    ):
        raise error(_name(where, key), f"{value} out of range {rng}")
    return value


def get_bool(cfg: Mapping, key: str, where: str, default: bool,
             error=ConstraintDefinitionError) -> bool:
    """A boolean field."""
    value = cfg.get(key, default)
    if not isinstance(value, bool):
        raise error(_name(where, key), f"must be true or false, got {value!r}")
    return value


def get_choice(cfg: Mapping, key: str, where: str, choices: Iterable[str], default=_MISSING,
               error=ConstraintDefinitionError):
    """A string field among ``choices``."""
    choices = list(choices)
    if key not in cfg:
        if default is _MISSING:
            raise error(
                _name(where, key), f"required field is missing; one of {choices}"
            )
        return default
    value = cfg[key]
    if value not in choices:
        raise error(_name(where, key), f"{value!r} not in {choices}")
    return value


def get_str(cfg: Mapping, key: str, where: str, default=_MISSING) -> str:
    """A non-empty string field."""
    if key not in cfg:
        if default is _MISSING:
            raise ConstraintDefinitionError(f"{where}.{key}", "required field is missing")
        return default
    value = cfg[key]
    if not isinstance(value, str) or not value:
        raise ConstraintDefinitionError(
            f"{where}.{key}", f"must be a non-empty string, got {value!r}"
        )
    return value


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
