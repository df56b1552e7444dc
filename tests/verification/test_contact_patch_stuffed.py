"""Contact patch test on the hand's mesh: a uniformly pressed block reports a uniform pressure
at every skin node, whatever the node's share of the surface.

The boundary of an isosurface-stuffed mesh (gripcomfort.hand.mesh.stuff, the hand's mesher)
is irregular: on the hand at 5 mm a third of the skin's nodes have four triangles and half the
nodal area of the rest. The recovered pressure (nodal contact force / tributary area) must not
depend on that.

Problem: an elastic block 32 x 32 x 6 mm (lattice h = 2 mm, tilted to the block's faces, so
its bottom is cut as irregularly as the skin) has its top face held in z (one node in x, y
too) and is pressed d = 0.15 mm by a rigid flat (an analytic cylinder of radius 10^5 mm) in
frictionless penalty contact, 50 E per mm times each node's tributary area.

Exact answer: frictionless and free at the sides, the block is in uniaxial stress,
p = E d / H = 1e-3 GPa x 0.15 / 6 = 25 kPa at every node of the bottom face (small strain,
ε = 2.5 %; the penalty's own penetration, p / (50 E) = 5e-4 mm, is 0.3 % of d).
Ours: every bottom node at least 3 h from the block's edges (nearer, the stuffed block's
rounded edges lower it by up to 4 %) is within 3 % of 25 kPa, for the
nodes of every valence alike (measured: at most 2.0 % off). Dividing by the mean nodal area
instead of each node's own would put the pressures between 0.4 and 1.6 of it, and the
four-triangle nodes (37 % of these) at 0.63 on average.
"""

import numpy as np

from gripcomfort.hand.mesh import boundary_faces, stuff
from gripcomfort.solver import integrate
from gripcomfort.solver import materials as mats
from gripcomfort.solver.contact import contact_pressure, tributary_area
from gripcomfort.solver.model import ModelBuilder
from gripcomfort.units import gpa_to_kpa

HALF, H, D, E, NU, LATTICE = 16.0, 6.0, 0.15, 1e-3, 0.3, 2.0


def _rotation():
    a, b = np.radians(17.0), 0.3
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    rx = np.array([[1, 0, 0], [0, np.cos(b), -np.sin(b)], [0, np.sin(b), np.cos(b)]])
    return rz @ rx


def _block_sdf(x):
    q = np.abs(x - [0.0, 0.0, H / 2]) - [HALF, HALF, H / 2]
    return np.linalg.norm(np.maximum(q, 0.0), axis=1) + np.minimum(q.max(axis=1), 0.0)


def test_pressed_block_reports_the_uniform_pressure_at_every_node():
    rot = _rotation()
    X, T = stuff(_block_sdf, [-2 * HALF] * 3, [2 * HALF] * 3, LATTICE,
                 phys_map=lambda U: U @ rot.T, origin=[0.3, 0.17, 0.41])
    F = boundary_faces(T)
    surf = np.unique(F)
    b = ModelBuilder()
    b.add_nodes(X)
    b.add_tets(T, b.add_material(mats.elastic(1e-6, E, NU)))
    top = surf[X[surf, 2] > H - 1e-6]
    b.fix(top, "z")
    b.fix(top[np.argmin(np.linalg.norm(X[top, :2], axis=1))], "xyz")
    bottom = surf[X[surf, 2] < 1e-6]
    area = tributary_area(X, F)
    b.contact.add_pressure_surface(F)
    r_flat = 1e5
    b.contact.add_cylinder(bottom, [0, 0, -r_flat], [0, 1, 0], r_flat,
                           stiffness=50.0 * E * area,
                           motion=([0, 0, 1], [[0, 0], [1, D]]))
    b.end_time = 1.0
    model = b.finalize(mass_scaling="uniform")
    run = integrate.solve_static(model, increments=4, tol=1e-5, ke_tol=1e-5)
    assert run.converged, run.failure

    p_kpa = gpa_to_kpa(contact_pressure(model.contact, run.state.contact))
    inner = bottom[(np.abs(X[bottom, :2]) < HALF - 3 * LATTICE).all(axis=1)]
    valence = np.bincount(F.ravel(), minlength=len(X))[inner]
    assert (valence == 4).sum() > 0.2 * len(inner)      # the irregular boundary is there
    exact = gpa_to_kpa(E * D / H)
    np.testing.assert_allclose(p_kpa[inner], exact, rtol=0.03)
    assert area[inner].max() > 2 * area[inner].min()                 # the nodes' areas do differ
