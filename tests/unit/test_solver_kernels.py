"""Closed-form 3x3 symmetric eigen-decomposition and material factories."""

import sys
from pathlib import Path

import numpy as np
import pytest

from gripcomfort import InputError
from gripcomfort.solver import materials as mats
from gripcomfort.solver.elements import sym_eig3

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "verification"))
from test_patch import expected_pk1  # noqa: E402  (the one independent SVD reference)


def _check(A):
    r = sym_eig3(A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2])
    ev = np.array(r[:3])
    V = np.array(r[3:]).reshape(3, 3).T            # columns v0, v1, v2
    scale = max(np.abs(A).max(), 1e-300)
    assert np.allclose(np.sort(ev), np.linalg.eigvalsh(A), atol=1e-12 * scale)
    assert np.allclose(A @ V, V * ev, atol=1e-7 * scale)
    assert np.allclose(V.T @ V, np.eye(3), atol=1e-12)
    assert np.linalg.det(V) == pytest.approx(1.0, abs=1e-12)


def test_random_and_degenerate_matrices():
    rng = np.random.default_rng(1)
    for _ in range(200):
        B = rng.normal(size=(3, 3))
        _check(B + B.T)
    for ev in ([1.0, 1.0, 2.0], [3.0, -1.0, -1.0], [0.5, 0.5, 0.5], [1e-9, 2e-9, 2e-9]):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        _check(Q @ np.diag(ev) @ Q.T)
    _check(np.diag([3.0, 1.0, 2.0]))
    _check(np.zeros((3, 3)))


def test_material_constants():
    m = mats.ogden(1e-6, [2e-6], [2.0], nu=0.3)       # neo-Hooke-like: mu0 = 2e-6
    assert m.shear_modulus == pytest.approx(2e-6)
    assert m.bulk_modulus == pytest.approx(2e-6 * 2 * 1.3 / (3 * 0.4))
    e = mats.elastic(1e-6, 2.6, 0.3)
    assert e.shear_modulus == pytest.approx(1.0)
    with pytest.raises(InputError):
        mats.elastic(1e-6, -1.0, 0.3)
    with pytest.raises(InputError):
        mats.ogden(1e-6, [1e-6], [0.0])
    fat = mats.paper_fat()
    assert fat.law == "LAW42" and "two_term_kpa" in fat.name
    assert mats.table3()["skin"]["E"] == 8.0e-5


@pytest.mark.parametrize("law", ["LAW1", "LAW42"])
def test_material_point_both_paths_match_svd(law):
    """The fast spectral-projection path (distinct eigenvalues) and the eigenvector path
    (near-repeated eigenvalues) both give P of an independent SVD, including across the gap
    threshold where the kernel switches between them."""
    from gripcomfort.solver.elements import solid_point
    material = (mats.elastic(1e-6, 1e-3, 0.3) if law == "LAW1"
                else mats.ogden(1e-6, [15.7e-6, 9.32e-6], [-1.21, 9.34], nu=0.48))
    rng = np.random.default_rng(3)
    cases = [np.eye(3) + 0.3 * rng.normal(size=(3, 3)) for _ in range(100)]
    for gap in (0.5, 2e-2, 1.01e-2, 0.99e-2, 1e-3, 1e-6, 0.0):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        Q *= np.sign(np.linalg.det(Q))
        R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        R *= np.sign(np.linalg.det(R))
        cases.append(R @ np.diag([1.2, 0.9, 0.9 * (1 + gap)]) @ Q.T)
    for F in cases:
        if np.linalg.det(F) <= 0.1 or np.linalg.svd(F, compute_uv=False).min() < 0.2:
            continue
        r = solid_point(material.params, *(F - np.eye(3)).ravel(), 0.0, False)
        P = np.array(r[:9]).reshape(3, 3)
        ref = expected_pk1(material, F)
        assert np.abs(P - ref).max() <= 1e-9 * np.abs(ref).max()


