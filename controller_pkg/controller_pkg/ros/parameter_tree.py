"""ROS parameters (flat, dotted names) <-> the library's nested configuration dict.

A params file nests the controller configuration under the node's ``ros__parameters``
(``tasks: {right_hand: {type: frame_position, ...}}``); ROS flattens it into dotted names
(``tasks.right_hand.type``). ROS has no null: an empty string stands for "not given" (for a
task target: hold the current one).
"""

import array

#: Top-level keys of the library's configuration (see ``controller_pkg.config``).
CONFIG_PREFIXES = ("dt", "integration", "estimator", "qp", "contacts", "tasks", "constraints")


def _plain(value):
    if isinstance(value, array.array):
        return value.tolist()
    if isinstance(value, tuple):
        return list(value)
    if value == "":
        return None
    return value


def unflatten(flat: dict) -> dict:
    """``{"a.b.c": 1}`` -> ``{"a": {"b": {"c": 1}}}``; a name clash raises ValueError."""
    tree: dict = {}
    for name in sorted(flat):
        node = tree
        parts = name.split(".")
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ValueError(f"parameter {name}: '{part}' is both a value and a group")
            node = child
        if isinstance(node.get(parts[-1]), dict):
            raise ValueError(f"parameter {name} is both a value and a group")
        node[parts[-1]] = _plain(flat[name])
    return tree


def flatten(tree: dict, prefix: str = "") -> dict:
    """``{"a": {"b": 1}}`` -> ``{"a.b": 1}`` (the inverse of :func:`unflatten`)."""
    out = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out
