"""ROS parameters (flat, dotted names) <-> the library's nested configuration dict.

A params file nests the controller configuration under the node's ``ros__parameters``
(``tasks: {right_hand: {type: frame_position, ...}}``); ROS flattens it into dotted names
(``tasks.right_hand.type``). ROS has no null: an empty string stands for "not given" (for a
task target: hold the current one). ROS lists are flat: the fields that the library takes as
lists of pairs (``pairs``: body names, ``vertices``: x y) are written flat and regrouped by two
(``pairs: [WAIST_R_S, R_ELBOW_P_S, WAIST_R_S, L_ELBOW_P_S]``).
"""

import array

from controller_pkg.config import CONFIG_KEYS

#: Fields given flat in ROS parameters and regrouped by two for the library.
PAIRED_FIELDS = ("pairs", "vertices")

#: Top-level keys of the library's configuration (see ``controller_pkg.config``).
CONFIG_PREFIXES = CONFIG_KEYS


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
        value = _plain(flat[name])
        if parts[-1] in PAIRED_FIELDS and isinstance(value, list) and value \
                and not isinstance(value[0], list):
            if len(value) % 2:
                raise ValueError(f"parameter {name}: {len(value)} values, expected pairs")
            value = [value[i:i + 2] for i in range(0, len(value), 2)]
        node[parts[-1]] = value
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
