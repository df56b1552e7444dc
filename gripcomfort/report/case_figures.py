"""Figures of one solved case: the contact pressure on the unrolled palm (like the paper's
Figure 13) and the final posture round the object (like its Figure 9). PNG, matplotlib Agg.

The pressure map is drawn on the hand's flat posture, the palm and fingers laid open, seen from
the palm: the pre-grasp posture and the grasp only move the nodes, so each skin node keeps its
place on the map. The posture is drawn as an orthographic projection of the final skin and the
object's surface (painter's order, Lambert shading), with the skin in contact coloured by its
pressure on the same scale as the map.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.cm import ScalarMappable  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.colors import Normalize  # noqa: E402

from gripcomfort.hand.regions import region_label_points  # noqa: E402
from gripcomfort.io import atomic_path  # noqa: E402
from gripcomfort.post.regions import LOADED_KPA  # noqa: E402

CMAP = plt.get_cmap("jet")        # the paper's pressure maps use a rainbow scale
UNLOADED = (0.9, 0.9, 0.9, 1.0)
SKIN = np.array([0.93, 0.78, 0.66])
OBJECT = np.array([0.55, 0.6, 0.7])


def _edges(tris):
    """Unique edges of triangles (k, 2), the edge of each triangle corner's side (3m,) and how
    many triangles share each edge (k,)."""
    edges = np.sort(np.asarray(tris, np.int64)[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    uniq, inv, count = np.unique(edges, axis=0, return_inverse=True, return_counts=True)
    return uniq, inv.ravel(), count


def _long_axis(points):
    return np.linalg.svd(points - points.mean(axis=0), full_matrices=False)[2][0]


def region_borders(tris, tri_region):
    """(k, 2) node pairs of the edges where two regions meet or a region ends (region 0, the
    skin outside the map, has no borders of its own)."""
    uniq, inv, count = _edges(tris)
    reg = np.repeat(np.asarray(tri_region, np.int64), 3)
    lo = np.full(len(uniq), np.iinfo(np.int64).max)
    hi = np.full(len(uniq), np.iinfo(np.int64).min)
    np.minimum.at(lo, inv, reg)
    np.maximum.at(hi, inv, reg)
    return uniq[((count == 1) | (lo != hi)) & (hi > 0)]     # not between unmapped triangles


def _norm(node_p_kpa, vmax):
    top = float(np.max(node_p_kpa, initial=0.0)) if vmax is None else float(vmax)
    return Normalize(0.0, max(top, 1.0))


def _save(fig, path):
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=130, bbox_inches="tight")
    plt.close(fig)
    return path


def pressure_map(flat_x, tris, tri_region, node_p_kpa, path, title="", vmax=None):
    """Nodal contact pressure (kPa) on the palmar skin of the flat hand, region borders and
    numbers; seen from the palm, fingers up, radial side on the left (as `hand.png`)."""
    flat_x, tris = np.asarray(flat_x, float), np.asarray(tris, np.int64)
    tri_region = np.asarray(tri_region)
    order = np.argsort(flat_x[tris, 2].mean(axis=1))          # palmar skin drawn last
    uv = np.stack([-flat_x[:, 1], flat_x[:, 0]], axis=1)
    norm = _norm(node_p_kpa, vmax)
    fig, ax = plt.subplots(figsize=(6.4, 8.0))
    ax.add_collection(PolyCollection(uv[tris[order]], facecolors=UNLOADED, edgecolors="none"))
    loaded = tris[(np.asarray(node_p_kpa)[tris] > LOADED_KPA).any(axis=1) & (tri_region > 0)]
    if len(loaded):
        ax.tripcolor(uv[:, 0], uv[:, 1], loaded, np.asarray(node_p_kpa, float), cmap=CMAP,
                     norm=norm, shading="gouraud")
    border = region_borders(tris, tri_region)
    ax.add_collection(LineCollection(uv[border], colors="k", linewidths=0.7))
    for r, pos in region_label_points(flat_x, tris, tri_region).items():
        ax.text(-pos[1], pos[0], str(r), ha="center", va="center", fontsize=8,
                bbox=dict(boxstyle="round,pad=0.12", fc="white", alpha=0.7, lw=0))
    ax.set_xlim(uv[tris, 0].min() - 5, uv[tris, 0].max() + 5)
    ax.set_ylim(uv[tris, 1].min() - 5, uv[tris, 1].max() + 5)
    ax.set_aspect("equal")
    ax.set_axis_off()
    fig.colorbar(ScalarMappable(norm, CMAP), ax=ax, shrink=0.6, label="contact pressure (kPa)")
    ax.set_title(title or "contact pressure on the unrolled palm", fontsize=10)
    return _save(fig, path)


def _view(v, up):
    v = np.asarray(v, float) / np.linalg.norm(v)
    if abs(np.dot(up, v)) > 0.99:                              # looking along `up`
        up = np.roll(up, 1)
    up = np.asarray(up, float) - (np.dot(up, v)) * v
    up /= np.linalg.norm(up)
    return np.cross(up, v), up, v                              # screen right, screen up, depth


def end_caps(x, tris):
    """An open tube's end discs: (x with one centre node per open end, fan triangles). A closed
    surface (an STL handle) has no open ends and gets none."""
    uniq, _, count = _edges(tris)
    rim = uniq[count == 1]
    if not len(rim):
        return x, np.zeros((0, 3), np.int64)
    nodes = x[np.unique(tris)]
    side = (x[rim].mean(axis=1) - nodes.mean(axis=0)) @ _long_axis(nodes) > 0
    x, caps = np.asarray(x, float), []
    for end in (False, True):
        ring = rim[side == end]
        if len(ring):
            x = np.vstack([x, x[np.unique(ring)].mean(axis=0)])
            caps.append(np.column_stack([ring, np.full(len(ring), len(x) - 1)]))
    return x, np.concatenate(caps)


def _draw(ax, x, faces, base, alpha, light, frame):
    """Faces in painter's order with Lambert shading; `base` (m, 3) their colours."""
    right, up, v = frame
    p = x[faces]
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    shade = light + (1.0 - light) * np.abs(n @ v)
    rgba = np.concatenate([np.clip(base * shade[:, None], 0, 1), alpha[:, None]], axis=1)
    order = np.argsort(p.mean(axis=1) @ v)
    uv = np.stack([p @ right, p @ up], axis=-1)
    ax.add_collection(PolyCollection(uv[order], facecolors=rgba[order], edgecolors="none"))
    return uv