@pytest.mark.parametrize("law", ["LAW1", "LAW42"])
@pytest.mark.parametrize("depth", [0.5, 0.02, -0.3, -0.7])
def test_inverted_tet_is_pushed_back(law, depth):
    """Invertible elements (Irving et al. 2004): a tet whose apex is pushed to height `depth`
    (through its base when negative) gets a force on the apex that points back up, finite.
    (Not at -1: F = diag(1, 1, -1) is the mirror image, where the three singular values tie
    and which one is negated, hence the push direction, is arbitrary.)"""
    from gripcomfort.solver import elements
    from gripcomfort.solver.model import ModelBuilder, State
    material = (mats.elastic(1e-6, 1e-3, 0.3) if law == "LAW1"
                else mats.ogden(1e-6, [15.7e-6, 9.32e-6], [-1.21, 9.34], nu=0.48))
    X = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.3, 1.0]])
    b = ModelBuilder()
    b.add_nodes(X)
    b.add_tets([[0, 1, 2, 3]], b.add_material(material))
    model = b.finalize()
    state = State(model)
    state.node_x[3, 2] = depth
    f = np.zeros((4, 3))
    energy, _, inverted = elements.tet_forces(model, state, f)
    assert np.all(np.isfinite(f)) and np.isfinite(energy) and energy > 0
    assert f[3, 2] > 0
    assert inverted == (1 if depth < 0 else 0)
    assert np.allclose(f.sum(axis=0), 0.0, atol=1e-12 * np.abs(f).max())


def test_parallel_tet_kernel_matches_serial():
    from gripcomfort.solver import elements
    from gripcomfort.solver.blocks import box_tets, distort_interior
    from gripcomfort.solver.model import ModelBuilder, State
    X, T = box_tets((4, 3, 3))
    X, _ = distort_interior(X, 0.05)
    out = []
    for threads in (0, 2, 3):
        b = ModelBuilder()
        b.add_nodes(X)
        b.add_tets(T, b.add_material(mats.ogden(1e-6, [15.7e-6, 9.32e-6], [-1.21, 9.34])))
        model = b.finalize(threads=threads, pressure_average=True)
        state = State(model)
        state.node_x[:] = X + 0.03 * np.sin(7 * X)
        f = np.zeros_like(X)
        res = elements.tet_forces(model, state, f)
        out.append((f, res))
    for f, res in out[1:]:
        assert np.allclose(f, out[0][0], rtol=0, atol=1e-13 * np.abs(out[0][0]).max())
        assert res[0] == pytest.approx(out[0][1][0], rel=1e-12)
        assert res[1] == out[0][1][1] and res[2] == out[0][1][2]


def test_closed_form_eigenvalues_and_gaps():
    """sym_eigvals3 (Newton on the characteristic cubic) gives the eigenvalues of an independent
    solver and the gaps e1 - e0, e2 - e1 within the conditioning of a cubic root: an error of a
    few eps * spread^2 / (smallest gap) (the arccos form it replaced had the same), down to a
    gap of 1e-6 of the spread; a wrong root or a lost sign fails by orders of magnitude."""
    from gripcomfort.solver.elements import sym_eigvals3
    eps = np.finfo(float).eps
    rng = np.random.default_rng(7)
    cases = []
    for _ in range(300):
        B = rng.normal(size=(3, 3))
        cases.append(0.1 * (B + B.T))
    for rel in (1e-2, 1e-4, 1e-6):
        for _ in range(50):
            Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            ev = np.array([-0.3, 0.1, 0.1 + 0.4 * rel])
            cases.append(Q @ np.diag(ev if rng.random() < 0.5 else -ev[::-1]) @ Q.T)
    for A in cases:
        A = 0.5 * (A + A.T)
        e0, e1, e2, g10, g21 = sym_eigvals3(A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2])
        ref = np.linalg.eigvalsh(A)
        gaps = np.diff(ref)
        spread = ref[2] - ref[0]
        tol = 8 * eps * (spread ** 2 / gaps.min() + np.abs(ref).max())
        assert np.abs(np.array([e0, e1, e2]) - ref).max() <= tol
        assert np.abs(np.array([g10, g21]) - gaps).max() <= tol
    assert sym_eigvals3(0.2, 0.0, 0.0, 0.2, 0.0, 0.2) == (0.2, 0.2, 0.2, 0.0, 0.0)


