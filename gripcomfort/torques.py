"""Joint torques from region pressures × contact area × moment arm (paper §2.1.3).

The paper estimated the torque of each finger joint from measured contact pressures, "assuming a
static condition at the final gripping posture and the normal force associated with contact
generated at the middle of the phalanx" (after Hokari et al. 2020). Written as vectors: region r
pushes the object with the force F_r = p_r · A_r · n_r (n_r the inward normal, from the skin into
the object) applied at the mid-phalanx point c_r; in statics the muscles of joint j must supply

    τ_j = Σ_{r distal to j} ((c_r − o_j) × F_r) · a_j          (o_j joint centre, a_j its axis)

With a_j the flexion axis, τ_j > 0 flexes the joint. Units: pressure kPa, area mm² in the tables,
torques in kN·mm (= N·m) as in the decks; 1 kPa · 1 mm² = 1e-6 kN.

The posture is a `HandPosture` (joint centres and axes, contact points and normals, which regions
lie distal to which joint). `HandChain.from_dims(dims).posture(D)` builds one in closed form: each
finger wraps a cylinder of diameter D in its own plane, the phalanges being chords of the circle
through the MCP (the joint axes sit a tissue thickness h outside the cylinder surface).

The five torque sets of the paper came from measured pressures of subjects M1, M3, M5, M7, M9,
which are not published; `data/torque_sets.toml` builds five region tables from published finger
force shares instead (`TorqueSet.region_table`). Thumb CM torques about y and z could not be
estimated (paper §2.3.1); `thumb_cm_torques` sets them from the thumb position by a stated rule.
"""

import csv
import io
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np

from gripcomfort import InputError
from gripcomfort.anthropometry import TABLE1
from gripcomfort.conditions import THUMB_CM_DIRECTIONS, read_toml

MAX_TABLE_BYTES = 2**20
KN_PER_KPA_MM2 = 1.0e-6   # 1 kPa × 1 mm² = 1e-3 N = 1e-6 kN

FINGERS = ("index", "middle", "ring", "little")
REGION_COUNT = 23
# Regions of the 23-region map (DESIGN §6) on each digit, distal → proximal, and the distal palm
# region under each finger's MCP.
DIGIT_REGIONS = {"thumb": (1, 2), "index": (3, 4, 5), "middle": (6, 7, 8), "ring": (9, 10, 11),
                 "little": (12, 13, 14)}
MCP_PALM_REGION = {"index": 15, "middle": 16, "ring": 17, "little": 18}
# The hand in five parts: the thumb, the fingers' distal, middle and proximal phalanges, the palm
HAND_PARTS = {"thumb": DIGIT_REGIONS["thumb"]}
HAND_PARTS.update({k: tuple(DIGIT_REGIONS[f][i] for f in FINGERS)
                   for i, k in enumerate(("distal", "middle", "proximal"))})
HAND_PARTS["palm"] = tuple(r for r in range(1, REGION_COUNT + 1)
                           if not any(r in rs for rs in HAND_PARTS.values()))
THUMB_POSITIONS = ("radial", "index", "index_middle", "middle")

# Segment lengths as fractions of hand length: metacarpal, proximal, middle, distal phalanx
# (thumb: metacarpal, proximal, distal). After Buchholz, Armstrong & Goldstein (1992), the
# proportions DESIGN §6 names; replaced by the hand model's own skeleton when it is given.
SEGMENT_FRACTIONS = {
    "thumb": (0.251, 0.196, 0.158),
    "index": (0.374, 0.246, 0.143, 0.097),
    "middle": (0.373, 0.265, 0.170, 0.108),
    "ring": (0.336, 0.244, 0.165, 0.107),
    "little": (0.295, 0.204, 0.117, 0.093),
}
# Our assumptions for the planar chain (not from the paper): joint axis to palmar skin, as a
# fraction of hand length (≈ 7.7 mm on the 50th-percentile hand); finger planes spread across the
# hand breadth; MCP joint centres along x as fractions of palm length (the palm length ends at
# the finger crease, distal of the MCP joint; 0.85 is also objects.distal_palm_x's default).
TISSUE_FRACTION = 0.040
FINGER_Y_FRACTION = {"index": 0.375, "middle": 0.125, "ring": -0.125, "little": -0.375}
MCP_X_FRACTION = {"index": 0.85, "middle": 0.85, "ring": 0.82, "little": 0.78}


