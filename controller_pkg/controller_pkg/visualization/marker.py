"""A viewer-agnostic marker (the fields of visualization_msgs/Marker the controller uses)."""

import enum
from dataclasses import dataclass

import numpy as np

#: Colours [r, g, b, a] in [0, 1].
VIOLATED = (1.0, 0.0, 1.0, 1.0)  # magenta: h < 0
FEASIBLE = (0.1, 0.8, 0.2, 1.0)  # green: h >= margin (or h > 0 without a margin)
NEUTRAL = (0.2, 0.6, 1.0, 1.0)   # blue: things without an h (CoM, targets)


class MarkerKind(enum.IntEnum):
    """Marker shapes; the values are visualization_msgs/Marker's type constants."""

    CUBE = 1
    SPHERE = 2
    LINE_STRIP = 4
    LINE_LIST = 5
    SPHERE_LIST = 7
    TRIANGLE_LIST = 11


@dataclass(frozen=True)
class Marker:
    """One marker in the world frame.

    Attributes:
        namespace: marker namespace (the constraint's name, or ``com``, ``support_polygon``).
        id: id within the namespace.
        kind: the shape.
        scale: [m], shape (3,) (line width in x for lines, diameters for spheres).
        color: [r, g, b, a], shape (4,), for the whole marker.
        position: pose position in [m], shape (3,) (points are relative to the pose).
        orientation: pose quaternion xyzw, shape (4,).
        points: vertices in [m], shape (k, 3), for lines, lists and triangles (else empty).
        colors: one colour per point, shape (k, 4), or empty (the marker's colour).
    """

    namespace: str
    id: int
    kind: MarkerKind
    scale: tuple[float, float, float]
    color: tuple[float, float, float, float]
    position: np.ndarray
    orientation: np.ndarray
    points: np.ndarray
    colors: np.ndarray


_IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
_NONE = np.zeros((0, 3))


def world_marker(namespace: str, id: int, kind: MarkerKind, scale, color, points=_NONE,
                 colors=None) -> Marker:
    """A marker whose points are world coordinates (identity pose)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    cols = np.zeros((0, 4)) if colors is None else np.asarray(colors, dtype=float).reshape(-1, 4)
    return Marker(namespace, id, kind, tuple(float(s) for s in scale), tuple(color),
                  np.zeros(3), _IDENTITY, pts, cols)


def h_colors(h: np.ndarray, margin: np.ndarray) -> np.ndarray:
    r"""Colour of each row by its constraint value h, shape (m, 4).

    Magenta when violated (h < 0); from red at the bound (h = 0) to green at the activation
    margin (h >= h_d) where the formulation has one; green when h > 0 and it has none:

    .. math:: s = \mathrm{clip}(h / h_d, 0, 1), \quad \text{rgb} = (1 - s, 0.8 s, 0.1)

    Args:
        h: constraint values, shape (m,) (>= 0 feasible).
        margin: activation margins h_d, shape (m,) (NaN or <= 0: none).
    """
    h = np.asarray(h, dtype=float)
    margin = np.asarray(margin, dtype=float)
    has = np.isfinite(margin) & (margin > 0)
    s = np.where(has, np.clip(h / np.where(has, margin, 1.0), 0.0, 1.0), (h > 0).astype(float))
    out = np.column_stack([1.0 - s, 0.8 * s, np.full_like(s, 0.1), np.ones_like(s)])
    out[~(h >= 0)] = VIOLATED  # NaN counts as violated: it is not known to hold
    return out
