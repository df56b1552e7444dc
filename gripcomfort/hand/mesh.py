"""Isosurface stuffing (Labelle & Shewchuk 2007) of an implicit solid, vectorised numpy.

A body-centred cubic lattice of spacing h is laid over the solid (in mesh space u; the physical
position of every vertex is map(u)). Lattice edges that cross the surface get a cut point found
on the physical surface; lattice vertices too close to a cut point (alpha_long = 0.24999 of a long
edge, alpha_short = 0.41189 of a short one) are warped onto it. Each lattice tetrahedron is then
kept whole, discarded, or replaced by one of the stuffing stencils; quadrilateral faces are split
by the diagonal through their lowest-numbered vertex, so neighbouring stencils conform. The
surface vertices all lie on the isosurface: the boundary is a smooth piecewise-linear skin, not a
staircase.
"""

import numpy as np

ALPHA_LONG = 0.24999
ALPHA_SHORT = 0.41189


def bcc_lattice(lo, hi, h):
    """Corner and centre vertices of a BCC lattice covering [lo, hi] and its tetrahedra."""
    n = np.ceil((np.asarray(hi) - np.asarray(lo)) / h).astype(int) + 2
    lo = np.asarray(lo) - h
    nx, ny, nz = n
    gi = np.stack(np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), np.arange(nz + 1),
                              indexing="ij"), -1).reshape(-1, 3)
    ci = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"),
                  -1).reshape(-1, 3)
    X = np.concatenate([lo + gi * h, lo + (ci + 0.5) * h])
    nc = len(gi)

    def corner(i, j, k):
        return (i * (ny + 1) + j) * (nz + 1) + k

    def centre(i, j, k):
        return nc + (i * ny + j) * nz + k

    tets = []
    for ax in range(3):
        sizes = [nx, ny, nz]
        sizes[ax] -= 1  # pairs of cubes adjacent along ax
        idx = np.stack(np.meshgrid(*[np.arange(s) for s in sizes], indexing="ij"), -1).reshape(-1, 3)
        c1 = centre(*idx.T)
        nb = idx.copy()
        nb[:, ax] += 1
        c2 = centre(*nb.T)
        b, c = [a for a in range(3) if a != ax]
        base = idx.copy()
        base[:, ax] += 1  # the shared face lies at corner index i+1 along ax
        sq = []
        for db, dc in ((0, 0), (1, 0), (1, 1), (0, 1)):
            q = base.copy()
            q[:, b] += db
            q[:, c] += dc
            sq.append(corner(*q.T))
        for m in range(4):
            tets.append(np.stack([c1, c2, sq[m], sq[(m + 1) % 4]], 1))
    return X, np.concatenate(tets)


def _edges(tets):
    pairs = np.array([(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)])
    e = tets[:, pairs].reshape(-1, 2)
    e.sort(axis=1)
    return e


def _cut(f, Xu, phys_map, a, b, fa, fb, iters=6):
    """Parameter t in (0,1) along u_a->u_b where f(map(u)) = 0 (Illinois regula falsi)."""
    flip = fa > 0  # orient every edge from its inside end
    a, b = np.where(flip, b, a), np.where(flip, a, b)
    fa, fb = np.where(flip, fb, fa), np.where(flip, fa, fb)
    t = _cut_oriented(f, Xu, phys_map, a, b, fa, fb, iters)
    return np.where(flip, 1.0 - t, t)


def _cut_oriented(f, Xu, phys_map, a, b, fa, fb, iters):
    lo, hi = np.zeros(len(a)), np.ones(len(a))
    flo, fhi = fa.copy(), fb.copy()
    t = flo / (flo - fhi)  # fa, fb have strict opposite signs
    side = np.zeros(len(a))
    for _ in range(iters):
        ft = f(phys_map(Xu[a] + t[:, None] * (Xu[b] - Xu[a])))
        left = ft < 0  # root lies in (t, hi)
        lo = np.where(left, t, lo)
        flo = np.where(left, ft, flo)
        hi = np.where(left, hi, t)
        fhi = np.where(left, fhi, ft)
        # Illinois: halve the stale end's value when the same side is kept twice
        fhi = np.where(left & (side > 0), 0.5 * fhi, fhi)
        flo = np.where(~left & (side < 0), 0.5 * flo, flo)
        side = np.where(left, 1.0, -1.0)
        den = flo - fhi
        t = np.where(np.abs(den) > 1e-30, lo + (hi - lo) * flo / np.where(den == 0, 1, den),
                     0.5 * (lo + hi))
    return np.clip(t, 1e-6, 1 - 1e-6)


