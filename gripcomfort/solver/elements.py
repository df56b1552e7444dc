"""Element kernels (numba, raw arrays and scalars only) and thin wrappers taking Model and State.

Solids (4-node tetrahedra, 8-node bricks) share one material point routine: from the
displacement gradient H = dU/dX it computes the Green strain E = (H + H^T + H^T H)/2, its
eigen-decomposition in closed form (so that small strains keep their relative precision), the
signed singular values of F = I + H (Irving, Teran & Fedkiw 2004, "Invertible finite elements
for robust simulation of large deformation": the smallest one is negated when det F < 0, so
F = U diag(s) V^T with U, V proper rotations) and the first Piola-Kirchhoff stress
P = U diag(dW/ds) V^T. Everything is isotropic, hence rotation-invariant. When the eigenvalues
are distinct and the element is not inverted (nearly always), no eigenvectors are formed:
P = F S with S = sum_k S_k N_k built from the spectral projections of E (Sylvester's formula),
and Ogden tets are evaluated eight at a time in vectorised code (`_ogden_batch`).

Shells (3-node) are corotational constant-strain membranes in plane stress: they carry in-plane
tension and compression only; no bending, no transverse shear, no thickness change. That is what
the skin layer of the hand needs on top of the fat, which carries the bending.

Forces are written as the *net* nodal force (they are subtracted: f -= internal force).
"""

import math

import numpy as np
from numba import njit, prange

from .materials import (KIND_OGDEN, P_ALPHA, P_G, P_IFORM, P_K, P_LAM, P_MODULUS, P_MU,
                        P_NTERMS, P_NU, P_E, P_RHO)

# Ogden is undefined for s <= 0: below this stretch the deviatoric part is frozen at its value and
# continued by a linear spring (Irving et al. 2004, section 5: extrapolate past a threshold).
S_CLAMP = 0.05
LOG_S_CLAMP = math.log(S_CLAMP)
J_CLAMP = 0.05        # Iform 2: U'(J) = K(1 - 1/J) is continued linearly below this J

TWO_THIRDS_PI = 2.0943951023931954923


# ------------------------------------------------------------------------------------------------
# closed-form symmetric 3x3 eigen-decomposition
# (Eberly, "A robust eigensolver for 3x3 symmetric matrices", Geometric Tools 2014): eigenvalues
# from the trigonometric solution of the characteristic cubic, eigenvectors from cross products of
# the rows of A - e I and a 2x2 problem in the orthogonal complement; V is a proper rotation.

@njit(cache=True)
def _evec0(a00, a01, a02, a11, a12, a22, e):
    r00, r01, r02 = a00 - e, a01, a02
    r10, r11, r12 = a01, a11 - e, a12
    r20, r21, r22 = a02, a12, a22 - e
    c0x, c0y, c0z = r01 * r12 - r02 * r11, r02 * r10 - r00 * r12, r00 * r11 - r01 * r10
    c1x, c1y, c1z = r01 * r22 - r02 * r21, r02 * r20 - r00 * r22, r00 * r21 - r01 * r20
    c2x, c2y, c2z = r11 * r22 - r12 * r21, r12 * r20 - r10 * r22, r10 * r21 - r11 * r20
    d0 = c0x * c0x + c0y * c0y + c0z * c0z
    d1 = c1x * c1x + c1y * c1y + c1z * c1z
    d2 = c2x * c2x + c2y * c2y + c2z * c2z
    if d0 >= d1 and d0 >= d2:
        s = 1.0 / math.sqrt(d0)
        return c0x * s, c0y * s, c0z * s
    if d1 >= d2:
        s = 1.0 / math.sqrt(d1)
        return c1x * s, c1y * s, c1z * s
    s = 1.0 / math.sqrt(d2)
    return c2x * s, c2y * s, c2z * s


@njit(cache=True)
def _evec1(a00, a01, a02, a11, a12, a22, w0, w1, w2, e):
    # orthonormal complement (u, v) of w
    if abs(w0) > abs(w1):
        s = 1.0 / math.sqrt(w0 * w0 + w2 * w2)
        u0, u1, u2 = -w2 * s, 0.0, w0 * s
    else:
        s = 1.0 / math.sqrt(w1 * w1 + w2 * w2)
        u0, u1, u2 = 0.0, w2 * s, -w1 * s
    v0, v1, v2 = w1 * u2 - w2 * u1, w2 * u0 - w0 * u2, w0 * u1 - w1 * u0
    au0 = a00 * u0 + a01 * u1 + a02 * u2
    au1 = a01 * u0 + a11 * u1 + a12 * u2
    au2 = a02 * u0 + a12 * u1 + a22 * u2
    av0 = a00 * v0 + a01 * v1 + a02 * v2
    av1 = a01 * v0 + a11 * v1 + a12 * v2
    av2 = a02 * v0 + a12 * v1 + a22 * v2
    m00 = u0 * au0 + u1 * au1 + u2 * au2 - e
    m01 = u0 * av0 + u1 * av1 + u2 * av2
    m11 = v0 * av0 + v1 * av1 + v2 * av2 - e
    b00, b01, b11 = abs(m00), abs(m01), abs(m11)
    if b00 >= b11:
        if max(b00, b01) > 0.0:
            if b00 >= b01:
                m01 /= m00
                m00 = 1.0 / math.sqrt(1.0 + m01 * m01)
                m01 *= m00
            else:
                m00 /= m01
                m01 = 1.0 / math.sqrt(1.0 + m00 * m00)
                m00 *= m01
            return m01 * u0 - m00 * v0, m01 * u1 - m00 * v1, m01 * u2 - m00 * v2
        return u0, u1, u2
    if max(b11, b01) > 0.0:
        if b11 >= b01:
            m01 /= m11
            m11 = 1.0 / math.sqrt(1.0 + m01 * m01)
            m01 *= m11
        else:
            m11 /= m01
            m01 = 1.0 / math.sqrt(1.0 + m11 * m11)
            m11 *= m01
        return m11 * u0 - m01 * v0, m11 * u1 - m01 * v1, m11 * u2 - m01 * v2
    return u0, u1, u2


@njit(cache=True)
def sym_eig3(a00, a01, a02, a11, a12, a22):
    """Eigenvalues (e0, e1, e2) and eigenvectors v0, v1, v2 (with v0 = v1 x v2) of a symmetric A."""
    amax = max(abs(a00), abs(a01), abs(a02), abs(a11), abs(a12), abs(a22))
    if amax == 0.0:
        return 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    inv = 1.0 / amax
    a00 *= inv
    a01 *= inv
    a02 *= inv
    a11 *= inv
    a12 *= inv
    a22 *= inv
    norm = a01 * a01 + a02 * a02 + a12 * a12
    if norm == 0.0:
        return (a00 * amax, a11 * amax, a22 * amax,
                1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = math.sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * norm) / 6.0)
    c00 = b11 * b22 - a12 * a12
    c01 = a01 * b22 - a12 * a02
    c02 = a01 * a12 - b11 * a02
    half_det = 0.5 * (b00 * c00 - a01 * c01 + a02 * c02) / (p * p * p)
    half_det = min(max(half_det, -1.0), 1.0)
    angle = math.acos(half_det) / 3.0
    beta2 = 2.0 * math.cos(angle)
    beta0 = 2.0 * math.cos(angle + TWO_THIRDS_PI)
    beta1 = -(beta0 + beta2)
    e0, e1, e2 = q + p * beta0, q + p * beta1, q + p * beta2
    if half_det >= 0.0:
        x2, y2, z2 = _evec0(a00, a01, a02, a11, a12, a22, e2)
        x1, y1, z1 = _evec1(a00, a01, a02, a11, a12, a22, x2, y2, z2, e1)
        x0, y0, z0 = y1 * z2 - z1 * y2, z1 * x2 - x1 * z2, x1 * y2 - y1 * x2
    else:
        x0, y0, z0 = _evec0(a00, a01, a02, a11, a12, a22, e0)
        x1, y1, z1 = _evec1(a00, a01, a02, a11, a12, a22, x0, y0, z0, e1)
        x2, y2, z2 = y0 * z1 - z0 * y1, z0 * x1 - x0 * z1, x0 * y1 - y0 * x1
    # Rayleigh quotients v^T A v: roots of the cubic split a (nearly) double eigenvalue by
    # ~sqrt(eps) |A|, the quotients are good to round-off (errors quadratic in those of v)
    e0 = _rayleigh(a00, a01, a02, a11, a12, a22, x0, y0, z0)
    e1 = _rayleigh(a00, a01, a02, a11, a12, a22, x1, y1, z1)
    e2 = _rayleigh(a00, a01, a02, a11, a12, a22, x2, y2, z2)
    return e0 * amax, e1 * amax, e2 * amax, x0, y0, z0, x1, y1, z1, x2, y2, z2


