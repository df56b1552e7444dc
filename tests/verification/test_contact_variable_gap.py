"""Variable contact gap (Radioss Inacti = 5): an initial penetration is stress-free.

Problem: one node against the plane z = 0 (normal +z), penalty k = 3 kN/mm, starting 0.2 mm
below it. With the variable gap the node's first penetration p0 = 0.2 becomes its gap offset,
which only ever shrinks: the normal force is k·max(0, p − p0) with p0 = min over the history
of the penetration (0 once the node has left the surface). Exact answers along the path
z = −0.2, −0.5, −0.1, −0.3, +0.1, −0.2: 0, 0.9, 0, 0.6, 0, 0.6 kN. The constant gap gives k·p:
0.6, 1.5, 0.3, 0.9, 0, 0.6.
"""

import numpy as np
import pytest

from gripcomfort.solver.contact import ContactBuilder, contact_forces_arrays

K = 3.0
PATH = [-0.2, -0.5, -0.1, -0.3, 0.1, -0.2]


def _forces(variable_gap):
    P = np.array([[-5.0, -5.0, 0.0], [5.0, -5.0, 0.0], [5.0, 5.0, 0.0], [-5.0, 5.0, 0.0]])
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    x = np.vstack([P, [[0.3, -0.4, PATH[0]]]])
    cb = ContactBuilder()
    cb.add_surface([4], tris, stiffness=K, variable_gap=variable_gap, depth=1.0)
    c = cb.finalize(x)
    cs = c.make_state()
    out = []
    for z in PATH:
        x[4, 2] = z
        f = np.zeros_like(x)
        contact_forces_arrays(c, cs, x, f)
        out.append(f[4, 2])
    return out


def test_variable_gap_follows_the_exact_history():
    assert _forces(True) == pytest.approx([0.0, 0.9, 0.0, 0.6, 0.0, 0.6], abs=1e-12)


def test_constant_gap_is_k_times_penetration():
    assert _forces(False) == pytest.approx([0.6, 1.5, 0.3, 0.9, 0.0, 0.6], abs=1e-12)
