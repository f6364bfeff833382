"""A cheaper ``__init__`` for the frozen dataclasses the control cycle makes every step."""

import dataclasses


def fast_init(cls: type) -> type:
    """Give the frozen dataclass ``cls`` an ``__init__`` that stores all its fields at once.

    A frozen dataclass's own ``__init__`` sets each field through ``object.__setattr__``: 1.3 us
    for ten fields against 0.5 us for one ``__dict__.update`` (the cycle makes about twenty of
    these values). Same signature, defaults, immutability and ``dataclasses.replace``; fields
    with a ``default_factory`` or ``init=False``, ``__post_init__`` and ``slots`` are refused.
    Apply it above ``@dataclass(frozen=True)``.
    """
    if not (dataclasses.is_dataclass(cls) and cls.__dataclass_params__.frozen):
        raise TypeError(f"{cls.__name__}: not a frozen dataclass")
    if hasattr(cls, "__post_init__") or "__slots__" in cls.__dict__:
        raise TypeError(f"{cls.__name__}: __post_init__ or slots")
    params, namespace = [], {}
    fields = dataclasses.fields(cls)
    for f in fields:
        if not f.init or f.default_factory is not dataclasses.MISSING:
            raise TypeError(f"{cls.__name__}.{f.name}: init=False or a default_factory")
        if f.default is dataclasses.MISSING:
            params.append(f.name)
        else:
            namespace[f"_default_{f.name}"] = f.default
            params.append(f"{f.name}=_default_{f.name}")
    stored = ", ".join(f"{f.name}={f.name}" for f in fields)
    source = f"def __init__(self, {', '.join(params)}):\n    self.__dict__.update({stored})\n"
    exec(source, namespace)  # noqa: S102 - the source is made of the field names only
    init = namespace["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    cls.__init__ = init
    return cls