def test_inlined_expm1_and_atanh_match_libm():
    """The branch-free expm1 (|x| < 20) and atanh (|w| <= 1/3) of the vectorised Ogden batch are
    within 4 ulp of numpy's libm, including tiny arguments (relative precision near 0)."""
    from numba import njit
    from gripcomfort.solver.elements import _atanh_small, _expm1_core

    @njit
    def evaluate(x, w, a, b):
        for i in range(x.size):
            a[i] = _expm1_core(x[i])
        for i in range(w.size):
            b[i] = _atanh_small(w[i])

    rng = np.random.default_rng(0)
    x = np.concatenate([rng.uniform(-19.9, 19.9, 20000), rng.uniform(-1e-6, 1e-6, 2000),
                        [0.0, 1e-300, 0.3465735902799, -0.3465735902799]])
    w = np.concatenate([rng.uniform(-1 / 3, 1 / 3, 20000), rng.uniform(-1e-8, 1e-8, 2000)])
    a, b = np.empty_like(x), np.empty_like(w)
    evaluate(x, w, a, b)
    ulp = lambda got, ref: np.abs(got - ref) / np.spacing(np.maximum(np.abs(ref), 1e-300))
    assert ulp(a, np.expm1(x)).max() <= 4
    assert ulp(b, np.arctanh(w)).max() <= 4


def _mixed_model():
    """A distorted block with three materials interleaved (two Ogden, one linear elastic, one
    Ogden with Iform 2), so that batches hold mixed materials."""
    from gripcomfort.solver.blocks import box_tets, distort_interior
    from gripcomfort.solver.model import ModelBuilder
    X, T = box_tets((4, 3, 3))
    X, _ = distort_interior(X, 0.05)
    b = ModelBuilder()
    b.add_nodes(X)
    mats_ = [mats.ogden(1e-6, [15.7e-6, 9.32e-6], [-1.21, 9.34], nu=0.48),
             mats.elastic(1e-6, 1e-4, 0.3),
             mats.ogden(1e-6, [2e-5], [2.0], nu=0.45, iform=2)]
    which = np.random.default_rng(1).integers(0, 3, len(T))
    for k, m in enumerate(mats_):
        b.add_tets(T[which == k], b.add_material(m))
    return X, b


