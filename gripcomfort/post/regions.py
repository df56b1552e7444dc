"""Nodal contact pressure → pressure per region of the palm map.

Each skin triangle belongs to one region (0 = none). A node's normal contact force is shared
among the triangles around it in proportion to the third of each triangle's area that the node
carries, so region forces add up to the total contact force exactly, and a node on a border
contributes to both regions. Per region:

- ``force_n``: normal contact force, N;
- ``contact_area_mm2``: area carried by nodes in contact (pressure above the threshold);
- ``mean_kpa``: force / contact area, the mean over the loaded area (what a pressure-sensor
  sheet's loaded cells average to);
- ``peak_kpa``: the largest nodal pressure among the region's nodes.

A pressure-sensor sheet does not see nodal pressures: each cell reports the mean over its
area. With ``averaging_mm`` = ρ > 0 every nodal pressure is first replaced by the area-weighted
mean of the nodal pressures over the disc of radius ρ around the node on the skin (the skin
nodes within a straight distance ρ whose surface faces the same way, normals within 90°, so
that the far side of a finger or a neighbouring finger does not count), and the region
statistics are taken of these sensor pressures (force = sensor pressure × tributary area).
A uniform pressure is left as it is; 0 = off.
"""

import numpy as np

from gripcomfort.units import gpa_to_kpa, kn_to_n, kpa_to_gpa

N_REGIONS = 23
COMFORT_REGIONS = (5, 8, 9, 18, 23)


def triangle_areas(node_x, tris):
    """Areas (mm²) of triangles `tris` (m, 3) on nodes `node_x` (n, 3)."""
    a, b, c = (node_x[tris[:, k]] for k in range(3))
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def node_normals(node_x, tris):
    """Area-weighted unit normals (n, 3) of the nodes of triangles `tris` (zero elsewhere)."""
    a, b, c = (node_x[tris[:, k]] for k in range(3))
    fn = np.cross(b - a, c - a)                                     # 2 × area × unit normal
    out = np.zeros_like(node_x, dtype=float)
    for k in range(3):
        np.add.at(out, tris[:, k], fn)
    norm = np.linalg.norm(out, axis=1)
    return np.divide(out, norm[:, None], out=np.zeros_like(out), where=norm[:, None] > 0)


def sensor_average(node_x, node_p_kpa, node_area, tris, radius_mm):
    """Nodal pressure averaged over a disc of `radius_mm` on the skin (area-weighted).

    p̄_i = Σ_j A_j p_j / Σ_j A_j over the skin nodes j with |x_j − x_i| <= radius and
    n_i · n_j > 0 (A_j tributary areas, n unit nodal normals). Nodes off the skin keep p.
    """
    from scipy.sparse import csr_matrix
    from scipy.spatial import cKDTree

    p = np.asarray(node_p_kpa, float)
    if radius_mm <= 0:
        return p.copy()
    skin = np.flatnonzero(node_area > 0)
    x = node_x[skin]
    pairs = cKDTree(x).query_pairs(radius_mm, output_type="ndarray")
    normals = node_normals(node_x, tris)[skin]
    same_side = np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]]) > 0
    pairs = pairs[same_side]
    n = len(skin)
    rows = np.concatenate([pairs[:, 0], pairs[:, 1], np.arange(n)])
    cols = np.concatenate([pairs[:, 1], pairs[:, 0], np.arange(n)])
    W = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))     # disc membership
    a = node_area[skin]
    out = p.copy()
    out[skin] = (W @ (a * p[skin])) / (W @ a)
    return out


def region_pressures(node_x, node_normal_force, tris, tri_region, *, threshold_kpa=0.5,
                     n_regions=N_REGIONS, averaging_mm=0.0):
    """Pressure statistics per region.

    Parameters
    ----------
    node_x : (n, 3) float, mm — node positions (the configuration where areas are measured).
    node_normal_force : (n,) float, kN — normal contact force magnitude per node.
    tris : (m, 3) int — skin triangles (node indices).
    tri_region : (m,) int — region of each triangle, 1..n_regions, 0 for none.
    threshold_kpa : nodes with a pressure at or below this are not "loaded".
    averaging_mm : radius of the sensor cell (see the module docstring); 0 = nodal pressures.

    Returns
    -------
    dict region → {"force_n", "contact_area_mm2", "mean_kpa", "peak_kpa"}, every region
    1..n_regions present (zeros where nothing touches).
    """
    node_x = np.asarray(node_x, float)
    force = np.asarray(node_normal_force, float)
    tris = np.asarray(tris, np.int64)
    tri_region = np.asarray(tri_region, np.int64)
    third = triangle_areas(node_x, tris) / 3.0                      # (m,) area per corner
    node_area = np.bincount(tris.ravel(), np.repeat(third, 3), minlength=len(node_x))
    with np.errstate(divide="ignore", invalid="ignore"):
        node_p_kpa = np.where(node_area > 0, gpa_to_kpa(force / node_area), 0.0)
    if averaging_mm > 0:
        node_p_kpa = sensor_average(node_x, node_p_kpa, node_area, tris, averaging_mm)
        force = np.where(node_area > 0, kpa_to_gpa(node_p_kpa) * node_area, force)
    loaded = node_p_kpa > threshold_kpa

    corner_node = tris.ravel()
    corner_region = np.repeat(tri_region, 3)
    corner_area = np.repeat(third, 3)
    share = np.divide(corner_area, node_area[corner_node], out=np.zeros_like(corner_area),
                      where=node_area[corner_node] > 0)
    corner_force = share * force[corner_node]
    size = n_regions + 1
    region_force = np.bincount(corner_region, corner_force, minlength=size)
    region_area = np.bincount(corner_region, corner_area * loaded[corner_node], minlength=size)
    region_peak = np.zeros(size)
    np.maximum.at(region_peak, corner_region, node_p_kpa[corner_node])

    out = {}
    for r in range(1, size):
        area = region_area[r]
        out[r] = {"force_n": float(kn_to_n(region_force[r])),
                  "contact_area_mm2": float(area),
                  "mean_kpa": float(gpa_to_kpa(region_force[r] / area)) if area > 0 else 0.0,
                  "peak_kpa": float(region_peak[r])}
    return out


def nodal_pressure_kpa(node_x, node_normal_force, tris):
    """Nodal pressure (kPa) = normal force / tributary area (⅓ of the adjacent triangles)."""
    third = triangle_areas(node_x, tris) / 3.0
    node_area = np.bincount(np.asarray(tris).ravel(), np.repeat(third, 3), minlength=len(node_x))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(node_area > 0, gpa_to_kpa(np.asarray(node_normal_force) / node_area), 0.0)


def deck_region_triangles(deck, node_index):
    """Skin triangles (node indices) and their region from a deck's REGION_NN /SURF/SEG cards.

    node_index : mapping node id → index into the result arrays.
    """
    tris, region = [], []
    for card in deck.find("/SURF/SEG"):
        if card.title.startswith("REGION_"):
            r = int(card.title.split("_")[1])
            for seg in card.items:
                tris.append([node_index[int(n)] for n in seg[1:4]])
                region.append(r)
    return np.array(tris, dtype=np.int64).reshape(-1, 3), np.array(region, dtype=np.int64)