def _split_prism(P):
    """(m,6) prisms (a0,a1,a2,b0,b1,b2), lateral edges ai-bi -> (3m,4) tets, min-id diagonals."""
    m = len(P)
    p = np.argmin(P, axis=1)
    swap = p >= 3
    P = np.where(swap[:, None], P[:, [3, 4, 5, 0, 1, 2]], P)
    r = p % 3
    rows = np.arange(m)[:, None]
    a = P[rows, (np.arange(3)[None, :] + r[:, None]) % 3]
    b = P[rows, 3 + (np.arange(3)[None, :] + r[:, None]) % 3]
    a0, a1, a2, b0, b1, b2 = a[:, 0], a[:, 1], a[:, 2], b[:, 0], b[:, 1], b[:, 2]
    t1 = np.stack([a0, b0, b1, b2], 1)
    d12 = np.minimum(a1, b2) < np.minimum(a2, b1)  # diagonal a1-b2 in quad (a1,a2,b2,b1)
    t2 = np.where(d12[:, None], np.stack([a0, a1, a2, b2], 1), np.stack([a0, a1, a2, b1], 1))
    t3 = np.where(d12[:, None], np.stack([a0, a1, b2, b1], 1), np.stack([a0, a2, b2, b1], 1))
    return np.concatenate([t1, t2, t3])


