r"""Render what docs/foxglove_layout.json shows of a bag, as a still image (matplotlib).

Foxglove itself cannot be installed offline here; this draws the same data the layout's 3D
panel draws, from the bag alone: the robot of /robot_description (its visual meshes, loaded
from the file:// URIs) at the /tf link poses twice, the simulator's (grey) and the
controller's estimate under ``estimated/`` (translucent blue), the /controller/markers, and the
plot of h of each row of /controller/constraints. It is not a Foxglove screenshot.

    python scripts/render_viewer_scene.py runs/iva_collision_adaptive_gains/bag \
        --out docs/viewer_scene.png [--time T]   # T: sim time [s]; default: see --help
"""

import argparse
import xml.etree.ElementTree as ET
from pathlib import Path
from urllib.parse import urlparse

import coal
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

LIGHT = np.array([0.4, -0.6, 0.7]) / np.linalg.norm([0.4, -0.6, 0.7])


def _stamp(header) -> float:
    return header.stamp.sec + 1e-9 * header.stamp.nanosec


def read_bag(bag: Path) -> dict:
    """The viewer topics of a bag: description, /tf by prefix, markers, constraint rows."""
    out = {"description": None, "tf": {"": [], "estimated/": []}, "markers": [], "rows": {}}
    topics = ["/robot_description", "/tf", "/controller/markers", "/controller/constraints"]
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic == "/robot_description":
                out["description"] = msg.data
            elif conn.topic == "/tf":
                prefix = "estimated/" if msg.transforms[0].child_frame_id.startswith(
                    "estimated/") else ""
                out["tf"][prefix].append((_stamp(msg.transforms[0].header), msg))
            elif conn.topic == "/controller/markers":
                out["markers"].append((_stamp(msg.markers[0].header), msg))
            else:
                for s in msg.states:
                    out["rows"].setdefault(s.name, []).append((_stamp(msg.header), s.h,
                                                              s.safety_margin))
    return out


def _nearest(series, t):
    return min(series, key=lambda item: abs(item[0] - t))[1]


def _transform(xyz: str, rpy: str) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", [float(v) for v in rpy.split()]).as_matrix()
    T[:3, 3] = [float(v) for v in xyz.split()]
    return T


def visual_meshes(urdf: str) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(link, triangles in the link frame (m, 3, 3)) of each visual mesh of a URDF."""
    loader = coal.MeshLoader()
    out = []
    for link in ET.fromstring(urdf).findall("link"):
        for visual in link.findall("visual"):
            mesh = visual.find("geometry/mesh")
            if mesh is None:
                continue
            origin = visual.find("origin")
            T = _transform(origin.get("xyz", "0 0 0"), origin.get("rpy", "0 0 0")) \
                if origin is not None else np.eye(4)
            scale = np.array([float(v) for v in mesh.get("scale", "1 1 1").split()])
            bvh = loader.load(urlparse(mesh.get("filename")).path, scale)
            V = np.asarray(bvh.vertices()) @ T[:3, :3].T + T[:3, 3]
            F = np.array([[t[0], t[1], t[2]] for t in
                          (bvh.tri_indices(i) for i in range(bvh.num_tris))])
            out.append((link.get("name"), V[F]))
    return out


def placed(meshes, tf_msg, prefix: str) -> np.ndarray:
    """The meshes at the link poses of a TFMessage, world triangles (m, 3, 3)."""
    poses = {}
    for t in tf_msg.transforms:
        r, p = t.transform.rotation, t.transform.translation
        poses[t.child_frame_id] = (Rotation.from_quat([r.x, r.y, r.z, r.w]).as_matrix(),
                                   np.array([p.x, p.y, p.z]))
    tris = []
    for link, local in meshes:
        R, p = poses[prefix + link]
        tris.append(local @ R.T + p)
    return np.concatenate(tris)


def shade(tris: np.ndarray, rgb, alpha: float) -> np.ndarray:
    """Lambert-shaded face colours (m, 4)."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    k = 0.45 + 0.55 * np.abs(n @ LIGHT)
    return np.column_stack([np.outer(k, rgb), np.full(len(k), alpha)])