@njit(cache=True)
def _rayleigh(a00, a01, a02, a11, a12, a22, x, y, z):
    return (x * (a00 * x + a01 * y + a02 * z) + y * (a01 * x + a11 * y + a12 * z)
            + z * (a02 * x + a12 * y + a22 * z))


# ------------------------------------------------------------------------------------------------
# expm1 and atanh as straight-line code (within 4 ulp of libm over the ranges they are used on),
# for the vectorised Ogden batch: a libm call in a loop stops vectorisation

_LN2_HI = 6.93147180369123816490e-01      # fdlibm's split of ln 2 (k * _LN2_HI is exact)
_LN2_LO = 1.90821492927058770002e-10
_INV_LN2 = 1.44269504088896338700e+00


@njit(cache=True, inline="always")
def _expm1_core(x):
    """exp(x) - 1 for |x| < 20 (branch-free): x = k ln2 + r, |r| <= ln2 / 2, Taylor to r^13
    (truncation < 2e-17 relative, Estrin's scheme for a short dependency chain),
    2^k (1 + em(r)) - 1 = 2^k em + (2^k - 1) (= em for k = 0), 2^k from an integer shift."""
    kf = math.floor(x * _INV_LN2 + 0.5)
    r = (x - kf * _LN2_HI) - kf * _LN2_LO
    r2 = r * r
    r4 = r2 * r2
    r8 = r4 * r4
    # em = r + r^2 sum_{n=0}^{11} r^n / (n + 2)!
    c01 = 1 / 2 + r * (1 / 6)
    c23 = 1 / 24 + r * (1 / 120)
    c45 = 1 / 720 + r * (1 / 5040)
    c67 = 1 / 40320 + r * (1 / 362880)
    c89 = 1 / 3628800 + r * (1 / 39916800)
    c1011 = 1 / 479001600 + r * (1 / 6227020800)
    poly = (c01 + r2 * c23) + r4 * (c45 + r2 * c67) + r8 * (c89 + r2 * c1011)
    em = r + r2 * poly
    t = float(1 << (int(kf) + 30)) * (1.0 / 1073741824.0)        # 2^k, |k| <= 29
    return t * em + (t - 1.0)


@njit(cache=True, inline="always")
def _atanh_small(w):
    """atanh(w) for |w| <= 1/3: w sum_{n=0}^{16} w^(2n) / (2n + 1) (truncation < 2e-17
    relative), Estrin's scheme."""
    u = w * w
    u2 = u * u
    u4 = u2 * u2
    u8 = u4 * u4
    c01 = 1.0 + u * (1 / 3)
    c23 = 1 / 5 + u * (1 / 7)
    c45 = 1 / 9 + u * (1 / 11)
    c67 = 1 / 13 + u * (1 / 15)
    c89 = 1 / 17 + u * (1 / 19)
    c1011 = 1 / 21 + u * (1 / 23)
    c1213 = 1 / 25 + u * (1 / 27)
    c1415 = 1 / 29 + u * (1 / 31)
    lo = (c01 + u2 * c23) + u4 * (c45 + u2 * c67)
    hi = (c89 + u2 * c1011) + u4 * (c1213 + u2 * c1415)
    return w * (lo + u8 * (hi + u8 * (1 / 33)))


@njit(cache=True)
def _volumetric(mp, J, Jm1):
    """U(J), U'(J), U''(J) of LAW42 (Iform 1: K/2 (J-1)^2; Iform 2: K (J - 1 - ln J))."""
    K = mp[P_K]
    if mp[P_IFORM] == 2.0:
        if J >= J_CLAMP:
            return K * (Jm1 - math.log1p(Jm1)), K * Jm1 / J, K / (J * J)
        # continue U' linearly below J_CLAMP (inversion-safe)
        jc = J_CLAMP
        u0 = K * (jc - 1.0 - math.log(jc))
        d1 = K * (1.0 - 1.0 / jc)
        d2 = K / (jc * jc)
        dj = J - jc
        return u0 + d1 * dj + 0.5 * d2 * dj * dj, d1 + d2 * dj, d2
    return 0.5 * K * Jm1 * Jm1, K * Jm1, K


@njit(cache=True)
def _ogden_dev(mp, s0, s1, s2, l0, l1, l2):
    """Deviatoric Ogden: principal dW/ds, energy and the tangent shear estimate.

    s_k signed stretches, l_k = ln s_k where s_k >= S_CLAMP. Kirchhoff principal stress
    tau_k = sum_p mu_p (lb_k^a_p - 1/3 sum_i lb_i^a_p), lb = J^(-1/3) s; dW/ds_k = tau_k / s_k.
    Below S_CLAMP a stretch is frozen at S_CLAMP and a linear spring continues the stress.
    """
    lc = LOG_S_CLAMP
    c0, c1, c2 = s0 < S_CLAMP, s1 < S_CLAMP, s2 < S_CLAMP
    if c0:
        l0 = lc
    if c1:
        l1 = lc
    if c2:
        l2 = lc
    third = (l0 + l1 + l2) / 3.0
    d0, d1, d2 = l0 - third, l1 - third, l2 - third
    t0 = t1 = t2 = 0.0
    w = 0.0
    g = 0.0
    n = int(mp[P_NTERMS])
    for k in range(n):
        mu = mp[P_MU + k]
        a = mp[P_ALPHA + k]
        b0 = math.expm1(a * d0)
        b1 = math.expm1(a * d1)
        b2 = math.expm1(a * d2)
        mean = (b0 + b1 + b2) / 3.0
        t0 += mu * (b0 - mean)
        t1 += mu * (b1 - mean)
        t2 += mu * (b2 - mean)
        w += mu / a * (b0 + b1 + b2)
        g += 0.5 * abs(mu * a) * (1.0 + max(b0, b1, b2))
    q0 = t0 / (S_CLAMP if c0 else s0)
    q1 = t1 / (S_CLAMP if c1 else s1)
    q2 = t2 / (S_CLAMP if c2 else s2)
    if c0 or c1 or c2:
        kext = 4.0 * mp[P_G] / S_CLAMP
        if c0:
            q0 += kext * (s0 - S_CLAMP)
            w += 0.5 * kext * (s0 - S_CLAMP) ** 2
        if c1:
            q1 += kext * (s1 - S_CLAMP)
            w += 0.5 * kext * (s1 - S_CLAMP) ** 2
        if c2:
            q2 += kext * (s2 - S_CLAMP)
            w += 0.5 * kext * (s2 - S_CLAMP) ** 2
    return q0, q1, q2, w, g


# The root of largest magnitude of beta^3 - 3 beta = 2 r, |r| <= 1, is 2 - delta (sign of r) with
# delta(3 - delta)^2 = 2 (1 - |r|), delta in [0, 2 - sqrt 3]: working in delta keeps the small
# eigenvalue gap sqrt(3 delta (4 - delta)) as accurate as the input r allows (as the arccos form
# did; beta itself, stored near 2, would lose a further factor of ~20 there: measured).
# delta = u P(u) (u = 1 - |r|, P a degree-8 fit, relative
# error < 1.5e-8) polished by one Newton step (f' >= 6: simple root; error after it ~1e-16
# relative); no libm call.
_D = (0.22222222498468042, 0.032921569385999556, 0.008540403062793763, 0.002663969642544704,
      0.0011665022921846825, -0.00018161959940229367, 0.0009483047164091696,
      -0.0005990891646656739, 0.00026692333006607426)


@njit(cache=True, inline="always")
def _eigvals_core(a00, a01, a02, a11, a12, a22):
    """Eigenvalues e0 <= e1 <= e2 of a symmetric 3x3 matrix, the gaps e1 - e0, e2 - e1 and
    p^2 = |A - q I|^2 / 6, branch-free (for batches); meaningful for p^2 > 1e-200.

    For strain-sized entries (no scaling against overflow; sym_eig3 scales). A = q I + p B with
    tr B = 0, |B|^2 = 6; the eigenvalues beta of B solve beta^3 - 3 beta = det B = 2 r. The root
    of largest magnitude is computed (beta2 for r >= 0, beta0 otherwise), the other two from
    the remaining quadratic; the gaps come from differences of betas (no cancellation against q).
    """
    norm = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) * (1.0 / 3.0)
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2raw = (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * norm) * (1.0 / 6.0)
    p2 = max(p2raw, 1e-200)
    p = math.sqrt(p2)
    c00 = b11 * b22 - a12 * a12
    c01 = a01 * b22 - a12 * a02
    c02 = a01 * a12 - b11 * a02
    r = 0.5 * (b00 * c00 - a01 * c01 + a02 * c02) / (p2 * p)
    u = min(max(1.0 - abs(r), 0.0), 1.0)
    u2 = u * u
    u4 = u2 * u2
    d = u * ((_D[0] + u * _D[1]) + u2 * (_D[2] + u * _D[3])
             + u4 * ((_D[4] + u * _D[5]) + u2 * (_D[6] + u * _D[7]) + u4 * _D[8]))
    d -= (d * (3.0 - d) ** 2 - 2.0 * u) / (3.0 * (3.0 - d) * (1.0 - d))
    # the other two roots are (-beta +- sq) / 2, beta = 2 - d, sq = sqrt(3 d (4 - d))
    sq = math.sqrt(3.0 * d * (4.0 - d))
    far = 0.5 * (6.0 - 3.0 * d - sq)                # gap between beta and its neighbour
    pos = r >= 0.0
    top = q + p * (2.0 - d)
    bot = q - p * (2.0 - d)
    e0 = top - p * (far + sq) if pos else bot
    e1 = top - p * far if pos else bot + p * far
    e2 = top if pos else bot + p * (far + sq)
    return e0, e1, e2, p * sq if pos else p * far, p * far if pos else p * sq, p2raw