def stuff(f, lo, hi, h, phys_map=None, origin=None):
    """Tetrahedral mesh of {x : f(x) < 0}.

    Parameters
    ----------
    f : callable (n,3) physical points -> (n,) values, negative inside.
    lo, hi : mesh-space bounding box of the solid.
    h : lattice spacing (cube edge; long edges have length h, short ones h*sqrt(3)/2).
    phys_map : callable mesh space -> physical space (identity if None).
    origin : a mesh-space point that is a lattice corner (lattice planes at origin + k h), so
        that the caller can put lattice planes where it needs them (mid-planes of gaps).

    Returns
    -------
    X (n,3) physical node positions, T (m,4) positively oriented tetrahedra.
    """
    if phys_map is None:
        phys_map = lambda U: U  # noqa: E731
    if origin is not None:
        origin = np.asarray(origin, float)
        lo = origin + np.floor((np.asarray(lo) - origin) / h) * h
    Xu, tets = bcc_lattice(lo, hi, h)
    Xp = phys_map(Xu)
    fv = f(Xp)
    nv = len(Xu)
    # lattice tets that touch the inside
    ftet = fv[tets]
    tets = tets[(ftet < 0).any(axis=1)]
    # cut points on edges with a strict sign change
    e = np.unique(_edges(tets), axis=0)
    fa, fb = fv[e[:, 0]], fv[e[:, 1]]
    cross = (fa < 0) & (fb > 0) | (fa > 0) & (fb < 0)
    e = e[cross]
    fa, fb = fa[cross], fb[cross]
    t = _cut(f, Xu, phys_map, e[:, 0], e[:, 1], fa, fb)
    Lu = np.linalg.norm(Xu[e[:, 1]] - Xu[e[:, 0]], axis=1)
    alpha = np.where(Lu > 0.95 * h, ALPHA_LONG, ALPHA_SHORT)
    cut_u = Xu[e[:, 0]] + t[:, None] * (Xu[e[:, 1]] - Xu[e[:, 0]])
    # warp: each vertex goes to its closest violating cut point
    dist0, dist1 = t * Lu, (1 - t) * Lu
    viol0, viol1 = t < alpha, (1 - t) < alpha
    cand_v = np.concatenate([e[viol0, 0], e[viol1, 1]])
    cand_d = np.concatenate([dist0[viol0], dist1[viol1]])
    cand_c = np.concatenate([np.nonzero(viol0)[0], np.nonzero(viol1)[0]])
    order = np.lexsort((cand_d, cand_v))
    cand_v, cand_c = cand_v[order], cand_c[order]
    first = np.ones(len(cand_v), bool)
    first[1:] = cand_v[1:] != cand_v[:-1]
    wv, wc = cand_v[first], cand_c[first]
    sign = np.sign(fv).astype(np.int8)
    sign[fv == 0] = 0
    Xu = Xu.copy()
    Xu[wv] = cut_u[wc]
    sign[wv] = 0
    # cut points survive on edges whose endpoints still have opposite strict signs
    keep = sign[e[:, 0]] * sign[e[:, 1]] < 0
    key = e[:, 0].astype(np.int64) * nv + e[:, 1]
    cut_id = np.full(len(e), -1, np.int64)
    cut_id[keep] = nv + np.arange(keep.sum())
    cut_pts = cut_u[keep]
    order = np.argsort(key)
    key_sorted = key[order]

    def cut_of(a, b):
        lo_, hi_ = np.minimum(a, b), np.maximum(a, b)
        k = lo_.astype(np.int64) * nv + hi_
        pos = np.searchsorted(key_sorted, k)
        pos = np.clip(pos, 0, len(key_sorted) - 1)
        cid = cut_id[order[pos]]
        if np.any(key_sorted[pos] != k) or np.any(cid < 0):
            raise RuntimeError("stuffing: missing cut point")
        return cid

    s = sign[tets]
    # sort each tet's vertices by sign: negatives first, then zeros, then positives
    o = np.argsort(s, axis=1, kind="stable")
    tv = np.take_along_axis(tets, o, 1)
    ts = np.take_along_axis(s, o, 1)
    nneg, npos = (ts < 0).sum(1), (ts > 0).sum(1)
    nzero = 4 - nneg - npos
    out = []
    whole = (npos == 0) & (nneg > 0)
    out.append(tv[whole])
    allzero = nzero == 4
    if allzero.any():
        cz = phys_map(Xu[tv[allzero]].mean(axis=1))
        out.append(tv[allzero][f(cz) < 0])
    v0, v1, v2, v3 = tv.T
    m = (nneg == 1) & (npos == 3)
    out.append(np.stack([v0[m], cut_of(v0[m], v1[m]), cut_of(v0[m], v2[m]), cut_of(v0[m], v3[m])], 1))
    m = (nneg == 1) & (nzero == 1) & (npos == 2)
    out.append(np.stack([v0[m], v1[m], cut_of(v0[m], v2[m]), cut_of(v0[m], v3[m])], 1))
    m = (nneg == 1) & (nzero == 2) & (npos == 1)
    out.append(np.stack([v0[m], v1[m], v2[m], cut_of(v0[m], v3[m])], 1))
    m = (nneg == 2) & (npos == 2)
    if m.any():
        a, b, c, d = v0[m], v1[m], v2[m], v3[m]
        out.append(_split_prism(np.stack([a, cut_of(a, c), cut_of(a, d), b, cut_of(b, c), cut_of(b, d)], 1)))
    m = (nneg == 3) & (npos == 1)
    if m.any():
        a, b, c, d = v0[m], v1[m], v2[m], v3[m]
        out.append(_split_prism(np.stack([a, b, c, cut_of(a, d), cut_of(b, d), cut_of(c, d)], 1)))
    m = (nneg == 2) & (nzero == 1) & (npos == 1)
    if m.any():
        a, b, z, p = v0[m], v1[m], v2[m], v3[m]
        ca, cb = cut_of(a, p), cut_of(b, p)
        d1 = np.minimum(a, cb) < np.minimum(b, ca)
        t1 = np.where(d1[:, None], np.stack([z, a, b, cb], 1), np.stack([z, a, b, ca], 1))
        t2 = np.where(d1[:, None], np.stack([z, a, cb, ca], 1), np.stack([z, b, cb, ca], 1))
        out += [t1, t2]
    T = np.concatenate(out).astype(np.int64)
    Xall = phys_map(np.concatenate([Xu, cut_pts]))
    used, T = np.unique(T, return_inverse=True)
    T = T.reshape(-1, 4)
    X = Xall[used]
    vol = tet_volumes(X, T)
    neg = vol < 0
    T[neg] = T[neg][:, [0, 2, 1, 3]]
    return X, T