def draw_markers(ax, array) -> None:
    """LINE_LIST, LINE_STRIP and SPHERE_LIST markers, in their per-point colours."""
    for m in array.markers:
        pts = np.array([[p.x, p.y, p.z] for p in m.points])
        if not len(pts):
            continue
        cols = np.array([[c.r, c.g, c.b, c.a] for c in m.colors]) if m.colors else \
            np.tile([m.color.r, m.color.g, m.color.b, m.color.a], (len(pts), 1))
        if m.type == 5:  # LINE_LIST
            segs = pts.reshape(-1, 2, 3)
            ax.add_collection3d(Line3DCollection(segs, colors=cols[0::2], linewidths=2.5,
                                                 zorder=10))
        elif m.type == 4:  # LINE_STRIP
            ax.add_collection3d(Line3DCollection(np.stack([pts[:-1], pts[1:]], axis=1),
                                                 colors=cols[:-1], linewidths=1.5, zorder=10))
        elif m.type == 7:  # SPHERE_LIST
            ax.scatter(*pts.T, c=cols, s=40 * m.scale.x / 0.02, depthshade=False, zorder=11)


def main() -> None:
    """Render and save the image."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bag", type=Path, help="bag folder (run_scenario's <out>/bag)")
    parser.add_argument("--out", type=Path, default=Path("viewer_scene.png"))
    parser.add_argument("--time", type=float, default=None,
                        help="sim time to show [s]; default: when the row that comes closest "
                             "to its bound is first within a quarter of its margin h_d")
    args = parser.parse_args()
    data = read_bag(args.bag)
    if data["description"] is None or not data["tf"][""] or not data["markers"]:
        raise SystemExit(f"{args.bag}: no /robot_description, /tf or /controller/markers")
    rows = {name: np.array([(t, h, hd) for t, h, hd in series])
            for name, series in data["rows"].items()}
    t = args.time
    if t is None:
        series = rows[min(rows, key=lambda n: rows[n][:, 1].min())]
        near = series[:, 1] <= 0.25 * np.nan_to_num(series[:, 2], nan=0.0)
        t = float(series[np.argmax(near) if near.any() else np.argmin(series[:, 1]), 0])
    meshes = visual_meshes(data["description"])
    fig = plt.figure(figsize=(13, 6.5), facecolor="#1e1e24")
    ax = fig.add_axes([0.0, 0.0, 0.6, 0.93], projection="3d", facecolor="#1e1e24")
    true = placed(meshes, _nearest(data["tf"][""], t), "")
    robots = [(true, shade(true, [0.78, 0.78, 0.82], 1.0))]
    if data["tf"]["estimated/"]:
        est = placed(meshes, _nearest(data["tf"]["estimated/"], t), "estimated/")
        robots.append((est, shade(est, [0.25, 0.66, 0.96], 0.25)))
    ax.add_collection3d(Poly3DCollection(np.concatenate([r[0] for r in robots]),
                                         facecolors=np.concatenate([r[1] for r in robots]),
                                         linewidths=0))
    draw_markers(ax, _nearest(data["markers"], t))
    center = true.reshape(-1, 3).mean(axis=0)
    top = float(true[..., 2].max()) + 0.05
    half = 0.4 * top
    ax.set_xlim(center[0] - half, center[0] + half)
    ax.set_ylim(center[1] - half, center[1] + half)
    ax.set_zlim(0.0, top)
    ax.set_box_aspect((1, 1, top / (2 * half)), zoom=1.45)
    ax.view_init(elev=12, azim=-35)
    ax.set_axis_off()
    fig.text(0.02, 0.95, f"3D: /robot_description at /tf (grey: simulator, blue: estimated/), "
             f"/controller/markers; t = {t:.2f} s", color="w", fontsize=9)
    plot = fig.add_axes([0.66, 0.12, 0.31, 0.76], facecolor="#25252d")
    for k, (name, series) in enumerate(sorted(rows.items())):
        plot.plot(series[:, 0], 1e3 * series[:, 1], ("-", "--", ":", "-.")[k % 4],
                  label=f"h {name}", lw=1.4)
    first = next(iter(rows.values()))
    plot.plot(first[:, 0], 1e3 * first[:, 2], ":", color="#9c9c9c", lw=1, label="h_d")
    plot.axhline(0.0, color="#e15759", lw=0.8)
    plot.axvline(t, color="w", lw=0.6, alpha=0.6)
    plot.set_xlabel("sim time [s]", color="w")
    plot.set_ylabel("h [mm] (/controller/constraints)", color="w")
    plot.tick_params(colors="w")
    plot.legend(fontsize=7, facecolor="#25252d", labelcolor="w")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110, facecolor=fig.get_facecolor())
    print(f"wrote {args.out} (t = {t:.3f} s; rendered with matplotlib, not Foxglove)")


if __name__ == "__main__":
    main()