@njit(cache=True, inline="always")
def sym_eigvals3(a00, a01, a02, a11, a12, a22):
    """Eigenvalues e0 <= e1 <= e2 of a symmetric 3x3 matrix and the gaps e1 - e0, e2 - e1
    (_eigvals_core; q, q, q and zero gaps when A - q I is below 1e-100)."""
    e0, e1, e2, g10, g21, p2 = _eigvals_core(a00, a01, a02, a11, a12, a22)
    if not p2 > 1e-200:
        q = (a00 + a11 + a22) * (1.0 / 3.0)
        return q, q, q, 0.0, 0.0
    return e0, e1, e2, g10, g21


@njit(cache=True, inline="always")
def _green_strain(h00, h01, h02, h10, h11, h12, h20, h21, h22):
    """E = (H + H^T + H^T H) / 2 (6 entries), J = det(I + H) and J - 1 (without cancellation
    for small strain: tr H + second invariant + det H)."""
    e00 = h00 + 0.5 * (h00 * h00 + h10 * h10 + h20 * h20)
    e11 = h11 + 0.5 * (h01 * h01 + h11 * h11 + h21 * h21)
    e22 = h22 + 0.5 * (h02 * h02 + h12 * h12 + h22 * h22)
    e01 = 0.5 * (h01 + h10 + h00 * h01 + h10 * h11 + h20 * h21)
    e02 = 0.5 * (h02 + h20 + h00 * h02 + h10 * h12 + h20 * h22)
    e12 = 0.5 * (h12 + h21 + h01 * h02 + h11 * h12 + h21 * h22)
    deth = (h00 * (h11 * h22 - h12 * h21) - h01 * (h10 * h22 - h12 * h20)
            + h02 * (h10 * h21 - h11 * h20))
    Jm1 = (h00 + h11 + h22 + h00 * h11 - h01 * h10 + h00 * h22 - h02 * h20
           + h11 * h22 - h12 * h21 + deth)
    return e00, e01, e02, e11, e12, e22, 1.0 + Jm1, Jm1


@njit(cache=True, inline="always")
def _log_ratio_args(s0, s1, s2, g10, g21):
    """w_k = (s_k - s2) / (s_k + s2) = -2 (ev2 - ev_k) / (s_k + s2)^2 (no cancellation), so that
    ln(s_k / s2) = 2 atanh(w_k); both in [-1/3, 0] when s0 / s2 >= 1/2."""
    a02, a12 = s0 + s2, s1 + s2
    m2 = -2.0 / (a02 * a02 * a12 * a12)
    return m2 * (g10 + g21) * (a12 * a12), m2 * g21 * (a02 * a02)


@njit(cache=True, inline="always")
def _ogden_term(xi, xj, pos):
    """x_k = lb_k^a - 1 (k = 0, 1, 2) and their sum for one Ogden term from the two larger ones,
    xi, xj (those of d1, d2 when pos = a > 0, of d0, d1 otherwise): the smallest is
    1 / y - 1 with y = (1 + xi)(1 + xj) >= 1 (sum of d_k = 0), so no cancellation in y and
    |error of x_r| <= 2 eps; the sum, of second order near identity, is formed without the
    first-order cancellation."""
    xij = xi + xj + xi * xj                         # expm1(a (d_i + d_j))
    iy = 1.0 / (1.0 + xij)
    xr = -xij * iy
    sx = ((xi + xj) * xij - xi * xj) * iy
    if pos:
        return xr, xi, xj, sx
    return xi, xj, xr, sx


@njit(cache=True, inline="always")
def _f_times_s(h00, h01, h02, h10, h11, h12, h20, h21, h22, S00, S11, S22, S01, S02, S12):
    """P = (I + H) S, row-major."""
    f00, f11, f22 = 1.0 + h00, 1.0 + h11, 1.0 + h22
    return (f00 * S00 + h01 * S01 + h02 * S02, f00 * S01 + h01 * S11 + h02 * S12,
            f00 * S02 + h01 * S12 + h02 * S22, h10 * S00 + f11 * S01 + h12 * S02,
            h10 * S01 + f11 * S11 + h12 * S12, h10 * S02 + f11 * S12 + h12 * S22,
            h20 * S00 + h21 * S01 + f22 * S02, h20 * S01 + h21 * S11 + f22 * S12,
            h20 * S02 + h21 * S12 + f22 * S22)


@njit(cache=True, inline="always")
def _spectral(e00, e01, e02, e11, e12, e22, ev0, ev1, ev2, g10, g21, S0, S1, S2):
    """S = sum_k S_k N_k of the symmetric E with distinct eigenvalues ev_k (gaps g10 = ev1 - ev0,
    g21 = ev2 - ev1) by Sylvester's formula: the spectral projections are
    N_k = prod_{j != k} (E - ev_j I) / (ev_k - ev_j), so S = A2 E^2 + A1 E + A0 I."""
    g20 = g10 + g21
    ig = 1.0 / (g10 * g20 * g21)
    w0 = S0 * g21 * ig
    w1 = -S1 * g20 * ig
    w2 = S2 * g10 * ig
    A2 = w0 + w1 + w2
    A1 = -(w0 * (ev1 + ev2) + w1 * (ev0 + ev2) + w2 * (ev0 + ev1))
    A0 = w0 * ev1 * ev2 + w1 * ev0 * ev2 + w2 * ev0 * ev1
    q00 = e00 * e00 + e01 * e01 + e02 * e02
    q11 = e01 * e01 + e11 * e11 + e12 * e12
    q22 = e02 * e02 + e12 * e12 + e22 * e22
    q01 = e00 * e01 + e01 * e11 + e02 * e12
    q02 = e00 * e02 + e01 * e12 + e02 * e22
    q12 = e01 * e02 + e11 * e12 + e12 * e22
    return (A2 * q00 + A1 * e00 + A0, A2 * q11 + A1 * e11 + A0, A2 * q22 + A1 * e22 + A0,
            A2 * q01 + A1 * e01, A2 * q02 + A1 * e02, A2 * q12 + A1 * e12)


@njit(cache=True)
def _principal(mp, s0, s1, s2, g0, g1, g2, ev0, ev1, ev2, J, Jm1, pbar, use_pbar):
    """Principal dW/ds_k, energy density and P-wave modulus / rho of the material row mp.

    s_k signed stretches, g_k = s_k - 1, ev_k = (s_k^2 - 1)/2 (Green strain eigenvalues).
    """
    if mp[0] == KIND_OGDEN:
        l0 = 0.5 * math.log1p(2.0 * ev0) if s0 >= S_CLAMP else 0.0
        l1 = 0.5 * math.log1p(2.0 * ev1) if s1 >= S_CLAMP else 0.0
        l2 = 0.5 * math.log1p(2.0 * ev2) if s2 >= S_CLAMP else 0.0
        q0, q1, q2, w, gshear = _ogden_dev(mp, s0, s1, s2, l0, l1, l2)
        if use_pbar:
            pv = pbar
            ktan = mp[P_K]
        else:
            uu, pv, ktan = _volumetric(mp, J, Jm1)
            w += uu
        # volumetric: dU/ds_k = U'(J) J / s_k = U'(J) s_i s_j
        q0 += pv * s1 * s2
        q1 += pv * s0 * s2
        q2 += pv * s0 * s1
        return q0, q1, q2, w, (ktan + 4.0 * gshear / 3.0) / mp[P_RHO]
    # corotated linear elasticity: W = G sum (s-1)^2 + lam/2 (sum (s-1))^2
    G2 = 2.0 * mp[P_G]
    lam = mp[P_LAM]
    tr = g0 + g1 + g2
    w = 0.5 * G2 * (g0 * g0 + g1 * g1 + g2 * g2) + 0.5 * lam * tr * tr
    return G2 * g0 + lam * tr, G2 * g1 + lam * tr, G2 * g2 + lam * tr, w, mp[P_MODULUS] / mp[P_RHO]


