"""Centre of mass inside a convex polygon of the ground plane (eq. 7)."""

from collections.abc import Mapping

import numpy as np

from controller_pkg.constraints.acceleration_capacity import AccelerationCapacity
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


def common_depth(normals: np.ndarray, offsets: np.ndarray) -> float:
    """The depth of the half-planes' intersection: max over p of min_k (n_k^T p - b_k), in [m].

    Negative: no point of the plane is inside every half-plane n_k^T p >= b_k (a linear
    program; capped at 1 m for an unbounded set).
    """
    from scipy.optimize import linprog  # here: only a bound check needs it (0.4 s to import)

    A = np.hstack([-np.asarray(normals, float), np.ones((len(offsets), 1))])
    res = linprog([0.0, 0.0, -1.0], A_ub=A, b_ub=-np.asarray(offsets, float),
                  bounds=[(None, None), (None, None), (None, 1.0)], method="highs")
    return float(res.x[2]) if res.status == 0 else -np.inf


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
    # the paper's activation: a reaching robot's CoM sways 2-3 mm at about 3 Hz about where
    # the QP holds it, and a binding row rests 0.1-0.9 mm inside the edge, which the sway
    # then crosses by up to 3.3 mm; eq. 27's slow pole rests it 1.4-2.5 mm inside
    activation = "margin"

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
        self.region = None

    def keep_within_reach(self, region: "ComPolygon") -> None:
        """Refuse polygons that share no point with ``region`` (the feet's support polygon).

        Configured or moved by bound commands: the CoM cannot get there standing, and a
        constraint that pulls it there drags the robot over (balance keeps ``region``).

        Raises:
            ConstraintDefinitionError: the configured polygon lies outside ``region``.
        """
        self.region = region
        problem = self.unreachable(self.bound.value(0.0))
        if problem is not None:
            raise ConstraintDefinitionError(f"{self.name}.vertices", problem)
        self.bound.check = self.unreachable

    def unreachable(self, offsets: np.ndarray) -> str | None:
        """What is wrong with the polygon of edge ``offsets`` (None: it is reachable)."""
        if common_depth(self.normals, offsets) < 0.0:
            return "the edges cross: the polygon is empty"
        if self.region is None:
            return None
        depth = common_depth(np.vstack([self.normals, self.region.normals]),
                             np.concatenate([offsets, self.region.bound.value(0.0)]))
        if depth < 0.0:
            return (f"the polygon shares no point with the feet's support polygon "
                    f"({self.region.name}: vertices "
                    f"{np.round(self.region.vertices, 3).tolist()} shrunk by "
                    f"{self.region.margin:g} m; about {-2e3 * depth:.0f} mm apart): the CoM "
                    "cannot get there standing")
        return None

    @classmethod
    def from_config(cls, name: str, robot: RobotModel, cfg: Mapping) -> "ComPolygon":
        """Build from ``{vertices: [[x, y], ...] in [m], margin?: 0 [m]}``."""
        check_keys(cfg, ("vertices", "margin"), name)
        if "vertices" not in cfg:
            raise ConstraintDefinitionError(f"{name}.vertices", "required field is missing")
        return cls(name, robot, cfg["vertices"], get_float(cfg, "margin", name, 0.0, low=0.0))

    def achievable_deceleration(self, rows: ConstraintRows,
                                capacity: AccelerationCapacity) -> np.ndarray | None:
        """The ZMP's figure (:meth:`AccelerationCapacity.com_rows`); J's without contacts."""
        a = capacity.com_rows(self.normals)
        return capacity.along(rows.J) if a is None else a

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