@dataclass(frozen=True)
class RegionTable:
    """Measured (or built) region pressures: one row per region."""

    region: np.ndarray        # (m,) int, 1..23
    pressure_kpa: np.ndarray  # (m,) float, mean pressure over the loaded area, kPa
    area_mm2: np.ndarray      # (m,) float, loaded contact area, mm²

    @property
    def force_kn(self):
        """Normal force per region, kN."""
        return self.pressure_kpa * self.area_mm2 * KN_PER_KPA_MM2

    def as_dict(self):
        return {int(r): (float(p), float(a))
                for r, p, a in zip(self.region, self.pressure_kpa, self.area_mm2)}

    def scaled(self, factor):
        return RegionTable(self.region.copy(), self.pressure_kpa * factor, self.area_mm2.copy())

    def to_csv(self, path):
        from gripcomfort.io import write_text

        lines = ["region,pressure_kpa,area_mm2"]
        lines += [f"{int(r)},{p:.6g},{a:.6g}"
                  for r, p, a in zip(self.region, self.pressure_kpa, self.area_mm2)]
        write_text(path, "\n".join(lines) + "\n")


def read_region_table(path):
    """Read a region-pressure CSV with columns region, pressure_kpa, area_mm2.

    Raises InputError naming the file, line and column for a missing column, a value that is not
    a number, a region outside 1..23, a repeated region, or a negative pressure or area.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("region-pressure table not found", path=path)
    size = path.stat().st_size
    if size > MAX_TABLE_BYTES:  # 23 rows are a few hundred bytes
        raise InputError(f"region-pressure table of {size} bytes: expected at most "
                         f"{MAX_TABLE_BYTES}", path=path)
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {raw[exc.start]:#04x})", path=path,
                         line=raw[:exc.start].count(b"\n") + 1) from None
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        return _region_rows(path, reader)
    except csv.Error as exc:  # e.g. a field longer than the csv module's limit
        raise InputError(f"not a CSV table: {exc}", path=path, line=reader.line_num) from None


def _region_rows(path, reader):
    need = ("region", "pressure_kpa", "area_mm2")
    rows = {}
    header = next(reader, None)
    if header is None:
        raise InputError("empty file; expected a header region,pressure_kpa,area_mm2",
                         path=path, line=1)
    header = [h.strip() for h in header]
    missing = [c for c in need if c not in header]
    if missing:
        raise InputError(f"missing column {missing[0]!r}; expected columns {', '.join(need)}",
                         path=path, line=1, field=missing[0])
    col = {c: header.index(c) for c in need}
    for row in reader:
        line = reader.line_num
        if not row or all(not v.strip() for v in row):
            continue
        vals = {}
        for c in need:
            i = col[c]
            text = row[i].strip() if i < len(row) else ""
            try:
                v = float(text)
            except ValueError:
                raise InputError(f"column {c} (column {i + 1}): expected a number, got "
                                 f"{text!r}", path=path, line=line, field=c) from None
            if not math.isfinite(v) or v < 0:
                raise InputError(f"column {c} (column {i + 1}): expected a finite value "
                                 f">= 0, got {text!r}", path=path, line=line, field=c)
            vals[c] = v
        r = vals["region"]
        if not r.is_integer() or not 1 <= r <= REGION_COUNT:
            raise InputError(f"column region (column {col['region'] + 1}): expected an "
                             f"integer 1..{REGION_COUNT}, got {row[col['region']].strip()!r}",
                             path=path, line=line, field="region")
        if int(r) in rows:
            raise InputError(f"column region (column {col['region'] + 1}): region {int(r)} "
                             f"given twice", path=path, line=line, field="region")
        rows[int(r)] = (vals["pressure_kpa"], vals["area_mm2"])
    if not rows:
        raise InputError("no data rows", path=path, line=2)
    regions = sorted(rows)
    return RegionTable(np.array(regions, dtype=np.int64),
                       np.array([rows[r][0] for r in regions]),
                       np.array([rows[r][1] for r in regions]))


# ---------------------------------------------------------------------------------------------
# Posture and the torque estimate


@dataclass(frozen=True)
class JointFrame:
    """A joint for the estimate: centre, one axis, and the regions distal to it."""

    name: str
    centre: np.ndarray      # (3,) mm
    axis: np.ndarray        # (3,) unit; positive torque about it flexes the joint
    regions: tuple          # region ids carried by the bones distal to this joint


@dataclass(frozen=True)
class HandPosture:
    """Static final grasp posture: joints, and per region the force point and inward normal."""

    joints: tuple                                  # JointFrame, proximal → distal per digit
    contact_point: dict                            # region → (3,) mid-phalanx skin point, mm
    contact_normal: dict                           # region → (3,) unit, skin → object
    diameter_mm: float = float("nan")
    joint_points: dict = field(default_factory=dict)  # digit → (k,3) CM..tip chain, for checks

    def joint(self, name):
        for j in self.joints:
            if j.name == name:
                return j
        raise KeyError(name)


def joint_torques(table, posture):
    """τ_j = Σ_{r distal to j} ((c_r − o_j) × p_r A_r n_r) · a_j for every joint, in kN·mm.

    Regions of the table that no joint carries (e.g. the proximal hypothenar on the fixed carpus)
    load no joint. A region distal to a joint but without a contact point in the posture is an
    error of the posture.
    """
    force = dict(zip((int(r) for r in table.region), table.force_kn))
    out = {}
    for j in posture.joints:
        tau = 0.0
        for r in j.regions:
            f = force.get(r, 0.0)
            if f == 0.0:
                continue
            if r not in posture.contact_point:
                raise ValueError(f"posture has no contact point for region {r} (joint {j.name})")
            arm = posture.contact_point[r] - j.centre
            tau += float(np.dot(np.cross(arm, f * posture.contact_normal[r]), j.axis))
        out[j.name] = tau
    return out


@dataclass(frozen=True)
class Digit:
    """One digit of the planar chain: its base (CM centre, flat posture) and segment lengths."""

    name: str
    cm: np.ndarray          # (3,) CM joint centre in the flat reference posture, mm
    lengths: tuple          # metacarpal, proximal, [middle,] distal phalanx lengths, mm
    tissue_mm: float        # joint axis to palmar skin, mm


@dataclass(frozen=True)
class HandChain:
    """Segment lengths and bases of the five digits, enough for the planar-wrap posture."""

    digits: dict            # name → Digit
    palm_skin_z: float = 0.0

    @classmethod
    def from_dims(cls, dims):
        """Chain of a hand of the given `HandDims` (or a Table 1 label) from SEGMENT_FRACTIONS."""
        if isinstance(dims, str):
            dims = TABLE1[dims]
        hl, palm, breadth = dims.hand_length, dims.palm_length, dims.breadth
        h = TISSUE_FRACTION * hl
        digits = {}
        for f in FINGERS:
            lengths = tuple(c * hl for c in SEGMENT_FRACTIONS[f])
            x_mcp = MCP_X_FRACTION[f] * palm
            digits[f] = Digit(f, np.array([x_mcp - lengths[0], FINGER_Y_FRACTION[f] * breadth,
                                           -h]), lengths, h)
        t = tuple(c * hl for c in SEGMENT_FRACTIONS["thumb"])
        # Thumb CM on the radial side of the carpus, proximal in the palm (our assumption).
        digits["thumb"] = Digit("thumb", np.array([0.15 * palm, 0.40 * breadth, -h]), t, h)
        return cls(digits)

    @classmethod
    def from_joint_centres(cls, centres, tips, tissue_mm, palm_skin_z=0.0):
        """Chain from a hand model's joint centres in its flat reference posture.

        `centres`: joint name → (3,) for `{f}_cm, {f}_mcp, {f}_pip, {f}_dip` of the four fingers
        and `thumb_cm, thumb_mcp, thumb_ip`; `tips`: digit → (3,) distal end of its distal
        phalanx; `tissue_mm`: joint axis to palmar skin (a number or digit → number). Segment
        lengths are the distances between consecutive points. This is the adapter for the hand
        model's skeleton (`HandModel.joints`, DESIGN §6).
        """
        names = {f: (f"{f}_cm", f"{f}_mcp", f"{f}_pip", f"{f}_dip") for f in FINGERS}
        names["thumb"] = ("thumb_cm", "thumb_mcp", "thumb_ip")
        digits = {}
        for f, joint_names in names.items():
            missing = [n for n in joint_names if n not in centres]
            if missing or f not in tips:
                raise ValueError(f"hand skeleton lacks {missing[0] if missing else f + ' tip'}")
            pts = np.array([centres[n] for n in joint_names] + [tips[f]], dtype=float)
            lengths = tuple(float(v) for v in np.linalg.norm(np.diff(pts, axis=0), axis=1))
            h = float(tissue_mm[f] if isinstance(tissue_mm, dict) else tissue_mm)
            digits[f] = Digit(f, pts[0], lengths, h)
        return cls(digits, float(palm_skin_z))

    @classmethod
    def from_skeleton(cls, hand):
        """Adapter from the hand model: a `gripcomfort.hand` `Skeleton`, or a `HandModel` (its
        `.skeleton`). Joint names `{digit}_{cm,mcp,pip,dip}`, `thumb_{cm,mcp,ip}`; the tips are the
        distal segments' ends; the tissue under each digit's joints is half the depth of its
        proximal phalanx at the proximal end.
        """
        skel = getattr(hand, "skeleton", None) or hand
        centres = {j.name: np.asarray(j.centre, float) for j in skel.joints}
        digits = ("thumb",) + FINGERS
        tips = {d: np.asarray(skel.segments[f"{d}_dist"].end, float) for d in digits}
        tissue = {d: 0.5 * float(skel.segments[f"{d}_prox"].depth[0]) for d in digits}
        return cls.from_joint_centres(centres, tips, tissue)

    def posture(self, diameter_mm, arm_fraction=0.5):
        """Planar wrap of every digit around a cylinder of diameter D (axis along y).

        Finger f lies in the plane y = y_f. The cylinder touches the palm skin under the MCP;
        the joint centres lie on the circle of radius R = D/2 + h about the cylinder axis, the
        metacarpal is tangent to it at the MCP, and each phalanx is a chord of length L_k, so
        consecutive joints are 2·asin(L_k / 2R) apart and the fingertip ends on the circle. The
        force of a phalanx acts at the skin point radially under the chord midpoint, along the
        radius (the perpendicular bisector of the chord, so its arm about the proximal joint of
        that phalanx is L_k/2). `arm_fraction` f moves that point to the fraction f of the chord
        from its proximal end (the paper: f = 1/2; the moment_arm_fraction parameter): the force
        still acts along the radius through it, with the arm f·R·sin Δθ / |(1−f)·e₀ + f·e₁|
        about the proximal joint (e₀, e₁ the unit radii to the chord's ends). Finger flexion
        turns +x toward +z: axis −y. The thumb wraps the cylinder the other way round, from the
        proximal side of the palm (axis +y).

        Palm regions (our assignment to bones): 15–18 under the MCP heads and 21 (central palm,
        on the middle metacarpal) and 22 (distal hypothenar, on the little metacarpal) load the
        finger CM joints; 19–20 (thenar) lie on the thumb metacarpal; 23 (proximal hypothenar)
        lies on the fixed carpus and loads no joint. The thumb CM here has one axis (+y) only;
        `condition_torques` replaces it by the two-axis rule of `thumb_cm_torques`.
        """
        r_obj = 0.5 * float(diameter_mm)
        joints, cp, cn, chains = [], {}, {}, {}
        for f in FINGERS:
            d = self.digits[f]
            # Cylinder touching the palm skin under this finger's MCP.
            centre = (d.cm[0] + d.lengths[0], self.palm_skin_z + r_obj)
            pts, mids = _wrap(d, r_obj, centre, sense=+1.0, start=0.0, fraction=arm_fraction)
            chains[f] = pts
            axis = np.array([0.0, -1.0, 0.0])
            regs = DIGIT_REGIONS[f][::-1]          # proximal, middle, distal phalanx
            palm_r = MCP_PALM_REGION[f]
            # Distal palm under the MCP: skin point under the MCP, pushing palmar (+z).
            cp[palm_r] = np.array([pts[1][0], pts[1][1], self.palm_skin_z])
            cn[palm_r] = np.array([0.0, 0.0, 1.0])
            for r, (c, n) in zip(regs, mids):
                cp[r], cn[r] = c, n
            extra = {"middle": (21,), "little": (22,)}.get(f, ())
            for r in extra:   # central palm and distal hypothenar: mid-metacarpal, palmar
                cp[r] = np.array([0.5 * (pts[0][0] + pts[1][0]), pts[0][1], self.palm_skin_z])
                cn[r] = np.array([0.0, 0.0, 1.0])
            names = ("cm", "mcp", "pip", "dip")
            for k, nm in enumerate(names):
                # CM and MCP carry all three phalanges (the CM also its palm regions); PIP the
                # middle and distal; DIP the distal.
                carried = regs[max(k - 1, 0):] + ((palm_r,) + extra if k == 0 else ())
                joints.append(JointFrame(f"{f}_{nm}", pts[k], axis, tuple(sorted(carried))))
        # Thumb: MCP a quarter turn round the cylinder (of the middle finger's plane) on its
        # proximal side, wrapping the other way: the IP and tip come over the palmar top of the
        # cylinder toward the fingers.
        d, m = self.digits["thumb"], self.digits["middle"]
        centre = (m.cm[0] + m.lengths[0], self.palm_skin_z + r_obj)
        pts, mids = _wrap(d, r_obj, centre, sense=-1.0, start=0.5 * math.pi,
                          fraction=arm_fraction)
        chains["thumb"] = pts
        cp[2], cn[2] = mids[0]
        cp[1], cn[1] = mids[1]
        for r, frac in ((19, 0.6), (20, 0.25)):   # thenar on the thumb metacarpal
            cp[r] = pts[0] + frac * (pts[1] - pts[0])
            cn[r] = np.array([0.0, 0.0, 1.0])
        axis_t = np.array([0.0, 1.0, 0.0])
        joints.append(JointFrame("thumb_cm", pts[0], axis_t, (1, 2, 19, 20)))
        joints.append(JointFrame("thumb_mcp", pts[1], axis_t, (1, 2)))
        joints.append(JointFrame("thumb_ip", pts[2], axis_t, (1,)))
        return HandPosture(tuple(joints), cp, cn, float(diameter_mm), chains)


def _wrap(digit, r_obj, centre_xz, sense, start, fraction=0.5):
    """Joint points CM, MCP, ..., tip and (point, normal) per phalanx of one digit's wrap.

    In the digit's plane (x, z at y = y_digit) the joint centres lie on the circle of centre
    C = `centre_xz` (the cylinder axis) and radius R = r_obj + h: P(θ) = C + R (s·sin θ, −cos θ)
    with s = `sense`. The MCP is at θ = `start`; the metacarpal is tangent to the circle there.
    A phalanx's force acts radially through the point at `fraction` along its chord.
    """
    if not 0.0 < fraction < 1.0:
        raise ValueError(f"arm fraction {fraction!r}: expected 0 < fraction < 1")
    R = r_obj + digit.tissue_mm
    lengths = digit.lengths
    if max(lengths[1:]) >= 2.0 * R:
        raise ValueError(f"{digit.name}: a phalanx longer than the joint circle's diameter "
                         f"{2 * R:.1f} mm cannot wrap it")
    y = digit.cm[1]
    centre = np.array([centre_xz[0], y, centre_xz[1]])

    def radial(theta):
        return np.array([sense * math.sin(theta), 0.0, -math.cos(theta)])

    mcp = centre + R * radial(start)
    tangent = np.array([sense * math.cos(start), 0.0, math.sin(start)])   # dP/dθ / R
    pts, mids = [mcp - lengths[0] * tangent, mcp], []
    theta = start
    for L in lengths[1:]:
        dth = 2.0 * math.asin(L / (2.0 * R))     # chord of length L
        if fraction == 0.5:
            u = radial(theta + 0.5 * dth)        # through the chord midpoint
        else:                                    # through the point at `fraction` of the chord
            u = (1.0 - fraction) * radial(theta) + fraction * radial(theta + dth)
            u = u / np.linalg.norm(u)
        mids.append((centre + r_obj * u, -u))    # skin point on the cylinder, normal inward
        theta += dth
        pts.append(centre + R * radial(theta))
    return np.array(pts), mids


# ---------------------------------------------------------------------------------------------
# Torque sets (data/torque_sets.toml) and the thumb rule


@dataclass(frozen=True)
class TorqueSet:
    """A subject's torque set: the force shares a region table is built from."""

    id: str
    hand: str
    total_force_n: float
    thumb_share: float      # of the five digits' force (the total less the palm's)
    palm_share: float       # of the total
    finger_shares: dict     # index/middle/ring/little → share of the four-finger force
    phalanx_split: dict     # distal/middle/proximal → share of a finger's force
    thumb_split: dict       # distal/proximal
    palm_split: dict        # mcp_heads, thenar_distal, thenar_proximal, central, ...
    areas_mm2: dict         # region → area on the reference hand
    reference_hand: str
    source: str
    assumed: str

    def region_forces_n(self):
        """Normal force per region (N) from the shares; they sum to total_force_n.

        The palm takes `palm_share` of the total, and the digits the rest: `thumb_share` of that
        to the thumb, the remainder to the fingers. The sources' thumb shares are shares of the
        five digits' force (their grips measured no palm), so they apply to the digits' part.
        """
        F = self.total_force_n
        f_palm = F * self.palm_share
        f_thumb = (F - f_palm) * self.thumb_share
        f_fingers = F - f_thumb - f_palm
        shares = _normalised(self.finger_shares, FINGERS, f"set {self.id} fingers")
        split = _normalised(self.phalanx_split, ("distal", "middle", "proximal"),
                            f"set {self.id} phalanx_split")
        tsplit = _normalised(self.thumb_split, ("distal", "proximal"), f"set {self.id} thumb")
        psplit = _normalised(self.palm_split, ("mcp_heads", "thenar_distal", "thenar_proximal",
                                               "central", "hypothenar_distal",
                                               "hypothenar_proximal"), f"set {self.id} palm")
        out = {1: f_thumb * tsplit["distal"], 2: f_thumb * tsplit["proximal"]}
        for f in FINGERS:
            for r, part in zip(DIGIT_REGIONS[f], ("distal", "middle", "proximal")):
                out[r] = f_fingers * shares[f] * split[part]
            out[MCP_PALM_REGION[f]] = f_palm * psplit["mcp_heads"] * shares[f]
        for r, part in ((19, "thenar_distal"), (20, "thenar_proximal"), (21, "central"),
                        (22, "hypothenar_distal"), (23, "hypothenar_proximal")):
            out[r] = f_palm * psplit[part]
        return dict(sorted(out.items()))

    def region_table(self, dims=None):
        """Region table (pressure = force / area) on the hand `dims` (default: the set's hand).

        Areas are given for the reference hand and scale with the square of hand length.
        """
        dims = TABLE1[self.hand] if dims is None else dims
        if isinstance(dims, str):
            dims = TABLE1[dims]
        scale = (dims.hand_length / TABLE1[self.reference_hand].hand_length) ** 2
        forces = self.region_forces_n()
        regions = np.array(sorted(forces), dtype=np.int64)
        area = np.array([self.areas_mm2[int(r)] * scale for r in regions])
        p_kpa = np.array([forces[int(r)] for r in regions]) / area * 1.0e3   # N/mm² → kPa
        return RegionTable(regions, p_kpa, area)


def _normalised(d, keys, what):
    missing = [k for k in keys if k not in d]
    if missing:
        raise ValueError(f"{what}: missing {missing[0]!r}")
    vals = {k: float(d[k]) for k in keys}
    if any(not math.isfinite(v) or v < 0 for v in vals.values()) or sum(vals.values()) <= 0:
        raise ValueError(f"{what}: shares must be >= 0 and not all zero")
    tot = sum(vals.values())
    return {k: v / tot for k, v in vals.items()}


def _sets_path():
    return Path(str(resources.files("gripcomfort.data") / "torque_sets.toml"))


@dataclass(frozen=True)
class TorqueSets:
    """Everything in torque_sets.toml."""

    sets: dict               # id → TorqueSet
    estimate_diameter_mm: float
    thumb_angle_deg: dict    # position → swing angle ψ
    thumb_gain: float
    path: Path

    def __getitem__(self, sid):
        if sid not in self.sets:
            raise InputError(f"no torque set {sid!r}; known: {', '.join(self.sets)}",
                             path=self.path)
        return self.sets[sid]


def _line_of(text, needle):
    for i, line in enumerate(text.split("\n"), 1):
        if needle in line:
            return i
    return None


def load_torque_sets(path=None):
    """Read data/torque_sets.toml (or another file of the same layout)."""
    path = _sets_path() if path is None else Path(path)
    text, doc = read_toml(path, "torque-set")
    try:
        return _torque_sets(path, text, doc)
    except KeyError as exc:
        raise InputError(f"missing key {exc.args[0]!r}", path=path, field=exc.args[0]) from None
    except (TypeError, ValueError, AttributeError) as exc:  # a value of the wrong kind
        raise InputError(f"not a torque-set file of the bundled layout: {exc}",
                         path=path) from None


def _finite(value, what, positive=False):
    v = float(value)
    if isinstance(value, bool) or not math.isfinite(v) or (positive and v <= 0):
        raise ValueError(f"{what}: expected a finite{' positive' if positive else ''} number, "
                         f"got {value!r}")
    return v


def _torque_sets(path, text, doc):
    defaults = doc["defaults"]
    areas = {int(k): _finite(v, f"areas_mm2.{k}", positive=True)
             for k, v in doc["areas_mm2"].items()}
    if sorted(areas) != list(range(1, REGION_COUNT + 1)):
        raise InputError("areas_mm2 must give regions 1..23", path=path, field="areas_mm2")
    sets = {}
    for s in doc["sets"]:
        sid = s.get("id", "?") if isinstance(s, dict) else "?"
        line = _line_of(text, f'id = "{sid}"')
        get = lambda k: s.get(k, defaults.get(k))   # noqa: E731
        try:
            ts = TorqueSet(
                id=s["id"], hand=s["hand"], total_force_n=float(s["total_force_n"]),
                thumb_share=float(get("thumb_share")), palm_share=float(get("palm_share")),
                finger_shares=dict(s["finger_shares"]), phalanx_split=dict(get("phalanx_split")),
                thumb_split=dict(get("thumb_split")), palm_split=dict(get("palm_split")),
                areas_mm2=areas, reference_hand=doc["reference_hand"],
                source=s["source"].strip(), assumed=s.get("assumed", "").strip())
            if not (ts.total_force_n > 0 and 0 <= ts.thumb_share < 1
                    and 0 <= ts.palm_share < 1):
                raise ValueError("need total_force_n > 0, 0 <= thumb_share < 1 and "
                                 "0 <= palm_share < 1")
            if ts.hand not in TABLE1 or ts.reference_hand not in TABLE1:
                raise ValueError(f"hand {ts.hand!r}: expected one of {', '.join(TABLE1)}")
            ts.region_forces_n()
        except KeyError as exc:
            raise InputError(f"torque set {sid}: missing {exc.args[0]!r}", path=path,
                             line=line, field=exc.args[0]) from None
        except (TypeError, ValueError, AttributeError) as exc:
            raise InputError(f"torque set {sid}: {exc}", path=path, line=line) from None
        sets[ts.id] = ts
    thumb = doc["thumb"]
    angles = {k: _finite(v, f"thumb.angle_deg.{k}") for k, v in thumb["angle_deg"].items()}
    missing = [p for p in THUMB_POSITIONS if p not in angles]
    if missing:
        raise InputError(f"thumb.angle_deg lacks {missing[0]!r}", path=path, field=missing[0])
    return TorqueSets(sets, _finite(doc["estimate_diameter_mm"], "estimate_diameter_mm", True),
                      angles, _finite(thumb["gain"], "thumb.gain"), path)


def thumb_cm_torques(position, hand, thumb_force_kn, angle_deg=None, gain=None,
                     direction="press"):
    """Thumb CM torques (T_y, T_z) in kN·mm that set the thumb position (paper §2.3.1, Fig. 8).

    Like every torque here they are positive in the flexion-like sense of the joint's axes, the
    hand model's thumb CM axes [y, z] (gripcomfort.hand.skeleton: −y_l, −z_l of the CM frame whose
    x_l runs along the metacarpal and z_l toward the palm normal). In the hand frame of DESIGN §6
    (+x distal, +y radial, +z palmar): T_y > 0 turns the thumb about ≈ −y, carrying its distal
    direction toward +z: it lifts the thumb palmar (palmar abduction), away from the palm and
    over the fingers; T_y < 0 turns it back toward the palm. T_z > 0 turns it about ≈ −z,
    carrying +x toward −y: it swings the thumb ulnar (adduction), across the fingers; T_z < 0
    abducts it radially, away from them.

    Rule (ours; the paper tuned these by hand and did not publish them): the magnitude is the
    moment of the thumb's contact force at the reach of the thumb,
    M = gain · F_thumb · (L_metacarpal + L_proximal + L_distal / 2), split by the position's swing
    angle ψ: T_y = ∓M cos ψ, T_z = M sin ψ. ψ grows from `radial` (ψ < 0: the thumb is held
    radial, beside the index) through `index`, `index_middle` to `middle` (the thumb swung
    furthest ulnar, over the middle finger). Angles and gain are in torque_sets.toml [thumb].
    `direction` "press" (T_y < 0) adducts the thumb toward the palm, onto an object between it
    and the palm: the moment that balances the object's push on the thumb, as the estimate's
    torques balance the fingers'; "lift" (T_y > 0) abducts it palmar, away from the palm
    (conditions.PARAMETERS thumb_cm_direction).
    """
    if direction not in THUMB_CM_DIRECTIONS:
        raise InputError(f"thumb CM direction {direction!r}: expected one of "
                         f"{', '.join(THUMB_CM_DIRECTIONS)}")
    if position not in THUMB_POSITIONS:
        raise InputError(f"thumb position {position!r}: expected one of "
                         f"{', '.join(THUMB_POSITIONS)}")
    if angle_deg is None or gain is None:
        sets = load_torque_sets()
        angle_deg = sets.thumb_angle_deg if angle_deg is None else angle_deg
        gain = sets.thumb_gain if gain is None else gain
    L = hand.digits["thumb"].lengths
    M = gain * thumb_force_kn * (L[0] + L[1] + 0.5 * L[2])
    psi = math.radians(angle_deg[position])
    return (-1.0 if direction == "press" else 1.0) * M * math.cos(psi), M * math.sin(psi)


def condition_torques(condition, dims=None, sets=None, chain=None):
    """Joint → torque (kN·mm) for a `Condition`: the full input of one grasp.

    The estimate uses the set's region table on the condition's hand in the posture on the
    cylinder the pressures were measured on (60 mm, `estimate_diameter_mm`); every torque is then
    multiplied by the condition's torque factor (`condition.torque_scale`: the per-diameter
    magnification × the torque_scale parameter), as the paper magnified the torques for the 40 and
    50 mm cylinders. Keys: the 18 one-axis joints (`index_cm`, ..., `thumb_ip`; positive flexes)
    and the thumb CM's two axes `thumb_cm_y`, `thumb_cm_z` (set by `thumb_cm_torques`, not
    estimated). `chain`: e.g. `HandChain.from_skeleton(build_hand(dims))`; default: the chain
    from SEGMENT_FRACTIONS of `dims`.

    Model parameters of the condition used here (gripcomfort.conditions.PARAMETERS):
    `moment_arm_fraction` (where along each phalanx the estimate's contact force acts),
    `torque_scale_<digit>` (every joint torque of that digit, the thumb's CM included, the
    finger CMs being the fingers'), `thumb_cm_torque_scale` (the two thumb CM torques, on top),
    `thumb_swing_deg` (added to the position's swing angle ψ), `thumb_cm_direction`.
    """
    sets = load_torque_sets() if sets is None else sets
    dims = TABLE1[condition.hand] if dims is None else dims
    chain = HandChain.from_dims(dims) if chain is None else chain
    params = condition.parameters
    tset = sets[condition.subject]
    table = tset.region_table(dims)
    posture = chain.posture(sets.estimate_diameter_mm,
                            float(params.get("moment_arm_fraction", 0.5)))
    tau = joint_torques(table, posture)
    tau.pop("thumb_cm")
    f_thumb = float(sum(f for r, f in zip(table.region, table.force_kn) if r in (1, 2)))
    swing = float(params.get("thumb_swing_deg", 0.0))
    angles = {p: a + swing for p, a in sets.thumb_angle_deg.items()}
    ty, tz = thumb_cm_torques(condition.thumb, chain, f_thumb, angles, sets.thumb_gain,
                              params.get("thumb_cm_direction", "press"))
    cm = float(params.get("thumb_cm_torque_scale", 1.0))
    tau["thumb_cm_y"], tau["thumb_cm_z"] = cm * ty, cm * tz
    k = condition.torque_scale
    digit = {d: float(params.get(f"torque_scale_{d}", 1.0)) for d in ("thumb",) + FINGERS}
    return {name: k * digit[name.split("_", 1)[0]] * t for name, t in tau.items()}


__all__ = ["RegionTable", "read_region_table", "JointFrame", "HandPosture", "joint_torques",
           "Digit", "HandChain", "TorqueSet", "TorqueSets", "load_torque_sets",
           "thumb_cm_torques", "condition_torques"]
