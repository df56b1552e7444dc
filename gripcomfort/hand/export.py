"""Write a hand model: hand.vtu, skin.stl, hand.png, hand.json (DESIGN §12)."""

from pathlib import Path

import numpy as np

from gripcomfort.io import atomic_path, write_json
from gripcomfort.hand.regions import region_label_points, region_names

PART_IDS = {"skin": 1, "fat": 2, "bone": 3}
PAPER_TABLE2 = {  # reference values printed beside ours, never our output
    "p5": {"skin": (5052, 2543), "fat": (34689, 8997), "bones": (16550, 5422)},
    "p50": {"skin": (5472, 2749), "fat": (36801, 9456), "bones": (17667, 5800)},
    "p95": {"skin": (5880, 2953), "fat": (42040, 10686), "bones": (19118, 6028)},
}


def hand_json(model, requested=None, source=None):
    counts = model.counts()
    regions = region_names()
    return {
        "source": source or "dims",
        "requested": requested or {"palm_length": model.dims.palm_length,
                                   "finger_length": model.dims.finger_length,
                                   "breadth": model.dims.breadth},
        "measured": model.measured,
        "measurement": "palm/finger length: x distance between landmark nodes; breadth: y "
                       "distance (caliper, flat posture); *_straight: Euclidean distances",
        "mesh_size_mm": model.mesh_size,
        "landmarks": {k: int(v) for k, v in model.landmarks.items()},
        "node_ids": "0-based point indices of hand.vtu (add 1 for Radioss node ids)",
        "frame": "origin mid distal wrist crease, +x distal, +y radial, +z palmar (DESIGN §6); "
                 "for a right hand this triple is left-handed, so in right-handed viewers the "
                 "mesh appears as a left hand (mirror image); see hand/skeleton.py",
        "landmark_positions": {k: model.node_x[v].round(4).tolist() for k, v in model.landmarks.items()},
        "counts": counts,
        "paper_table2_reference": PAPER_TABLE2,
        "quality": model.quality,
        "wrist_cut_nodes": model.cut_nodes.tolist(),
        "bones": model.bones,
        "bone_node_counts": [int(len(b)) for b in model.bone_nodes],
        "joints": [j.to_dict() for j in model.joints],
        "regions": {str(k): v for k, v in regions.items()},
        "skin_region": model.skin_region.tolist(),
        "vtu_cells": "cell blocks in order: skin triangles, fat tetrahedra, bone tetrahedra; "
                     "cell data part (1 skin, 2 fat, 3 bone), region (skin), bone (bone index, -1)",
    }


def write_vtu(model, path):
    import meshio
    ns, nf, nb = len(model.skin_tris), len(model.fat_tets), len(model.bone_tets)
    cells = [("triangle", model.skin_tris), ("tetra", model.fat_tets), ("tetra", model.bone_tets)]
    data = {
        "part": [np.full(ns, 1), np.full(nf, 2), np.full(nb, 3)],
        "region": [model.skin_region, np.zeros(nf, int), np.zeros(nb, int)],
        "bone": [np.full(ns, -1), np.full(nf, -1), model.bone_of_tet],
    }
    m = meshio.Mesh(model.node_x, cells, cell_data=data)
    with atomic_path(path) as tmp:
        meshio.write(tmp, m, file_format="vtu")


def write_stl(model, path):
    import trimesh
    tm = trimesh.Trimesh(model.node_x, model.skin_tris, process=False)
    with atomic_path(path) as tmp:
        tm.export(tmp, file_type="stl")


def write_png(model, path):
    """The hand seen from the palm (+z toward the viewer), regions coloured and numbered."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PolyCollection

    X, F, reg = model.node_x, model.skin_tris, model.skin_region
    # view from the palm: looking down -z, so show (-y, x)? Radial (+y) then appears on the left
    # for a right hand seen palm-up with fingers up: screen u = -y, v = x.
    P = X[F]
    zc = P[:, :, 2].mean(axis=1)
    order = np.argsort(zc)  # painter: dorsal first, palmar on top
    uv = np.stack([-P[:, :, 1], P[:, :, 0]], axis=-1)[order]
    r = reg[order]
    # 23 distinct colours: tab20 without its greys, then Dark2; unassigned skin pale grey
    tab, dark = plt.get_cmap("tab20"), plt.get_cmap("Dark2")
    cols = [tab(i) for i in range(20) if i not in (14, 15)] + [dark(i) for i in range(5)]
    colors = np.array([(0.93, 0.93, 0.93, 1.0)] * len(r))
    ids = np.arange(1, 24)
    palette = {i: cols[i - 1] for i in ids}
    for i in ids:
        colors[r == i] = palette[i]
    fig, ax = plt.subplots(figsize=(7, 9), dpi=130)
    ax.add_collection(PolyCollection(uv, facecolors=colors, edgecolors=(0, 0, 0, 0.15),
                                     linewidths=0.2))
    for i, pos in region_label_points(X, F, reg).items():
        ax.text(-pos[1], pos[0], str(i), ha="center", va="center", fontsize=9,
                fontweight="bold", bbox=dict(boxstyle="round,pad=0.15", fc="white", alpha=0.8))
    ax.set_xlim(uv[..., 0].min() - 5, uv[..., 0].max() + 5)
    ax.set_ylim(uv[..., 1].min() - 5, uv[..., 1].max() + 5)
    ax.set_aspect("equal")
    ax.set_xlabel("-y (mm)   (radial side on the left)")
    ax.set_ylabel("x (mm), distal up")
    d = model.dims
    ax.set_title(f"palmar view, regions 1-23 (map is ours; the paper's is unpublished)\n"
                 f"palm {d.palm_length:.1f}, finger {d.finger_length:.1f}, "
                 f"breadth {d.breadth:.1f} mm, mesh {model.mesh_size:g} mm", fontsize=9)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", bbox_inches="tight")
    plt.close(fig)


def write_all(model, out_dir, requested=None, source=None):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_vtu(model, out / "hand.vtu")
    write_stl(model, out / "skin.stl")
    write_png(model, out / "hand.png")
    write_json(out / "hand.json", hand_json(model, requested, source))
    return [out / n for n in ("hand.vtu", "skin.stl", "hand.png", "hand.json")]