def tet_volumes(X, T):
    a, b, c, d = (X[T[:, i]] for i in range(4))
    return np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0


def tet_rates(x, tets):
    """Σ_a |∇N_a|² of each tet (1/mm²): up to a constant its highest eigenfrequency squared
    over the wave speed squared, what sets its explicit stable step and so its mass scaling."""
    Dm = np.stack([x[tets[:, k]] - x[tets[:, 0]] for k in (1, 2, 3)], axis=2)
    flat = np.linalg.det(Dm) == 0.0
    Dm[flat] = np.eye(3)
    inv = np.linalg.inv(Dm)
    rate = (inv ** 2).sum(axis=(1, 2)) + (inv.sum(axis=1) ** 2).sum(axis=1)
    rate[flat] = np.inf
    return rate


def boundary_faces(T):
    """Faces of exactly one tetrahedron, oriented outward (for positively oriented tets)."""
    F = np.concatenate([T[:, [0, 2, 1]], T[:, [0, 1, 3]], T[:, [0, 3, 2]], T[:, [1, 2, 3]]])
    key = np.sort(F, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return F[cnt[inv.ravel()] == 1]


def dihedral_angles(X, T):
    """(m,6) dihedral angles in degrees."""
    P = X[T]
    faces = [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)]  # face opposite vertex i
    n = []
    for i, (a, b, c) in enumerate(faces):
        nn = np.cross(P[:, b] - P[:, a], P[:, c] - P[:, a])
        # orient toward the opposite vertex (inward)
        s = np.sign(np.einsum("ij,ij->i", nn, P[:, i] - P[:, a]))
        n.append(nn * s[:, None] / np.linalg.norm(nn, axis=1, keepdims=True))
    ang = []
    for i in range(4):
        for j in range(i + 1, 4):
            ang.append(180.0 - np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", n[i], n[j]), -1, 1))))
    return np.stack(ang, 1)


def tet_aspect(X, T):
    """Longest edge over inradius, normalised so that a regular tetrahedron has 1."""
    P = X[T]
    pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
    L = np.max([np.linalg.norm(P[:, i] - P[:, j], axis=1) for i, j in pairs], axis=0)
    area = 0.0
    for a, b, c in ((1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)):
        area = area + 0.5 * np.linalg.norm(np.cross(P[:, b] - P[:, a], P[:, c] - P[:, a]), axis=1)
    r = 3.0 * np.abs(tet_volumes(X, T)) / area
    return L / (2.0 * np.sqrt(6.0) * r)


def triangle_quality(X, F):
    """Minimum angle (deg) and aspect (longest edge / (2*sqrt(3)*inradius), 1 = equilateral)."""
    P = X[F]
    e = [P[:, 1] - P[:, 0], P[:, 2] - P[:, 1], P[:, 0] - P[:, 2]]
    L = np.stack([np.linalg.norm(v, axis=1) for v in e], 1)
    ang = []
    for i in range(3):
        u, w = -e[i - 1], e[i]
        c = np.einsum("ij,ij->i", u, w) / (np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1))
        ang.append(np.degrees(np.arccos(np.clip(c, -1, 1))))
    area = 0.5 * np.linalg.norm(np.cross(e[0], -e[2]), axis=1)
    r = 2 * area / L.sum(1)
    return np.min(ang, axis=0), L.max(1) / (2 * np.sqrt(3) * r)