def posture(node_x, skin_tris, object_tris, node_p_kpa, path, title="", vmax=None):
    """The final posture in two views: along the object's long axis from its radial end, and
    from the palm side through the (half transparent) object."""
    skin_tris = np.asarray(skin_tris, np.int64)
    x, caps = end_caps(np.asarray(node_x, float), object_tris)
    object_tris = np.concatenate([np.asarray(object_tris, np.int64), caps])
    axis = _long_axis(x[np.unique(object_tris)])
    axis = axis if axis[1] >= 0 else -axis                     # the viewer on the radial side
    norm = _norm(node_p_kpa, vmax)
    value = np.asarray(node_p_kpa)[skin_tris].mean(axis=1)
    skin = np.where((value > LOADED_KPA)[:, None], CMAP(norm(value))[:, :3], SKIN)
    faces = np.concatenate([skin_tris, object_tris])
    base = np.concatenate([skin, np.tile(OBJECT, (len(object_tris), 1))])
    fig, axes = plt.subplots(1, 2, figsize=(11.0, 5.6))
    views = ((axis, (0.0, 0.0, 1.0), "along the handle, from its radial end"),
             ((0.0, 0.0, 1.0), (1.0, 0.0, 0.0), "from the palm side, fingers up"))
    for ax, (v, up, label) in zip(axes, views):
        alpha = np.concatenate([np.ones(len(skin_tris)),
                                np.full(len(object_tris), 0.35 if v[2] > 0.5 else 0.6)])
        uv = _draw(ax, x, faces, base, alpha, 0.35, _view(v, up))
        ax.set_xlim(uv[..., 0].min() - 5, uv[..., 0].max() + 5)
        ax.set_ylim(uv[..., 1].min() - 5, uv[..., 1].max() + 5)
        ax.set_aspect("equal")
        ax.set_axis_off()
        ax.set_title(label, fontsize=9)
    fig.colorbar(ScalarMappable(norm, CMAP), ax=axes, shrink=0.7, label="contact pressure (kPa)")
    fig.suptitle(title or "final posture", fontsize=10)
    return _save(fig, path)