# relative eigenvalue gap above which the spectral projections are used directly
FAST_GAP = 1e-2


# No fastmath, not even FMA contraction: with it a freshly compiled kernel and the same kernel
# loaded from numba's cache gave forces differing at 1e-14, so a Dask worker and a local process
# disagreed (tests/integration/test_pipeline_workers.py); without it ~13-15 M updates/s, not ~17.
@njit(cache=True)
def solid_point(mp, h00, h01, h02, h10, h11, h12, h20, h21, h22, pbar, use_pbar):
    """First Piola-Kirchhoff stress of one material point from its displacement gradient H.

    Returns P (9 values, row-major), the strain energy density W (per reference volume), the
    current P-wave modulus / rho, the smallest |s| and J = det F. With `use_pbar` the
    volumetric part of an Ogden material uses the averaged pressure `pbar` instead of U'(J)
    and leaves its energy out (it is counted node by node).
    """
    e00, e01, e02, e11, e12, e22, J, Jm1 = _green_strain(h00, h01, h02, h10, h11, h12, h20, h21,
                                                         h22)
    f00, f11, f22 = 1.0 + h00, 1.0 + h11, 1.0 + h22
    ev0, ev1, ev2, g10, g21 = sym_eigvals3(e00, e01, e02, e11, e12, e22)
    scale = max(abs(ev0), abs(ev2))
    if (J > 0.0 and 1.0 + 2.0 * ev0 > S_CLAMP * S_CLAMP
            and min(g10, g21) > FAST_GAP * scale and scale > 0.0):
        # distinct eigenvalues, not inverted: P = F S with S = sum_k S_k N_k from the
        # principal values S_k = (dW/ds_k) / s_k and the spectral projections N_k of E
        # (no eigenvectors needed)
        s0, s1, s2 = math.sqrt(1.0 + 2.0 * ev0), math.sqrt(1.0 + 2.0 * ev1), math.sqrt(1.0 + 2.0 * ev2)
        g0 = g1 = g2 = 0.0                # s - 1, only the linear law needs it
        if mp[0] != KIND_OGDEN:
            g0, g1, g2 = 2.0 * ev0 / (1.0 + s0), 2.0 * ev1 / (1.0 + s1), 2.0 * ev2 / (1.0 + s2)
        q0, q1, q2, w, c2 = _principal(mp, s0, s1, s2, g0, g1, g2, ev0, ev1, ev2, J, Jm1, pbar,
                                       use_pbar)
        S0, S1, S2 = q0 / s0, q1 / s1, q2 / s2
        S00, S11, S22, S01, S02, S12 = _spectral(e00, e01, e02, e11, e12, e22, ev0, ev1, ev2,
                                                 g10, g21, S0, S1, S2)
        p00, p01, p02, p10, p11, p12, p20, p21, p22 = _f_times_s(
            h00, h01, h02, h10, h11, h12, h20, h21, h22, S00, S11, S22, S01, S02, S12)
        return p00, p01, p02, p10, p11, p12, p20, p21, p22, w, c2, s0, J

    # general path: eigenvectors (repeated eigenvalues, inverted or nearly flat elements)
    ev0, ev1, ev2, v00, v01, v02, v10, v11, v12, v20, v21, v22 = sym_eig3(
        e00, e01, e02, e11, e12, e22)
    # stretches s = sqrt(1 + 2e); the smallest is negated for inverted elements
    c0 = max(1.0 + 2.0 * ev0, 0.0)
    c1 = max(1.0 + 2.0 * ev1, 0.0)
    c2 = max(1.0 + 2.0 * ev2, 0.0)
    s0, s1, s2 = math.sqrt(c0), math.sqrt(c1), math.sqrt(c2)
    g0 = 2.0 * ev0 / (1.0 + s0)           # s - 1 without cancellation
    g1 = 2.0 * ev1 / (1.0 + s1)
    g2 = 2.0 * ev2 / (1.0 + s2)
    m = 0
    if c1 < c0 and c1 <= c2:
        m = 1
    elif c2 < c0 and c2 < c1:
        m = 2
    if J < 0.0:
        if m == 0:
            s0 = -s0
            g0 = s0 - 1.0
        elif m == 1:
            s1 = -s1
            g1 = s1 - 1.0
        else:
            s2 = -s2
            g2 = s2 - 1.0
    smin = min(abs(s0), abs(s1), abs(s2))
    q0, q1, q2, w, modulus = _principal(mp, s0, s1, s2, g0, g1, g2, ev0, ev1, ev2, J, Jm1,
                                        pbar, use_pbar)
    # U columns: u_k = F v_k / s_k for the two larger stretches, the third by a cross product
    # (cyclic order keeps U a proper rotation when V is one)
    if m == 0:
        ia0, ia1, ia2, sa = v10, v11, v12, s1
        ib0, ib1, ib2, sb = v20, v21, v22, s2
    elif m == 1:
        ia0, ia1, ia2, sa = v20, v21, v22, s2
        ib0, ib1, ib2, sb = v00, v01, v02, s0
    else:
        ia0, ia1, ia2, sa = v00, v01, v02, s0
        ib0, ib1, ib2, sb = v10, v11, v12, s1
    sa = 1.0 / max(sa, 1e-12)
    sb = 1.0 / max(sb, 1e-12)
    ua0 = (f00 * ia0 + h01 * ia1 + h02 * ia2) * sa
    ua1 = (h10 * ia0 + f11 * ia1 + h12 * ia2) * sa
    ua2 = (h20 * ia0 + h21 * ia1 + f22 * ia2) * sa
    ub0 = (f00 * ib0 + h01 * ib1 + h02 * ib2) * sb
    ub1 = (h10 * ib0 + f11 * ib1 + h12 * ib2) * sb
    ub2 = (h20 * ib0 + h21 * ib1 + f22 * ib2) * sb
    um0, um1, um2 = ua1 * ub2 - ua2 * ub1, ua2 * ub0 - ua0 * ub2, ua0 * ub1 - ua1 * ub0
    if m == 0:
        u00, u01, u02, u10, u11, u12, u20, u21, u22 = um0, um1, um2, ua0, ua1, ua2, ub0, ub1, ub2
    elif m == 1:
        u00, u01, u02, u10, u11, u12, u20, u21, u22 = ub0, ub1, ub2, um0, um1, um2, ua0, ua1, ua2
    else:
        u00, u01, u02, u10, u11, u12, u20, u21, u22 = ua0, ua1, ua2, ub0, ub1, ub2, um0, um1, um2
    # P = sum_k q_k u_k v_k^T
    a0, a1, a2 = q0 * u00, q0 * u01, q0 * u02
    b0, b1, b2 = q1 * u10, q1 * u11, q1 * u12
    d0, d1, d2 = q2 * u20, q2 * u21, q2 * u22
    p00 = a0 * v00 + b0 * v10 + d0 * v20
    p01 = a0 * v01 + b0 * v11 + d0 * v21
    p02 = a0 * v02 + b0 * v12 + d0 * v22
    p10 = a1 * v00 + b1 * v10 + d1 * v20
    p11 = a1 * v01 + b1 * v11 + d1 * v21
    p12 = a1 * v02 + b1 * v12 + d1 * v22
    p20 = a2 * v00 + b2 * v10 + d2 * v20
    p21 = a2 * v01 + b2 * v11 + d2 * v21
    p22 = a2 * v02 + b2 * v12 + d2 * v22
    return p00, p01, p02, p10, p11, p12, p20, p21, p22, w, modulus, smin, J




# ------------------------------------------------------------------------------------------------
# Ogden fast path on a batch of BATCH tets at once (structure of arrays): the material point is a
# long chain of dependent operations, so one tet at a time leaves the core waiting; the same code
# written branch-free over BATCH lanes is compiled to AVX-512/AVX2 vector instructions (about
# 20 ns per tet for strain, eigenvalues, logarithms and exponentials instead of 130). A strain
# without deviator (E = q I, e.g. undeformed) is exact there (S = S_0 I); lanes it cannot take
# (nearly repeated eigenvalues, inverted or flat tets, stretches out of the polynomial ranges)
# are flagged and go through solid_point.

