"""Self contact weighs a face by how squarely it faces the node: no jump as the normals turn.

Problem: one self-contact surface holds a face F (z = 0, outward normal n_F = +z) and, apart
from it, a small flat fan round a node s at p = (0, 0, -0.3), 0.3 mm behind F. The fan's
outward normal is n_s = (sin phi, 0, -cos phi): phi = 0 faces F squarely, phi = 90 deg is
perpendicular to it. Penalty k = 2 kN/mm per node, no friction. Exact answer of the contract
(solver/contact.py): with c = -n_s . n_F = cos phi the force on s is
    F_s = k w(c) pen n_F,   pen = 0.3 mm,
    w = 0 for c <= 0, 1 for c >= 0.5, and 3 r^2 - 2 r^3 with r = c / 0.5 between.
A bare sign test (w = 1 for c > 0) gives the full k pen = 0.6 kN up to phi = 90 deg and none
past it: a jump that, in a tight skin fold, froze the relaxation of five 5 mm grasps.
"""

import math

import numpy as np
import pytest

from gripcomfort.solver.contact import ContactBuilder, contact_forces_arrays

K = 2.0
PEN = 0.3
R = 0.2                                      # fan radius (mm)


def _weight(c):
    if c <= 0.0:
        return 0.0
    if c >= 0.5:
        return 1.0
    r = c / 0.5
    return r * r * (3.0 - 2.0 * r)


def _model(phi):
    """Points and triangles: face F (0-2), the fan's centre s (3) and its ring (4-9)."""
    face = np.array([[-3.0, -3.0, 0.0], [3.0, -3.0, 0.0], [0.0, 3.0, 0.0]])
    n_s = np.array([math.sin(phi), 0.0, -math.cos(phi)])
    u = np.array([math.cos(phi), 0.0, math.sin(phi)])        # in the fan's plane, with v = y
    v = np.cross(n_s, u)
    s = np.array([0.0, 0.0, -PEN])
    ring = [s + R * (math.cos(a) * u + math.sin(a) * v)
            for a in np.linspace(0.0, 2.0 * math.pi, 6, endpoint=False)]
    P = np.vstack([face, s, ring])
    fan = [[3, 4 + i, 4 + (i + 1) % 6] for i in range(6)]  # right-hand normal along u x v = n_s
    return P, np.array([[0, 1, 2]] + fan)


def _force_on_s(phi):
    P, tris = _model(phi)
    cb = ContactBuilder()
    cb.add_self(tris, stiffness=K, depth=1.0)
    c = cb.finalize(P)
    f = np.zeros_like(P)
    contact_forces_arrays(c, c.make_state(), P, f)
    return f[3]


PHI = np.radians(np.linspace(0.0, 120.0, 241))              # step 0.5 deg


@pytest.fixture(scope="module")
def F():
    """Force on s at every angle of PHI."""
    return np.array([_force_on_s(phi) for phi in PHI])


def test_the_fan_normal_is_what_the_problem_says():
    P, tris = _model(0.7)
    a, b, c = P[tris[1]]
    n = np.cross(b - a, c - a)
    assert n / np.linalg.norm(n) == pytest.approx([math.sin(0.7), 0.0, -math.cos(0.7)])


def test_force_follows_the_facing_weight(F):
    exact = np.array([[0.0, 0.0, K * PEN * _weight(math.cos(phi))] for phi in PHI])
    assert np.abs(F - exact).max() < 1e-9
    # squarely facing: the full penalty; perpendicular and beyond: none
    assert F[0, 2] == pytest.approx(K * PEN)
    assert np.abs(F[PHI >= math.pi / 2]).max() < 1e-12       # (cos 90 deg = 6e-17)


def test_force_is_continuous_as_the_normals_turn(F):
    # |dw/dphi| <= 1.5 / 0.5 (max slope of the smoothstep in r, times dr/dc) per rad; the sign
    # test jumps by k pen = 0.6 kN at 90 deg, 76 times this bound
    bound = 1.05 * K * PEN * 3.0 * (PHI[1] - PHI[0])
    assert np.abs(np.diff(F[:, 2])).max() <= bound
