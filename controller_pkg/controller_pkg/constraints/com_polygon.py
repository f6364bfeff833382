"""Centre of mass inside a convex polygon of the ground plane (eq. 7)."""

from collections.abc import Mapping

import numpy as np

from controller_pkg.constraints.bound import Bound
from controller_pkg.constraints.constraint import (
    ConstraintGeometry,
    ConstraintKind,
    ConstraintRows,
)
from controller_pkg.constraints.validation import check_keys, get_float
from controller_pkg.errors import ConstraintDefinitionError
from controller_pkg.kinematics import KinematicsState
from controller_pkg.robot_model import RobotModel

#: Range of a bound set at run time [the geometry's unit].
BOUND_LIMITS = (-1.0, 1.0)


class ComPolygon(ConstraintGeometry):
    r"""Keep the CoM's ground projection inside a convex polygon, one row per edge.

    Edge k goes from vertex k to vertex k+1 (vertices sorted counter-clockwise here); ``n_k`` is
    its inward unit normal. The bound of row k is the edge's offset ``n_k^T v_k + margin``, so a
    time-varying bound moves the edge along its normal:

    .. math:: h_k = n_k^T c_{xy} - b_k(t), \quad \ddot h_k = n_k^T J_{com,xy} \dot v
        + n_k^T \ddot c_{xy}|_{\dot v = 0}

    Args:
        name: constraint name.
        robot: the robot model.
        vertices: polygon vertices in world xy in [m], shape (k, 2), k >= 3, convex, either
            orientation.
        margin: shrinks the polygon inwards in [m] (>= 0).
    """

    kind = ConstraintKind.POSITION
    geometry_name = "com_polygon"

    def __init__(self, name: str, robot: RobotModel, vertices, margin: float = 0.0):
        try:
            V = np.asarray(vertices, dtype=float)
        except (TypeError, ValueError):
            raise ConstraintDefinitionError(f"{name}.vertices", "must be [[x, y], ...]") from None
        if V.ndim != 2 or V.shape[1] != 2 or V.shape[0] < 3 or not np.all(np.isfinite(V)):
            raise ConstraintDefinitionError(
                f"{name}.vertices", f"need at least 3 finite [x, y] vertices, got {vertices!r}"
            )
        if not (np.isfinite(margin) and margin >= 0.0):
            raise ConstraintDefinitionError(f"{name}.margin", f"must be >= 0 [m], got {margin}")
        E = np.roll(V, -1, axis=0) - V
        cross = E[:, 0] * np.roll(E, -1, axis=0)[:, 1] - E[:, 1] * np.roll(E, -1, axis=0)[:, 0]
        if np.any(np.linalg.norm(E, axis=1) < 1e-9) or not (
            np.all(cross > 1e-12) or np.all(cross < -1e-12)
        ):
            raise ConstraintDefinitionError(
                f"{name}.vertices", "polygon must be strictly convex with distinct vertices, "
                "listed in order around it"
            )
        if cross[0] < 0.0:  # clockwise: reverse to counter-clockwise
            V = V[::-1].copy()
            E = np.roll(V, -1, axis=0) - V
        N = np.column_stack([-E[:, 1], E[:, 0]]) / np.linalg.norm(E, axis=1)[:, None]
        offsets = np.einsum("ij,ij->i", N, V) + margin
        # the margin must leave a non-empty polygon: the centroid must stay inside
        if np.any(N @ V.mean(axis=0) - offsets <= 0.0):
            raise ConstraintDefinitionError(f"{name}.margin", f"{margin} empties the polygon")
        super().__init__(name, Bound(offsets, name, BOUND_LIMITS))
        self.vertices = V
        self.normals = N
        self._names = tuple(f"edge{k}" for k in range(len(V)))

    @classmethod
    def from_config(cls, name: str, robot: RobotModel, cfg: Mapping) -> "ComPolygon":
        """Build from ``{vertices: [[x, y], ...] in [m], margin?: 0 [m]}``."""
        check_keys(cfg, ("vertices", "margin"), name)
        if "vertices" not in cfg:
            raise ConstraintDefinitionError(f"{name}.vertices", "required field is missing")
        return cls(name, robot, cfg["vertices"], get_float(cfg, "margin", name, 0.0, low=0.0))

    def evaluate(self, robot: RobotModel, kin: KinematicsState, t: float) -> ConstraintRows:
        """Rows at ``kin`` and time ``t`` in [s]; shapes (edges,) and J (edges, nv)."""
        d = kin.data
        N = self.normals
        value = N @ d.com[0][:2]
        b, bd = self.bound.value(t), self.bound.rate(t)
        return ConstraintRows(
            kind=self.kind, h=value - b, hd=N @ d.vcom[0][:2] - bd, J=N @ d.Jcom[:2],
            drift=N @ d.acom[0][:2], value=value, bound=b, bound_rate=bd, row_names=self._names,
        )