BATCH = 8
# rows of the batch buffer (each BATCH wide)
_R_H = 0            # 9 rows: H, row-major
_R_PBAR = 9
_R_P = 10           # 9 rows: P, row-major
_R_W, _R_C2, _R_S0, _R_J, _R_OK = 19, 20, 21, 22, 23
_R_D, _R_C, _R_EV, _R_G, _R_T = 24, 27, 30, 33, 35       # 3, 3, 3, 2, 3 rows
_R_WD, _R_GS, _R_JM1, _R_ISO = 38, 39, 40, 41
BATCH_ROWS = 42


def batch_scratch(chunks=1):
    """Scratch of `tet_forces_kernel` for `chunks` parallel chunks: (buf, done)."""
    return np.zeros((chunks, BATCH_ROWS * BATCH)), np.zeros((chunks, BATCH), dtype=np.bool_)


@njit(cache=True, error_model="numpy")
def _ogden_batch(mp, buf, use_pbar):
    """P, W, c^2, s0, J and an eligibility flag of BATCH Ogden points (material row mp) from
    their displacement gradients in buf, by the formulas of solid_point's fast path."""
    K = mp[P_K]
    for j in range(BATCH):
        h00, h01, h02 = buf[_R_H * BATCH + j], buf[(_R_H + 1) * BATCH + j], buf[(_R_H + 2) * BATCH + j]
        h10, h11, h12 = buf[(_R_H + 3) * BATCH + j], buf[(_R_H + 4) * BATCH + j], buf[(_R_H + 5) * BATCH + j]
        h20, h21, h22 = buf[(_R_H + 6) * BATCH + j], buf[(_R_H + 7) * BATCH + j], buf[(_R_H + 8) * BATCH + j]
        e00, e01, e02, e11, e12, e22, J, Jm1 = _green_strain(h00, h01, h02, h10, h11, h12, h20,
                                                             h21, h22)
        ev0, ev1, ev2, g10, g21, p2 = _eigvals_core(e00, e01, e02, e11, e12, e22)
        # E = q I (no deviator: the undeformed state, a pure dilation): S = S_0 I exactly
        iso = not p2 > 1e-200
        q = (e00 + e11 + e22) * (1.0 / 3.0)
        ev0 = q if iso else ev0
        ev1 = q if iso else ev1
        ev2 = q if iso else ev2
        g10 = 0.0 if iso else g10
        g21 = 0.0 if iso else g21
        scale = max(abs(ev0), abs(ev2))
        C0, C1, C2 = 1.0 + 2.0 * ev0, 1.0 + 2.0 * ev1, 1.0 + 2.0 * ev2
        s0, s1, s2 = math.sqrt(max(C0, 1e-300)), math.sqrt(max(C1, 1e-300)), math.sqrt(max(C2, 1e-300))
        w0, w1 = _log_ratio_args(s0, s1, s2, g10, g21)
        ok = ((J > 0.0) & (C0 > S_CLAMP * S_CLAMP) & (w0 >= -1.0 / 3.0)
              & (iso | (min(g10, g21) > FAST_GAP * scale)))
        l02 = 2.0 * _atanh_small(w0)
        l12 = 2.0 * _atanh_small(w1)
        d2 = -(l02 + l12) * (1.0 / 3.0)
        buf[_R_D * BATCH + j] = l02 + d2
        buf[(_R_D + 1) * BATCH + j] = l12 + d2
        buf[(_R_D + 2) * BATCH + j] = d2
        buf[_R_C * BATCH + j] = C0
        buf[(_R_C + 1) * BATCH + j] = C1
        buf[(_R_C + 2) * BATCH + j] = C2
        buf[_R_EV * BATCH + j] = ev0
        buf[(_R_EV + 1) * BATCH + j] = ev1
        buf[(_R_EV + 2) * BATCH + j] = ev2
        buf[_R_G * BATCH + j] = g10
        buf[(_R_G + 1) * BATCH + j] = g21
        buf[_R_T * BATCH + j] = 0.0
        buf[(_R_T + 1) * BATCH + j] = 0.0
        buf[(_R_T + 2) * BATCH + j] = 0.0
        buf[_R_WD * BATCH + j] = 0.0
        buf[_R_GS * BATCH + j] = 0.0
        buf[_R_S0 * BATCH + j] = s0
        buf[_R_J * BATCH + j] = J
        buf[_R_JM1 * BATCH + j] = Jm1
        buf[_R_OK * BATCH + j] = 1.0 if ok else 0.0
        buf[_R_ISO * BATCH + j] = 1.0 if iso else 0.0
    for k in range(int(mp[P_NTERMS])):
        mu = mp[P_MU + k]
        a = mp[P_ALPHA + k]
        mua = mu / a
        hmua = 0.5 * abs(mu * a)
        pos = a > 0.0
        for j in range(BATCH):
            d0, d1, d2 = buf[_R_D * BATCH + j], buf[(_R_D + 1) * BATCH + j], buf[(_R_D + 2) * BATCH + j]
            yi = a * d1 if pos else a * d0
            yj = a * d2 if pos else a * d1
            okx = (abs(yi) < 20.0) & (abs(yj) < 20.0)
            x0, x1, x2, sx = _ogden_term(_expm1_core(min(max(yi, -20.0), 20.0)),
                                         _expm1_core(min(max(yj, -20.0), 20.0)), pos)
            mean = sx * (1.0 / 3.0)
            buf[_R_T * BATCH + j] += mu * (x0 - mean)
            buf[(_R_T + 1) * BATCH + j] += mu * (x1 - mean)
            buf[(_R_T + 2) * BATCH + j] += mu * (x2 - mean)
            buf[_R_WD * BATCH + j] += mua * sx
            buf[_R_GS * BATCH + j] += hmua * (1.0 + max(x0, x1, x2))
            if not okx:
                buf[_R_OK * BATCH + j] = 0.0
    iform2 = mp[P_IFORM] == 2.0
    rho = mp[P_RHO]
    for j in range(BATCH):
        J, Jm1 = buf[_R_J * BATCH + j], buf[_R_JM1 * BATCH + j]
        w = buf[_R_WD * BATCH + j]
        if use_pbar:
            pv = buf[_R_PBAR * BATCH + j]
        elif iform2:
            # K (J - 1 - ln J) with ln J = 2 atanh(Jm1 / (2 + J - 1)), J in [1/2, 2]
            wj = Jm1 / (2.0 + Jm1)
            if not (abs(wj) <= 1.0 / 3.0 and J >= J_CLAMP):
                buf[_R_OK * BATCH + j] = 0.0
            w += K * (Jm1 - 2.0 * _atanh_small(min(max(wj, -1.0 / 3.0), 1.0 / 3.0)))
            pv = K * Jm1 / J
        else:
            w += 0.5 * K * Jm1 * Jm1
            pv = K * Jm1
        ktan = K / (J * J) if (iform2 and not use_pbar) else K
        C0, C1, C2 = buf[_R_C * BATCH + j], buf[(_R_C + 1) * BATCH + j], buf[(_R_C + 2) * BATCH + j]
        pj = pv * J
        ic = 1.0 / (C0 * C1 * C2)
        S0 = (buf[_R_T * BATCH + j] + pj) * (C1 * C2 * ic)
        S1 = (buf[(_R_T + 1) * BATCH + j] + pj) * (C0 * C2 * ic)
        S2 = (buf[(_R_T + 2) * BATCH + j] + pj) * (C0 * C1 * ic)
        h00, h01, h02 = buf[_R_H * BATCH + j], buf[(_R_H + 1) * BATCH + j], buf[(_R_H + 2) * BATCH + j]
        h10, h11, h12 = buf[(_R_H + 3) * BATCH + j], buf[(_R_H + 4) * BATCH + j], buf[(_R_H + 5) * BATCH + j]
        h20, h21, h22 = buf[(_R_H + 6) * BATCH + j], buf[(_R_H + 7) * BATCH + j], buf[(_R_H + 8) * BATCH + j]
        e00, e01, e02, e11, e12, e22, _, _ = _green_strain(h00, h01, h02, h10, h11, h12, h20, h21,
                                                           h22)
        S00, S11, S22, S01, S02, S12 = _spectral(
            e00, e01, e02, e11, e12, e22, buf[_R_EV * BATCH + j], buf[(_R_EV + 1) * BATCH + j],
            buf[(_R_EV + 2) * BATCH + j], buf[_R_G * BATCH + j], buf[(_R_G + 1) * BATCH + j],
            S0, S1, S2)
        if buf[_R_ISO * BATCH + j] != 0.0:
            S00 = S11 = S22 = S0
            S01 = S02 = S12 = 0.0
        p00, p01, p02, p10, p11, p12, p20, p21, p22 = _f_times_s(
            h00, h01, h02, h10, h11, h12, h20, h21, h22, S00, S11, S22, S01, S02, S12)
        buf[_R_P * BATCH + j] = p00
        buf[(_R_P + 1) * BATCH + j] = p01
        buf[(_R_P + 2) * BATCH + j] = p02
        buf[(_R_P + 3) * BATCH + j] = p10
        buf[(_R_P + 4) * BATCH + j] = p11
        buf[(_R_P + 5) * BATCH + j] = p12
        buf[(_R_P + 6) * BATCH + j] = p20
        buf[(_R_P + 7) * BATCH + j] = p21
        buf[(_R_P + 8) * BATCH + j] = p22
        buf[_R_W * BATCH + j] = w
        buf[_R_C2 * BATCH + j] = (ktan + 4.0 * buf[_R_GS * BATCH + j] / 3.0) / rho


