"""Shell membrane (3-node corotational CST, plane stress) against plane-stress elasticity.

Problem: a skin sheet 10 x 4 mm, thickness 1.2 mm, E = 80 kPa, nu = 0.48 (Table 3), meshed
with 10 x 4 cells of two triangles.
1. Uniaxial: the edge x = 0 held in x (one node also in y), the edge x = 10 pulled to
   strain eps = 0.01, relaxed by the quasi-static driver. Exact (plane stress): edge force
   E eps t W = 3.84e-6 kN (W = 4 mm), lateral strain -nu eps.
2. Equibiaxial strain eps on all edges: sigma = E eps / (1 - nu), edge force sigma t L.
3. The same uniaxial state on the sheet turned out of its plane by a rigid rotation gives the
   same edge force (the membrane is corotational).
Within 1% of the linear answers (the corotational Biot-strain law is exactly linear in the
stretch for uniaxial stress, so the real error is much smaller).
4. One triangle under a large general deformation (principal axes oblique to its edges, out of
   its plane, 5-30 % strains): the nodal forces are f_a = -A t R sigma grad N_a with
   U = sqrt(F^T F) from numpy's eigh, R = F U^-1, sigma = 2G (U - I) + lam_ps tr(U - I) I,
   lam_ps = 2G nu / (1 - nu) (the definition of the law, computed independently of the
   kernel's closed form), to 1e-10; and they are minus the gradient of the kernel's energy
   (central differences, to 1e-6).
"""

import numpy as np
import pytest

from gripcomfort.solver import elements, integrate
from gripcomfort.solver import materials as mats
from gripcomfort.solver.blocks import sheet_tris
from gripcomfort.solver.model import ModelBuilder, State

E, NU, T, LX, LY, EPS = 8.0e-5, 0.48, 1.2, 10.0, 4.0, 0.01


def _sheet():
    X, tris = sheet_tris((10, 4), (LX, LY))
    b = ModelBuilder()
    b.add_nodes(X)
    b.add_shells(tris, b.add_material(mats.elastic(0.9e-6, E, NU, name="skin")), T)
    return b, X


def test_uniaxial_quasi_static():
    b, X = _sheet()
    left, right = np.flatnonzero(X[:, 0] == 0.0), np.flatnonzero(X[:, 0] == LX)
    ramp = b.add_function([0.0, 1.0], [0.0, 1.0])
    b.fix(np.arange(len(X)), "z")
    b.fix(left, "x")
    b.fix(left[:1], "y")
    b.prescribe(right, "x", "displacement", ramp, EPS * LX)
    model = b.finalize(mass_scaling="uniform")
    run = integrate.solve_static(model, increments=2, tol=1e-7, ke_tol=1e-10)
    assert run.converged, run.failure
    force = -run.state.node_fel[right, 0].sum()
    assert force == pytest.approx(E * EPS * T * LY, rel=0.01)
    width = np.ptp(run.state.node_x[:, 1])
    assert (width / LY - 1.0) == pytest.approx(-NU * EPS, rel=0.01)


def test_equibiaxial_and_rotated():
    b, X = _sheet()
    model = b.finalize()
    state = State(model)
    f = np.zeros_like(state.node_x)
    right = X[:, 0] == LX
    # equibiaxial
    state.node_x[:] = X * np.array([1 + EPS, 1 + EPS, 1.0])
    elements.shell_forces(model, state, f)
    assert -f[right, 0].sum() == pytest.approx(E * EPS / (1 - NU) * T * LY, rel=0.01)
    # uniaxial stress state (lateral stretch from plane stress with the Biot law), rotated
    lat = 1.0 - NU * EPS
    th = 0.6
    R = np.array([[np.cos(th), 0.0, np.sin(th)], [0.0, 1.0, 0.0], [-np.sin(th), 0.0, np.cos(th)]])
    state.node_x[:] = (X * np.array([1 + EPS, lat, 1.0])) @ R.T
    f.fill(0.0)
    elements.shell_forces(model, state, f)
    total = -(f[right] @ R)          # back in the sheet frame
    assert total.sum(axis=0)[0] == pytest.approx(E * EPS * T * LY, rel=1e-10)
    assert abs(total.sum(axis=0)[1]) < 1e-12 * E * EPS * T * LY
    top = X[:, 1] == LY
    assert abs((f[top] @ R).sum(axis=0)[1]) < 1e-10 * E * EPS * T * LX   # free lateral edge


def _triangle_reference(X, x, t):
    """Nodal forces of the corotational plane-stress Biot law from its definition (numpy)."""
    e1 = (X[1] - X[0]) / np.linalg.norm(X[1] - X[0])
    n = np.cross(X[1] - X[0], X[2] - X[0])
    e2 = np.cross(n / np.linalg.norm(n), e1)
    Ebasis = np.column_stack([e1, e2])                       # 3 x 2, in-plane rest basis
    Dm = Ebasis.T @ np.column_stack([X[1] - X[0], X[2] - X[0]])
    grad = np.linalg.inv(Dm)                                 # rows: grad N_1, grad N_2
    F = np.column_stack([x[1] - x[0], x[2] - x[0]]) @ grad   # 3 x 2
    w, V = np.linalg.eigh(F.T @ F)
    U = V @ np.diag(np.sqrt(w)) @ V.T
    R = F @ np.linalg.inv(U)
    G = E / (2 * (1 + NU))
    lam = 2 * G * NU / (1 - NU)
    sig = 2 * G * (U - np.eye(2)) + lam * np.trace(U - np.eye(2)) * np.eye(2)
    P = R @ sig
    area = 0.5 * np.linalg.norm(n)
    f12 = -area * t * P @ grad.T                             # columns: nodes 1, 2
    return np.column_stack([-f12.sum(axis=1), f12]).T


def test_general_deformation_matches_definition():
    X = np.array([[0.0, 0.0, 0.0], [3.0, 0.4, 0.2], [0.7, 2.5, -0.3]])
    b = ModelBuilder()
    b.add_nodes(X)
    b.add_shells(np.array([[0, 1, 2]]), b.add_material(mats.elastic(0.9e-6, E, NU, name="s")), T)
    model = b.finalize()
    state = State(model)
    rng = np.random.default_rng(7)
    th = 0.9
    Q = np.array([[np.cos(th), -np.sin(th), 0.0], [np.sin(th), np.cos(th), 0.0], [0, 0, 1.0]])
    for trial in range(20):
        A = np.eye(3) + rng.uniform(-0.3, 0.3, (3, 3))
        state.node_x[:] = X @ (Q @ A).T + rng.normal(size=3)
        f = np.zeros_like(X)
        energy, _ = elements.shell_forces(model, state, f)
        ref = _triangle_reference(X, state.node_x, T)
        assert np.abs(f - ref).max() < 1e-10 * np.abs(ref).max(), trial
        grad = np.zeros_like(X)
        h = 1e-6
        for a in range(3):
            for i in range(3):
                for sign in (1, -1):
                    state.node_x[a, i] += sign * h
                    grad[a, i] += sign * elements.shell_forces(model, state, np.zeros_like(X))[0]
                    state.node_x[a, i] -= sign * h
        assert np.abs(f + grad / (2 * h)).max() < 1e-6 * np.abs(ref).max(), trial