@pytest.mark.parametrize("pressure_average", [False, True])
def test_batched_tet_kernel_equals_material_point(pressure_average):
    """The batched kernel gives, tet by tet, the P of solid_point (the scalar material point)
    and a tet's P does not depend on the batch it falls in (the kernel run on the tets shifted
    by three gives the same P bit for bit). Lanes the batch cannot take (undeformed tets with
    a zero strain, an inverted tet, large stretches) are part of the mix."""
    from gripcomfort.solver import elements
    from gripcomfort.solver.model import State
    X, b = _mixed_model()
    model = b.finalize(pressure_average=pressure_average)
    state = State(model)
    rng = np.random.default_rng(2)
    state.node_x[:] = X + 0.04 * rng.normal(size=X.shape)
    state.node_x[X[:, 0] <= 1.0] = X[X[:, 0] <= 1.0]           # a strain-free end
    state.node_x[-1] += [0.0, 0.0, -1.6]                         # a large / inverting stretch
    if pressure_average:
        elements.tet_nodal_pressure_kernel(model.tet_nodes, model.tet_volume, model.tet_mat,
                                           model.mat_params, model.node_vol0, state.node_x,
                                           state.node_vol, state.node_p)
    m = model

    def run(sl):
        P = np.zeros((len(m.tet_nodes[sl]), 3, 3))
        f = np.zeros_like(X)
        res = elements.tet_forces_kernel(
            m.tet_nodes[sl], m.tet_inv_dm[sl], m.tet_volume[sl], m.tet_h0[sl], m.tet_mscale[sl],
            m.tet_mat[sl], m.mat_params, m.node_x, state.node_x, f, pressure_average,
            state.node_p, True, P, *[a[0] for a in elements.batch_scratch()])
        return P, f, res

    P, f, (energy, rate, inverted) = run(slice(None))
    assert inverted >= 1
    P3, _, _ = run(slice(3, None))
    assert np.array_equal(P3, P[3:])
    x, X0 = state.node_x[m.tet_nodes], m.node_x[m.tet_nodes]
    Ds = np.stack([x[:, k] - x[:, 0] - (X0[:, k] - X0[:, 0]) for k in (1, 2, 3)], axis=2)
    H = Ds @ m.tet_inv_dm
    w_sum = 0.0
    for e in range(m.tet_count):
        mp = m.mat_params[m.tet_mat[e]]
        ogden = mp[0] == mats.KIND_OGDEN
        pbar = 0.25 * state.node_p[m.tet_nodes[e]].sum() if pressure_average else 0.0
        r = elements.solid_point(mp, *H[e].ravel(), pbar, pressure_average and ogden)
        ref = np.array(r[:9]).reshape(3, 3)
        assert np.abs(P[e] - ref).max() <= 1e-13 * max(np.abs(ref).max(), 1e-300)
        w_sum += m.tet_volume[e] * r[9]
    assert energy == pytest.approx(w_sum, rel=1e-12)
    assert np.allclose(f.sum(axis=0), 0.0, atol=1e-12 * np.abs(f).max())


@pytest.mark.parametrize("iform", [1, 2])
def test_batched_ogden_tets_match_svd(iform):
    """300 separate tets, each under its own homogeneous F (principal stretches 0.3..2.5, random
    rotations): the P of every tet from tet_first_pk (batched fast path, or solid_point for the
    lanes it refuses) equals U diag(dW/ds) V^T of an independent SVD to 1e-9 relative. One tet
    in ten has two equal stretches (the eigenvector path: before its Rayleigh-quotient
    eigenvalues it was off by up to 2e-7 there)."""
    from gripcomfort.solver import elements
    from gripcomfort.solver.model import ModelBuilder, State
    material = mats.ogden(1e-6, [15.7e-6, 9.32e-6], [-1.21, 9.34], nu=0.48, iform=iform)
    rng = np.random.default_rng(11)
    tet = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0], [0.2, 0.3, 1.0]])
    n = 300
    X = np.concatenate([tet + 2.0 * k for k in range(n)])
    Fs = []
    for k in range(n):
        s = np.exp(rng.uniform(np.log(0.3), np.log(2.5), 3))
        if k % 10 == 0:
            s[2] = s[1]
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        R, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        Q *= np.sign(np.linalg.det(Q))
        R *= np.sign(np.linalg.det(R))
        Fs.append(R @ np.diag(s) @ Q.T)
    b = ModelBuilder()
    b.add_nodes(X)
    b.add_tets(np.arange(4 * n).reshape(n, 4), b.add_material(material))
    model = b.finalize()
    state = State(model)
    for k, F in enumerate(Fs):
        state.node_x[4 * k:4 * k + 4] = X[4 * k:4 * k + 4] @ F.T
    P = elements.tet_first_pk(model, state)
    K = material.bulk_modulus
    for k, F in enumerate(Fs):
        ref = expected_pk1(material, F)            # volumetric part U'(J) = K (J - 1)
        if iform == 2:
            # U'(J) = K (1 - 1/J), continued linearly below J_CLAMP; P_vol = U'(J) J F^-T
            J, jc = np.linalg.det(F), elements.J_CLAMP
            du = K * (1 - 1 / J) if J >= jc else K * (1 - 1 / jc) + K / jc ** 2 * (J - jc)
            ref = ref + (du - K * (J - 1)) * J * np.linalg.inv(F).T
        assert np.abs(P[k] - ref).max() <= 1e-9 * np.abs(ref).max(), k