# ------------------------------------------------------------------------------------------------
# 4-node tetrahedra

@njit(cache=True, error_model="numpy")
def tet_forces_kernel(tet_nodes, tet_inv_dm, tet_volume, tet_h0, tet_mscale, tet_mat, mat_params,
                      x0, x, f, use_pbar, node_p, store_p, out_p, buf, done):
    """Subtract the tet internal forces from f; return (energy, max c^2/h^2, inverted count).

    f_a = -V0 P grad N_a, grad N_a (a = 1..3) the rows of Dm^-1, f_0 = -(f_1 + f_2 + f_3).
    Tets are taken BATCH at a time: H of all, then the Ogden fast path (_ogden_batch) once per
    Ogden material present in the batch, solid_point for the lanes it does not take; a tet's
    result does not depend on its batch. `buf` (BATCH_ROWS * BATCH) and `done` (BATCH, bool)
    are its scratch (`batch_scratch`), passed in so that the time loop allocates nothing.
    """
    energy = 0.0
    rate = 0.0
    inverted = 0
    m = tet_nodes.shape[0]
    for start in range(0, m, BATCH):
        nb = min(BATCH, m - start)
        for j in range(BATCH):
            done[j] = j >= nb
            if j >= nb:
                for r in range(9):
                    buf[(_R_H + r) * BATCH + j] = 0.0
                continue
            e = start + j
            n0, n1, n2, n3 = tet_nodes[e, 0], tet_nodes[e, 1], tet_nodes[e, 2], tet_nodes[e, 3]
            B = tet_inv_dm[e]
            for i in range(3):
                # H = Du Dm^-1, Du the displacement differences (columns: nodes 1..3 minus node 0)
                u0 = x[n0, i] - x0[n0, i]
                d0 = x[n1, i] - x0[n1, i] - u0
                d1 = x[n2, i] - x0[n2, i] - u0
                d2 = x[n3, i] - x0[n3, i] - u0
                buf[(_R_H + 3 * i) * BATCH + j] = d0 * B[0, 0] + d1 * B[1, 0] + d2 * B[2, 0]
                buf[(_R_H + 3 * i + 1) * BATCH + j] = d0 * B[0, 1] + d1 * B[1, 1] + d2 * B[2, 1]
                buf[(_R_H + 3 * i + 2) * BATCH + j] = d0 * B[0, 2] + d1 * B[1, 2] + d2 * B[2, 2]
            pbar = 0.0
            if use_pbar:
                pbar = 0.25 * (node_p[n0] + node_p[n1] + node_p[n2] + node_p[n3])
            buf[_R_PBAR * BATCH + j] = pbar
        for j0 in range(nb):
            if done[j0]:
                continue
            mi = tet_mat[start + j0]
            mp = mat_params[mi]
            ogden = mp[0] == KIND_OGDEN
            if ogden:
                _ogden_batch(mp, buf, use_pbar)
            for j in range(j0, nb):
                e = start + j
                if done[j] or tet_mat[e] != mi:
                    continue
                done[j] = True
                if ogden and buf[_R_OK * BATCH + j] != 0.0:
                    p00, p01, p02 = (buf[_R_P * BATCH + j], buf[(_R_P + 1) * BATCH + j],
                                     buf[(_R_P + 2) * BATCH + j])
                    p10, p11, p12 = (buf[(_R_P + 3) * BATCH + j], buf[(_R_P + 4) * BATCH + j],
                                     buf[(_R_P + 5) * BATCH + j])
                    p20, p21, p22 = (buf[(_R_P + 6) * BATCH + j], buf[(_R_P + 7) * BATCH + j],
                                     buf[(_R_P + 8) * BATCH + j])
                    w, c2 = buf[_R_W * BATCH + j], buf[_R_C2 * BATCH + j]
                    smin, J = buf[_R_S0 * BATCH + j], buf[_R_J * BATCH + j]
                else:
                    p00, p01, p02, p10, p11, p12, p20, p21, p22, w, c2, smin, J = solid_point(
                        mp, buf[_R_H * BATCH + j], buf[(_R_H + 1) * BATCH + j],
                        buf[(_R_H + 2) * BATCH + j], buf[(_R_H + 3) * BATCH + j],
                        buf[(_R_H + 4) * BATCH + j], buf[(_R_H + 5) * BATCH + j],
                        buf[(_R_H + 6) * BATCH + j], buf[(_R_H + 7) * BATCH + j],
                        buf[(_R_H + 8) * BATCH + j], buf[_R_PBAR * BATCH + j], use_pbar and ogden)
                V = tet_volume[e]
                energy += V * w
                if J <= 0.0:
                    inverted += 1
                h = tet_h0[e] * max(smin, 0.1)
                r = c2 / (h * h * tet_mscale[e])
                if r > rate:
                    rate = r
                if store_p:
                    out_p[e, 0, 0], out_p[e, 0, 1], out_p[e, 0, 2] = p00, p01, p02
                    out_p[e, 1, 0], out_p[e, 1, 1], out_p[e, 1, 2] = p10, p11, p12
                    out_p[e, 2, 0], out_p[e, 2, 1], out_p[e, 2, 2] = p20, p21, p22
                # forces on nodes 1..3: V P B^T
                B = tet_inv_dm[e]
                b00, b01, b02 = B[0, 0], B[0, 1], B[0, 2]
                b10, b11, b12 = B[1, 0], B[1, 1], B[1, 2]
                b20, b21, b22 = B[2, 0], B[2, 1], B[2, 2]
                f10 = V * (p00 * b00 + p01 * b01 + p02 * b02)
                f11 = V * (p10 * b00 + p11 * b01 + p12 * b02)
                f12 = V * (p20 * b00 + p21 * b01 + p22 * b02)
                f20 = V * (p00 * b10 + p01 * b11 + p02 * b12)
                f21 = V * (p10 * b10 + p11 * b11 + p12 * b12)
                f22 = V * (p20 * b10 + p21 * b11 + p22 * b12)
                f30 = V * (p00 * b20 + p01 * b21 + p02 * b22)
                f31 = V * (p10 * b20 + p11 * b21 + p12 * b22)
                f32 = V * (p20 * b20 + p21 * b21 + p22 * b22)
                n0, n1, n2, n3 = tet_nodes[e, 0], tet_nodes[e, 1], tet_nodes[e, 2], tet_nodes[e, 3]
                f[n1, 0] -= f10
                f[n1, 1] -= f11
                f[n1, 2] -= f12
                f[n2, 0] -= f20
                f[n2, 1] -= f21
                f[n2, 2] -= f22
                f[n3, 0] -= f30
                f[n3, 1] -= f31
                f[n3, 2] -= f32
                f[n0, 0] += f10 + f20 + f30
                f[n0, 1] += f11 + f21 + f31
                f[n0, 2] += f12 + f22 + f32
    return energy, rate, inverted


@njit(cache=True, parallel=True)
def tet_forces_parallel_kernel(tet_nodes, tet_inv_dm, tet_volume, tet_h0, tet_mscale, tet_mat,
                               mat_params, x0, x, f, use_pbar, node_p, fbuf, sums, dummy_p,
                               buf, done):
    """tet_forces_kernel on len(fbuf) contiguous chunks of elements in parallel, each into its
    own force buffer (no write races), then summed into f. Optional: on a loaded 2-core machine
    the serial kernel was faster."""
    nt = fbuf.shape[0]
    m = tet_nodes.shape[0]
    for t in prange(nt):
        a = t * m // nt
        b = (t + 1) * m // nt
        fbuf[t, :, :] = 0.0
        e_, r_, i_ = tet_forces_kernel(tet_nodes[a:b], tet_inv_dm[a:b], tet_volume[a:b],
                                       tet_h0[a:b], tet_mscale[a:b], tet_mat[a:b], mat_params,
                                       x0, x, fbuf[t], use_pbar, node_p, False, dummy_p,
                                       buf[t], done[t])
        sums[t, 0] = e_
        sums[t, 1] = r_
        sums[t, 2] = i_
    energy = 0.0
    rate = 0.0
    inverted = 0
    for t in range(nt):
        energy += sums[t, 0]
        rate = max(rate, sums[t, 1])
        inverted += int(sums[t, 2])
        for n in range(f.shape[0]):
            f[n, 0] += fbuf[t, n, 0]
            f[n, 1] += fbuf[t, n, 1]
            f[n, 2] += fbuf[t, n, 2]
    return energy, rate, inverted


