"""fast_init: the frozen dataclass keeps its signature, defaults, immutability and replace."""

import dataclasses

import numpy as np
import pytest

from controller_pkg.constraints.constraint import ConstraintKind, ConstraintRows
from controller_pkg.fast_init import fast_init


@fast_init
@dataclasses.dataclass(frozen=True)
class Sample:
    """Three fields, one with a default."""

    a: float
    b: np.ndarray
    c: str = "c"


@dataclasses.dataclass(frozen=True)
class Reference:
    """The same fields with the dataclass's own __init__."""

    a: float
    b: np.ndarray
    c: str = "c"


def test_values_as_the_dataclass_init_stores_them():
    b = np.arange(3.0)
    for args, kwargs in (((1.0, b), {}), ((1.0, b, "x"), {}), ((), {"b": b, "a": 2.0}),
                         ((3.0,), {"c": "y", "b": b})):
        fast, ref = Sample(*args, **kwargs), Reference(*args, **kwargs)
        assert (fast.a, fast.b, fast.c) == (ref.a, ref.b, ref.c)
        assert fast.b is b
        assert repr(fast).replace("Sample", "Reference") == repr(ref)


def test_frozen_replace_and_errors_kept():
    s = Sample(1.0, np.zeros(2))
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.a = 2.0
    r = dataclasses.replace(s, c="z")
    assert (r.a, r.c) == (1.0, "z") and r.b is s.b
    with pytest.raises(TypeError):
        Sample(1.0)  # b is required
    with pytest.raises(TypeError):
        Sample(1.0, np.zeros(2), "c", 4)  # one too many


def test_refuses_what_it_cannot_reproduce():
    with pytest.raises(TypeError):
        fast_init(Reference.__class__)  # not a dataclass

    @dataclasses.dataclass(frozen=True)
    class Factory:
        a: list = dataclasses.field(default_factory=list)

    with pytest.raises(TypeError):
        fast_init(Factory)

    @dataclasses.dataclass
    class Mutable:
        a: int

    with pytest.raises(TypeError):
        fast_init(Mutable)


def test_constraint_rows_default_a_max():
    z = np.zeros(1)
    rows = ConstraintRows(ConstraintKind.POSITION, z, z, z[None], z, z, z, z, ("r",))
    assert rows.a_max is None
    assert rows.with_a_max(z).a_max is z
