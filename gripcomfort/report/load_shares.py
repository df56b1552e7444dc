"""Where the solved grasps carried their force, against where the torque estimate assumed it.

The joint torques are estimated from a region force table (`torques.TorqueSet.region_forces_n`:
the set's total force split by published finger shares and our phalanx and palm splits), with
the paper's assumption that at the final posture every joint torque is balanced by contact
forces. A solved grasp consistent with that assumption carries the same shares of its force on
the same parts of the hand. Per part (the thumb, the fingers' distal, middle and proximal
phalanges, the palm):

- assumed: the part's share of the torque set's region forces, averaged over the cases;
- solved: the part's share of the case's contact force (region force = loaded-area mean
  pressure × loaded area, `post.regions.region_pressures`), averaged over the converged cases
  of each diameter. Magnified torques scale every region force alike, so the assumed shares
  hold at every diameter.
"""

import numpy as np

from gripcomfort.torques import HAND_PARTS, REGION_COUNT, load_torque_sets

REGIONS = range(1, REGION_COUNT + 1)
PARTS = {(k if k in ("thumb", "palm") else f"finger {k} phalanges"): rs
         for k, rs in HAND_PARTS.items()}


def load_shares(dataset, sets=None):
    """(headers, rows) of the table above for a dataset with region columns (p{r}_kpa,
    p{r}_area_mm2) and a torque_set column; None if it has not got them."""
    need = ["torque_set", "diameter_mm"] + [f"p{r}_{q}" for r in REGIONS for q in ("kpa",
                                                                                   "area_mm2")]
    if any(c not in dataset.columns for c in need):
        return None
    df = dataset[dataset["converged"].astype(bool)] if "converged" in dataset else dataset
    force = np.stack([df[f"p{r}_kpa"].to_numpy(float) * df[f"p{r}_area_mm2"].to_numpy(float)
                      for r in REGIONS], axis=1)                 # kPa·mm² = mN
    total = force.sum(axis=1)
    df, force, total = df[total > 0], force[total > 0], total[total > 0]
    if not len(df):
        return None
    sets = load_torque_sets() if sets is None else sets
    known = [s in sets.sets for s in df["torque_set"]]
    assumed = {}
    for sid in df["torque_set"][known]:
        if sid not in assumed:
            f = sets[sid].region_forces_n()
            tot = sum(f.values())
            assumed[sid] = {p: sum(f.get(r, 0.0) for r in rs) / tot for p, rs in PARTS.items()}
    diameters = sorted(df["diameter_mm"].unique())
    headers = (["part", "regions", "assumed"] + [f"solved {d:g} mm" for d in diameters]
               + ["solved, all"])
    rows = []
    for part, regions in PARTS.items():
        share = force[:, [r - 1 for r in regions]].sum(axis=1) / total
        by_d = [float(share[df["diameter_mm"].to_numpy() == d].mean()) for d in diameters]
        mean_assumed = (float(np.mean([assumed[s][part] for s in df["torque_set"][known]]))
                        if any(known) else None)
        rows.append([part, ", ".join(map(str, regions)), mean_assumed] + by_d
                    + [float(share.mean())])
    return headers, rows


def wrap_table(dataset):
    """(headers, rows): per part of the hand (`post.wrap.PARTS`), the median over the converged
    cases of each diameter of where round the handle it pressed (`wrap_<part>_deg`) and of its
    push on the handle toward the fingers (`push_<part>_distal_n`); None for a dataset without
    those columns (not a cylinder)."""
    from gripcomfort.post.wrap import PARTS as WRAP_PARTS

    if any(f"wrap_{p}_deg" not in dataset.columns for p in WRAP_PARTS):
        return None
    df = dataset[dataset["converged"].astype(bool)] if "converged" in dataset else dataset
    diameters = sorted(df["diameter_mm"].unique())
    headers = (["part", "regions"] + [f"angle {d:g} mm (deg)" for d in diameters]
               + [f"push {d:g} mm (N)" for d in diameters])
    rows = []
    for part, regions in WRAP_PARTS.items():
        by_d = [df[df["diameter_mm"] == d] for d in diameters]
        rows.append([part, ", ".join(map(str, regions))]
                    + [_whole(g[f"wrap_{part}_deg"].median()) for g in by_d]
                    + [float(g[f"push_{part}_distal_n"].median()) for g in by_d])
    return headers, rows


def _whole(deg):
    return None if not np.isfinite(deg) else int(round(float(deg)))


def support_share(dataset):
    """(median N, median share of the contact force) of the hand's net force on the object
    (`support_force_n`, what holds the object carries) over the converged cases; None for a
    dataset without it."""
    if not {"support_force_n", "total_normal_force_n"} <= set(dataset.columns):
        return None
    df = dataset[dataset["converged"].astype(bool)] if "converged" in dataset else dataset
    f = df["support_force_n"].to_numpy(float)
    total = df["total_normal_force_n"].to_numpy(float)
    ok = np.isfinite(f) & (total > 0)
    if not ok.any():
        return None
    return float(np.median(f[ok])), float(np.median(f[ok] / total[ok]))