@njit(cache=True)
def tet_nodal_pressure_kernel(tet_nodes, tet_volume, tet_mat, mat_params, node_vol0, x,
                              node_vol, node_p):
    """Averaged nodal pressure (Bonet & Burton 1998) for the Ogden tets; returns U energy.

    J_n = (sum over the node's tets of v_e/4) / (sum of V_e/4); the volumetric energy is
    sum_n sum_{e at n} V_e/4 U_e(J_n); its gradient gives each tet the pressure
    pbar_e = 1/4 sum_{n in e} p_n with p_n = sum_{e at n} V_e/4 U'_e(J_n) / V0_n.
    """
    node_vol[:] = 0.0
    node_p[:] = 0.0
    for e in range(tet_nodes.shape[0]):
        if mat_params[tet_mat[e], 0] != KIND_OGDEN:
            continue
        n0, n1, n2, n3 = tet_nodes[e, 0], tet_nodes[e, 1], tet_nodes[e, 2], tet_nodes[e, 3]
        a0, a1, a2 = x[n1, 0] - x[n0, 0], x[n1, 1] - x[n0, 1], x[n1, 2] - x[n0, 2]
        b0, b1, b2 = x[n2, 0] - x[n0, 0], x[n2, 1] - x[n0, 1], x[n2, 2] - x[n0, 2]
        c0, c1, c2 = x[n3, 0] - x[n0, 0], x[n3, 1] - x[n0, 1], x[n3, 2] - x[n0, 2]
        v = (a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)) / 24.0
        node_vol[n0] += v
        node_vol[n1] += v
        node_vol[n2] += v
        node_vol[n3] += v
    energy = 0.0
    for e in range(tet_nodes.shape[0]):
        mp = mat_params[tet_mat[e]]
        if mp[0] != KIND_OGDEN:
            continue
        q = 0.25 * tet_volume[e]
        for k in range(4):
            n = tet_nodes[e, k]
            Jn = node_vol[n] / node_vol0[n]
            uu, du, _ = _volumetric(mp, Jn, Jn - 1.0)
            energy += q * uu
            node_p[n] += q * du / node_vol0[n]
    return energy


# ------------------------------------------------------------------------------------------------
# 8-node bricks (trilinear, 2x2x2 Gauss points, corotated per point)

@njit(cache=True)
def brick_forces_kernel(brick_nodes, brick_grad, brick_weight, brick_h0, brick_mscale, brick_mat,
                        mat_params,
                        x0, x, f):
    """Subtract the brick internal forces from f: f_a -= sum_g w_g P_g grad N_a(g)."""
    energy = 0.0
    rate = 0.0
    inverted = 0
    # a run-time False (a literal False would compile solid_point a second time, ~5 s cold start)
    no_pbar = brick_nodes.shape[0] < 0
    for e in range(brick_nodes.shape[0]):
        mp = mat_params[brick_mat[e]]
        smin_e = 1.0
        for g in range(8):
            h00 = h01 = h02 = h10 = h11 = h12 = h20 = h21 = h22 = 0.0
            for a in range(8):
                n = brick_nodes[e, a]
                u0 = x[n, 0] - x0[n, 0]
                u1 = x[n, 1] - x0[n, 1]
                u2 = x[n, 2] - x0[n, 2]
                ga0, ga1, ga2 = brick_grad[e, g, a, 0], brick_grad[e, g, a, 1], brick_grad[e, g, a, 2]
                h00 += u0 * ga0
                h01 += u0 * ga1
                h02 += u0 * ga2
                h10 += u1 * ga0
                h11 += u1 * ga1
                h12 += u1 * ga2
                h20 += u2 * ga0
                h21 += u2 * ga1
                h22 += u2 * ga2
            p00, p01, p02, p10, p11, p12, p20, p21, p22, w, c2, smin, J = solid_point(
                mp, h00, h01, h02, h10, h11, h12, h20, h21, h22, 0.0, no_pbar)
            wg = brick_weight[e, g]
            energy += wg * w
            if J <= 0.0:
                inverted += 1
            smin_e = min(smin_e, smin)
            for a in range(8):
                n = brick_nodes[e, a]
                ga0, ga1, ga2 = brick_grad[e, g, a, 0], brick_grad[e, g, a, 1], brick_grad[e, g, a, 2]
                f[n, 0] -= wg * (p00 * ga0 + p01 * ga1 + p02 * ga2)
                f[n, 1] -= wg * (p10 * ga0 + p11 * ga1 + p12 * ga2)
                f[n, 2] -= wg * (p20 * ga0 + p21 * ga1 + p22 * ga2)
        h = brick_h0[e] * max(smin_e, 0.1)
        r = mp[P_MODULUS] / mp[P_RHO] / (h * h * brick_mscale[e])
        if r > rate:
            rate = r
    return energy, rate, inverted


# ------------------------------------------------------------------------------------------------
# 3-node membrane shells

@njit(cache=True)
def shell_forces_kernel(shell_nodes, shell_frame, shell_inv_dm, shell_area, shell_thick,
                        shell_h0, shell_mscale, shell_mat, mat_params, x0, x, f):
    """Subtract corotational CST membrane forces from f.

    F (3x2) = E + H with E the rest in-plane basis and H = Du Dm^-1; C = F^T F = I + 2 Eg;
    F = R U with U = sqrt(C); Biot strain U - I; plane-stress Hooke in the rotated frame:
    sigma = 2G (U - I) + lam_ps tr(U - I) I, lam_ps = 2G nu / (1 - nu); P = R sigma = F S with
    S = sum_k (sigma_k / s_k) n_k n_k^T; f_a = -A0 t P grad N_a.
    """
    energy = 0.0
    rate = 0.0
    for e in range(shell_nodes.shape[0]):
        n0, n1, n2 = shell_nodes[e, 0], shell_nodes[e, 1], shell_nodes[e, 2]
        mp = mat_params[shell_mat[e]]
        nu = mp[P_NU]
        G2 = 2.0 * mp[P_G]
        lam = G2 * nu / (1.0 - nu)
        d00 = x[n1, 0] - x0[n1, 0] - (x[n0, 0] - x0[n0, 0])
        d10 = x[n1, 1] - x0[n1, 1] - (x[n0, 1] - x0[n0, 1])
        d20 = x[n1, 2] - x0[n1, 2] - (x[n0, 2] - x0[n0, 2])
        d01 = x[n2, 0] - x0[n2, 0] - (x[n0, 0] - x0[n0, 0])
        d11 = x[n2, 1] - x0[n2, 1] - (x[n0, 1] - x0[n0, 1])
        d21 = x[n2, 2] - x0[n2, 2] - (x[n0, 2] - x0[n0, 2])
        B = shell_inv_dm[e]
        b00, b01, b10, b11 = B[0, 0], B[0, 1], B[1, 0], B[1, 1]
        h00 = d00 * b00 + d01 * b10
        h01 = d00 * b01 + d01 * b11
        h10 = d10 * b00 + d11 * b10
        h11 = d10 * b01 + d11 * b11
        h20 = d20 * b00 + d21 * b10
        h21 = d20 * b01 + d21 * b11
        E = shell_frame[e]
        f00, f01 = E[0, 0] + h00, E[0, 1] + h01
        f10, f11 = E[1, 0] + h10, E[1, 1] + h11
        f20, f21 = E[2, 0] + h20, E[2, 1] + h21
        # Green strain Eg = (E^T H + H^T E + H^T H) / 2 (E^T E = I)
        eh00 = E[0, 0] * h00 + E[1, 0] * h10 + E[2, 0] * h20
        eh01 = E[0, 0] * h01 + E[1, 0] * h11 + E[2, 0] * h21
        eh10 = E[0, 1] * h00 + E[1, 1] * h10 + E[2, 1] * h20
        eh11 = E[0, 1] * h01 + E[1, 1] * h11 + E[2, 1] * h21
        g00 = eh00 + 0.5 * (h00 * h00 + h10 * h10 + h20 * h20)
        g11 = eh11 + 0.5 * (h01 * h01 + h11 * h11 + h21 * h21)
        g01 = 0.5 * (eh01 + eh10 + h00 * h01 + h10 * h11 + h20 * h21)
        # closed-form 2x2 eigen-decomposition: principal direction na = (cos th, sin th) with
        # (cos 2th, sin 2th) = (half, g01) / rad (no trigonometric calls)
        mean = 0.5 * (g00 + g11)
        half = 0.5 * (g00 - g11)
        rad = math.sqrt(half * half + g01 * g01)
        ea, eb = mean + rad, mean - rad
        c2t, s2t = 1.0, 0.0
        if rad > 0.0:
            c2t, s2t = half / rad, g01 / rad
        sA = math.sqrt(max(1.0 + 2.0 * ea, 1e-24))
        sB = math.sqrt(max(1.0 + 2.0 * eb, 1e-24))
        gA = 2.0 * ea / (1.0 + sA)
        gB = 2.0 * eb / (1.0 + sB)
        tr = gA + gB
        sigA = G2 * gA + lam * tr
        sigB = G2 * gB + lam * tr
        energy += shell_area[e] * shell_thick[e] * (0.5 * G2 * (gA * gA + gB * gB)
                                                    + 0.5 * lam * tr * tr)
        qa, qb = sigA / sA, sigB / sB
        # S = qa na na^T + qb nb nb^T, nb = (-sin th, cos th)
        qm, qd = 0.5 * (qa + qb), 0.5 * (qa - qb)
        s00 = qm + qd * c2t
        s11 = qm - qd * c2t
        s01 = qd * s2t
        p00 = f00 * s00 + f01 * s01
        p01 = f00 * s01 + f01 * s11
        p10 = f10 * s00 + f11 * s01
        p11 = f10 * s01 + f11 * s11
        p20 = f20 * s00 + f21 * s01
        p21 = f20 * s01 + f21 * s11
        V = shell_area[e] * shell_thick[e]
        fa0 = V * (p00 * b00 + p01 * b01)
        fa1 = V * (p10 * b00 + p11 * b01)
        fa2 = V * (p20 * b00 + p21 * b01)
        fb0 = V * (p00 * b10 + p01 * b11)
        fb1 = V * (p10 * b10 + p11 * b11)
        fb2 = V * (p20 * b10 + p21 * b11)
        f[n1, 0] -= fa0
        f[n1, 1] -= fa1
        f[n1, 2] -= fa2
        f[n2, 0] -= fb0
        f[n2, 1] -= fb1
        f[n2, 2] -= fb2
        f[n0, 0] += fa0 + fb0
        f[n0, 1] += fa1 + fb1
        f[n0, 2] += fa2 + fb2
        h = shell_h0[e] * min(sA, sB)
        r = mp[P_E] / (mp[P_RHO] * (1.0 - nu * nu)) / (h * h * shell_mscale[e])
        if r > rate:
            rate = r
    return energy, rate


