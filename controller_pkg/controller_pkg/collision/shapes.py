"""Geometry builders: convex hulls, meshes and primitives for python-fcl and coal.

Meshes become convex hulls built with coal's ``buildConvexHull(True, "Qt")`` (its
``buildConvexRepresentation`` does not compute a hull), or BVH meshes. Primitive shapes (box,
sphere, cylinder, capsule) map onto their fcl counterparts; coal uses the model's own.
"""

import coal
import fcl
import numpy as np

#: Shapes a mesh can be turned into.
SHAPES = ("convex", "bvh")


def convex_hull(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, coal.ConvexBase]:
    """Convex hull of a point cloud with coal (qhull "Qt").

    Returns:
        (points (k, 3), triangles (f, 3), the coal hull made of them).
    """
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(0, len(vertices))
    bvh.addVertices(np.ascontiguousarray(vertices, dtype=float))
    bvh.endModel()
    bvh.buildConvexHull(True, "Qt")
    hull = bvh.convex
    points = np.array(hull.points(), dtype=float)
    tris = np.array(
        [[hull.polygons(i)[k] for k in range(3)] for i in range(hull.num_polygons)], dtype=int
    )
    return points, tris, hull


def fcl_convex(points: np.ndarray, triangles: np.ndarray) -> fcl.Convex:
    """An ``fcl.Convex`` from hull points (k, 3) and triangles (f, 3)."""
    faces = np.hstack([np.full((len(triangles), 1), 3), triangles]).ravel()
    return fcl.Convex(np.ascontiguousarray(points), len(triangles), faces)


def fcl_bvh(vertices: np.ndarray, triangles: np.ndarray) -> fcl.BVHModel:
    """An ``fcl.BVHModel`` mesh from vertices (k, 3) and triangles (f, 3)."""
    bvh = fcl.BVHModel()
    bvh.beginModel(len(vertices), len(triangles))
    bvh.addSubModel(np.ascontiguousarray(vertices), np.ascontiguousarray(triangles))
    bvh.endModel()
    return bvh


def coal_bvh(vertices: np.ndarray, triangles: np.ndarray) -> coal.BVHModelOBBRSS:
    """A coal BVH mesh from vertices (k, 3) and triangles (f, 3)."""
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(triangles), len(vertices))
    bvh.addVertices(np.ascontiguousarray(vertices, dtype=float))
    bvh.addTriangles(np.ascontiguousarray(triangles, dtype=np.int64))
    bvh.endModel()
    return bvh


def mesh_arrays(geom) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (k, 3) and triangles (f, 3) of a coal BVH or Convex geometry."""
    if isinstance(geom, coal.BVHModelBase):
        verts = np.array(geom.vertices(), dtype=float)
        tris = np.array(
            [[geom.tri_indices(i)[k] for k in range(3)] for i in range(geom.num_tris)], dtype=int
        )
        return verts, tris
    verts = np.array(geom.points(), dtype=float)
    tris = np.array(
        [[geom.polygons(i)[k] for k in range(3)] for i in range(geom.num_polygons)], dtype=int
    )
    return verts, tris


def fcl_primitive(geom):
    """The fcl counterpart of a coal primitive, or None."""
    if isinstance(geom, coal.Box):
        return fcl.Box(*(2.0 * np.asarray(geom.halfSide)))
    if isinstance(geom, coal.Sphere):
        return fcl.Sphere(geom.radius)
    if isinstance(geom, coal.Cylinder):
        return fcl.Cylinder(geom.radius, 2.0 * geom.halfLength)
    if isinstance(geom, coal.Capsule):
        return fcl.Capsule(geom.radius, 2.0 * geom.halfLength)
    return None
