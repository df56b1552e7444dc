"""Physical sanity of a solved grasp (issue 8): is it a power grip the paper would recognise?

From a solved case (`post.regions.read_solved`: result.npz's final node positions, nodal normal
contact force and penetration, the starter deck's REGION_xx skin surfaces) and its summary.json
(ke/ie):

- ``distal_contact``: each finger's distal phalanx (regions 1 thumb, 3 index, 6 middle, 9 ring,
  12 little) carries contact force: the hand closed around the object (``distal_missing``
  names the digits whose distal phalanx does not). The fingers' must press on the object; the
  thumb's on the object or on skin (self contact: the fingers), since the positions it is
  placed at lay it over the fingers, which round a 40 mm handle cover the handle where the
  thumb reaches (``thumb_tip_on``: "handle", "skin" or None);
- ``thumb_side``: where the thumb tip ended across the fingers, along the hand's radial axis +y
  (DESIGN §6): u = (y_thumb − y_middle) / (y_index − y_middle) with y of the final centroids of
  the thumb distal region and of the index / middle finger regions: u ≈ 0 over the middle finger, ≈ 0.5 between index and middle, ≈ 1 over the index,
  beyond ~1.5 on the radial side of the index; ``thumb_position`` names the nearest;
- ``penetration_ok``: the largest skin penetration is below 10 % of the mesh size;
- ``ke_ok``: final kinetic / internal energy below 1e-4;
- ``pressure_ok``: loaded-area mean pressures of the loaded regions within 5–200 kPa (tens of
  kPa) and every peak below 300 kPa.

Recorded, not checked: ``support_force_n``, the net force of the hand on the object, which
whatever holds the object carries: for a fixed handle a median 55 % of the contact force in
the 8 mm matrix (its fingertips and distal palm push it proximally), ~0 for one the hand alone
holds (object_support "held").
"""

import json

import numpy as np

from gripcomfort.post.regions import region_pressures, skin_contact

DISTAL_REGIONS = {"thumb": 1, "index": 3, "middle": 6, "ring": 9, "little": 12}
FINGER_REGIONS = {"index": (3, 4, 5), "middle": (6, 7, 8)}
MEAN_KPA_RANGE = (5.0, 200.0)
PEAK_KPA_MAX = 300.0
PENETRATION_FRACTION = 0.10
KE_RATIO_MAX = 1e-4
# u (see module docstring) at which the thumb is over each finger position
THUMB_U = {"middle": 0.0, "index_middle": 0.5, "index": 1.0, "radial": 2.0}


def thumb_u(node_x, tris, reg):
    """u of the thumb tip across the index (1) and middle (0) fingers, along +y (radial)."""
    def centroid(regions):
        nodes = np.unique(tris[np.isin(reg, regions)])
        return node_x[nodes, 1].mean()
    s_t = centroid([DISTAL_REGIONS["thumb"]])
    s_i, s_m = centroid(FINGER_REGIONS["index"]), centroid(FINGER_REGIONS["middle"])
    return float((s_t - s_m) / (s_i - s_m))


def thumb_position(u):
    """The thumb position whose `THUMB_U` is nearest `u`."""
    return min(THUMB_U, key=lambda p: abs(THUMB_U[p] - u))


def support_force(summary):
    """|net force of the hand on the object| (N) from a summary.json: what holds the object
    carries (a fixed object's support; ~0 in the free directions of a held one). None for a
    summary that does not record it."""
    nets = [i["main_force_n"] for i in summary.get("interfaces", [])
            if not i["self_contact"] and "main_force_n" in i]
    return float(np.linalg.norm(np.sum(nets, axis=0))) if nets else None


def grasp_sanity(case, mesh_size_mm, thumb=None):
    """The sanity checks of one solved case (a `post.regions.SolvedCase`) → dict (JSON-ready);
    ``ok`` is all of them."""
    summary = json.loads((case.directory / "summary.json").read_text())
    node_x, tris, reg = np.asarray(case.res["node_x"]), case.tris, case.tri_region
    stats = region_pressures(node_x, case.force, tris, reg)

    touching = {name: bool(stats[r]["force_n"] > 0) for name, r in DISTAL_REGIONS.items()}
    tip_nodes = np.unique(tris[reg == DISTAL_REGIONS["thumb"]])
    on_skin = skin_contact(case.res)[tip_nodes].sum() > 0
    tip_on = "handle" if touching["thumb"] else ("skin" if on_skin else None)
    touching["thumb"] = tip_on is not None
    u = thumb_u(node_x, tris, reg)
    position = thumb_position(u)
    pen = float(np.max(case.penetration, initial=0.0))
    ke = float(summary["ke_ratio"])
    loaded = {r: s for r, s in stats.items() if s["contact_area_mm2"] > 0}
    means = [s["mean_kpa"] for s in loaded.values()]
    peak = max((s["peak_kpa"] for s in loaded.values()), default=0.0)
    lo, hi = MEAN_KPA_RANGE
    out = {
        "distal_contact": touching,
        "distal_contact_ok": all(touching.values()),
        "distal_missing": [name for name, on in touching.items() if not on],
        "thumb_tip_on": tip_on,
        "thumb_u": u,
        "thumb_position": position,
        "thumb_ok": None if thumb is None else position == thumb,
        "contact_nodes": int((case.force > 0).sum()),
        "max_penetration_mm": pen,          # into the object (not skin into skin)
        "penetration_ok": pen < PENETRATION_FRACTION * float(mesh_size_mm),
        "ke_ratio": ke,
        "ke_ok": ke < KE_RATIO_MAX,
        "loaded_regions": sorted(loaded),
        "mean_kpa_range": [min(means, default=0.0), max(means, default=0.0)],
        "peak_kpa": peak,
        "pressure_ok": bool(means) and lo <= min(means) and max(means) <= hi and peak < PEAK_KPA_MAX,
        "total_force_n": float(sum(s["force_n"] for s in stats.values())),
        "support_force_n": support_force(summary),
    }
    checks = ["distal_contact_ok", "penetration_ok", "ke_ok", "pressure_ok"]
    if thumb is not None:
        checks.append("thumb_ok")
    out["ok"] = all(out[c] for c in checks)
    return out