# ------------------------------------------------------------------------------------------------
# wrappers

def tet_forces(model, state, f=None, out_p=None):
    """Subtract tet forces from `f` (default state.node_f). Returns (energy, rate, inverted)."""
    f = state.node_f if f is None else f
    e_vol = 0.0
    use_pbar = bool(model.pressure_average)
    if use_pbar:
        e_vol = tet_nodal_pressure_kernel(model.tet_nodes, model.tet_volume, model.tet_mat,
                                          model.mat_params, model.node_vol0, state.node_x,
                                          state.node_vol, state.node_p)
    store = out_p is not None
    if state.tet_fbuf is not None and not store:
        energy, rate, inverted = tet_forces_parallel_kernel(
            model.tet_nodes, model.tet_inv_dm, model.tet_volume, model.tet_h0, model.tet_mscale,
            model.tet_mat, model.mat_params, model.node_x, state.node_x, f, use_pbar,
            state.node_p, state.tet_fbuf, state.tet_sums, state.tet_p_dummy,
            state.tet_batch_buf, state.tet_batch_done)
        return energy + e_vol, rate, inverted
    energy, rate, inverted = tet_forces_kernel(
        model.tet_nodes, model.tet_inv_dm, model.tet_volume, model.tet_h0, model.tet_mscale,
        model.tet_mat,
        model.mat_params, model.node_x, state.node_x, f, use_pbar, state.node_p, store,
        out_p if store else state.tet_p_dummy, state.tet_batch_buf[0], state.tet_batch_done[0])
    return energy + e_vol, rate, inverted


def tet_first_pk(model, state):
    """First Piola-Kirchhoff stress of every tet (m, 3, 3), GPa (for tests and output)."""
    out = np.zeros((model.tet_count, 3, 3))
    scratch = np.zeros_like(state.node_f)
    tet_forces(model, state, scratch, out)
    return out


def tet_cauchy(model, state):
    """Cauchy stress sigma = P F^T / J of every tet (m, 3, 3), GPa."""
    P = tet_first_pk(model, state)
    x = state.node_x[model.tet_nodes]
    Ds = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0], x[:, 3] - x[:, 0]], axis=2)
    F = Ds @ model.tet_inv_dm
    J = np.linalg.det(F)
    return P @ np.transpose(F, (0, 2, 1)) / J[:, None, None]


def brick_forces(model, state, f=None):
    f = state.node_f if f is None else f
    return brick_forces_kernel(model.brick_nodes, model.brick_grad, model.brick_weight,
                               model.brick_h0, model.brick_mscale, model.brick_mat, model.mat_params,
                               model.node_x, state.node_x, f)


def shell_forces(model, state, f=None):
    f = state.node_f if f is None else f
    return shell_forces_kernel(model.shell_nodes, model.shell_frame, model.shell_inv_dm,
                               model.shell_area, model.shell_thick, model.shell_h0,
                               model.shell_mscale, model.shell_mat, model.mat_params, model.node_x, state.node_x, f)


# ------------------------------------------------------------------------------------------------
# per-element stable-step rates (for re-scaling masses in the quasi-static driver)

@njit(cache=True)
def tet_rates_kernel(tet_nodes, tet_inv_dm, tet_h0, tet_mat, mat_params, x0, x, use_pbar,
                     node_p, out):
    """out[e] = c^2 / h^2 of every tet in its current shape (before mass scaling): the same
    estimate as tet_forces_kernel's rate, element by element."""
    for e in range(tet_nodes.shape[0]):
        n0, n1, n2, n3 = tet_nodes[e, 0], tet_nodes[e, 1], tet_nodes[e, 2], tet_nodes[e, 3]
        d = np.empty((3, 3))
        for i in range(3):
            u0 = x[n0, i] - x0[n0, i]
            d[i, 0] = x[n1, i] - x0[n1, i] - u0
            d[i, 1] = x[n2, i] - x0[n2, i] - u0
            d[i, 2] = x[n3, i] - x0[n3, i] - u0
        B = tet_inv_dm[e]
        h = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                h[i, j] = d[i, 0] * B[0, j] + d[i, 1] * B[1, j] + d[i, 2] * B[2, j]
        mp = mat_params[tet_mat[e]]
        pbar = 0.0
        if use_pbar:
            pbar = 0.25 * (node_p[n0] + node_p[n1] + node_p[n2] + node_p[n3])
        res = solid_point(mp, h[0, 0], h[0, 1], h[0, 2], h[1, 0], h[1, 1], h[1, 2], h[2, 0],
                          h[2, 1], h[2, 2], pbar, use_pbar and mp[0] == KIND_OGDEN)
        c2, smin = res[10], res[11]
        hh = tet_h0[e] * max(smin, 0.1)
        out[e] = c2 / (hh * hh)


def tet_rates(model, state):
    """c^2 / h^2 of every tet at state.node_x (m,), before mass scaling."""
    out = np.zeros(model.tet_count)
    tet_rates_kernel(model.tet_nodes, model.tet_inv_dm, model.tet_h0, model.tet_mat,
                     model.mat_params, model.node_x, state.node_x, bool(model.pressure_average),
                     state.node_p, out)
    return out


def shell_rates(model, state):
    """c^2 / h^2 of every shell at state.node_x (m,), before mass scaling (as the kernel:
    h = h0 x the smaller in-plane stretch)."""
    if model.shell_count == 0:
        return np.zeros(0)
    x, X = state.node_x[model.shell_nodes], model.node_x[model.shell_nodes]
    D = np.stack([x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]], axis=2) - np.stack(
        [X[:, 1] - X[:, 0], X[:, 2] - X[:, 0]], axis=2)
    F = model.shell_frame[:, :, :2] + D @ model.shell_inv_dm
    C = np.transpose(F, (0, 2, 1)) @ F
    mean = 0.5 * (C[:, 0, 0] + C[:, 1, 1])
    rad = np.sqrt((0.5 * (C[:, 0, 0] - C[:, 1, 1])) ** 2 + C[:, 0, 1] ** 2)
    smin = np.sqrt(np.maximum(mean - rad, 1e-24))
    mp = model.mat_params[model.shell_mat]
    c2 = mp[:, P_E] / (mp[:, P_RHO] * (1.0 - mp[:, P_NU] ** 2))
    h = model.shell_h0 * smin
    return c2 / (h * h)
