"""The 23-region palmar skin map (DESIGN §6) from the rules in gripcomfort/data/regions.toml.

The paper's own map is not published; this one is ours, defined by anatomy so that it scales.
"""

import tomllib
from importlib import resources

import numpy as np

from gripcomfort.hand.skeleton import FINGERS


def load_rules(path=None):
    if path is None:
        text = resources.files("gripcomfort.data").joinpath("regions.toml").read_text()
    else:
        with open(path) as fh:
            text = fh.read()
    data = tomllib.loads(text)
    ids = [r["id"] for r in data["region"]]
    if sorted(ids) != list(range(1, 24)):
        from gripcomfort import InputError
        raise InputError(f"regions: expected ids 1..23, got {sorted(ids)}", path=path)
    return data


def face_geometry(X, F):
    P = X[F]
    c = P.mean(axis=1)
    n = np.cross(P[:, 1] - P[:, 0], P[:, 2] - P[:, 0])
    area = 0.5 * np.linalg.norm(n, axis=1)
    n = n / np.maximum(2 * area, 1e-30)[:, None]
    return c, n, area


def assign_regions(skel, geom, X, F, rules=None):
    """Region id (0 = none, 1..23) of every skin face, in the flat posture."""
    rules = rules or load_rules()
    R = rules["rules"]
    HL, HB = skel.dims.hand_length, skel.dims.breadth
    seg = skel.segments
    c, n, _ = face_geometry(X, F)
    D = geom.segment_distances(c)  # segments..., palm
    names = geom.seg_names
    nearest = np.argmin(D[:, :-1], axis=1)
    near_name = np.array(names)[nearest]
    cos_min = R["palmar_min_cos"]
    palmar_z = n[:, 2] >= cos_min
    pad = skel.thumb_frame[1]
    palmar_thumb = n @ pad >= cos_min
    region = np.zeros(len(F), np.int64)
    co = skel.palm["crease_offset"]
    crease = {f: seg[f"{f}_prox"].start[0] + co for f in FINGERS}
    yax = np.array([seg[f"{f}_prox"].start[1] for f in FINGERS])  # radial -> ulnar
    by_seg = {r["segment"]: r["id"] for r in rules["region"] if "segment" in r}
    # fingers
    on_finger = np.zeros(len(F), bool)
    for f in FINGERS:
        sel = np.char.startswith(near_name, f + "_") & ~np.char.endswith(near_name, "_meta")
        sel &= c[:, 0] > crease[f]
        on_finger |= sel
        for part in ("prox", "mid", "dist"):
            m = sel & (near_name == f"{f}_{part}") & palmar_z
            region[m] = by_seg[f"{f}_{part}"]
    # thumb phalanges: nearest capsule is the thumb phalanx and the face is on its pad side
    thumb_ph = (near_name == "thumb_prox") | (near_name == "thumb_dist")
    thumb_ph &= D[np.arange(len(F)), nearest] < D[:, -1] - 1.0  # clear of the thenar web
    for part in ("prox", "dist"):
        m = thumb_ph & (near_name == f"thumb_{part}") & palmar_thumb
        region[m] = by_seg[f"thumb_{part}"]
    # palm: palmar faces that are not on a finger or thumb phalanx, distal of the wrist crease
    palm = palmar_z & ~on_finger & ~thumb_ph & (c[:, 0] >= 0.0)
    # Voronoi in y among the finger axes (mid-lines between neighbours)
    mids = 0.5 * (yax[:-1] + yax[1:])
    fi = np.searchsorted(-mids, -c[:, 1])  # 0 index .. 3 little
    x_mcp = np.array([seg[f"{f}_prox"].start[0] for f in FINGERS])
    band0 = x_mcp[fi] - R["distal_palm_start_hl"] * HL
    zones = {}
    distal = palm & (c[:, 0] >= band0)
    zones["distal_palm"] = distal
    rest = palm & ~distal
    # thenar line from the wrist to the index MCP axis
    xa, ya = 0.0, R["thenar_wrist_hb"] * HB
    xb, yb = x_mcp[0] - R["thenar_end_hl"] * HL, yax[0]
    y_line = ya + (c[:, 0] - xa) * (yb - ya) / (xb - xa)
    thenar = rest & ((c[:, 1] > y_line) | (near_name == "thumb_meta") & palmar_thumb & (c[:, 1] > 0))
    hyp = rest & ~thenar & (c[:, 1] < mids[2])
    central = rest & ~thenar & ~hyp
    x_split_th = xb * R["thenar_split"]
    x_split_hy = (x_mcp[3] - R["distal_palm_start_hl"] * HL) * R["hypothenar_split"]
    for r in rules["region"]:
        if "zone" not in r:
            continue
        z = r["zone"]
        if z == "distal_palm":
            m = distal & (fi == FINGERS.index(r["finger"]))
        elif z == "thenar":
            m = thenar & ((c[:, 0] >= x_split_th) if r["part"] == "distal" else (c[:, 0] < x_split_th))
        elif z == "hypothenar":
            m = hyp & ((c[:, 0] >= x_split_hy) if r["part"] == "distal" else (c[:, 0] < x_split_hy))
        else:
            m = central
        region[m] = r["id"]
    return region


def region_names(rules=None):
    rules = rules or load_rules()
    return {r["id"]: r["name"] for r in rules["region"]}


def region_label_points(X, F, region):
    """{r: (3,)} where to write each region's number: the median of its faces' centres (a
    point inside even a curved region)."""
    c = np.asarray(X)[np.asarray(F)].mean(axis=1)
    region = np.asarray(region)
    return {int(r): np.median(c[region == r], axis=0) for r in np.unique(region[region > 0])}
