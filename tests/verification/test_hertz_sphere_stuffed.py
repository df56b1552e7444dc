"""Hertz contact of a sphere on a flat, the sphere meshed as the hand is (isosurface stuffing,
gripcomfort.hand.mesh.stuff): does the hand's mesh give the right peak pressure?

Problem: an elastic sphere of radius R = 10 mm, every node above z = R/2 fixed, is pressed by
d = 1 mm onto a rigid flat (the exact analytic surface of a cylinder of radius 10^4 mm, whose
curvature changes the effective radius by 0.1 %). Frictionless penalty contact, pressure
penalty 50 E* per mm times each node's tributary area; lattice h = 2 mm (about 1.5 cells per
contact radius, as a hand's 5 mm mesh resolves a fingertip's contact). Quasi-static driver.

Exact answer (Hertz, rigid flat, E* = E / (1 - nu^2), effective radius R' = 1/(1/R + 1/R_flat),
P the measured load): contact radius a = (3 P R' / (4 E*))^(1/3), peak pressure
p0 = 3 P / (2 pi a^2). Ours: the largest nodal pressure.

- Linear elastic, nu = 0.3: within 10 % (the stuffed mesh and the nodal-pressure recovery are
  sound).
- The fat (Table 4 two-term Ogden, nu = 0.48; E* from the initial shear modulus): plain linear
  tets lock, and on this unstructured mesh far more than on the structured grid of
  test_hertz.py (12 %): the peak is 1.3-2x p0 at h = 3 / 2 / 1.5 / 1 mm (1.95 / 1.48 / 1.63 /
  1.27, measured 2026-12-25) and does not settle with refinement. The averaged nodal-pressure
  tet is within 12 % at every one of those sizes (1.12 / 0.99 / 1.09 / 0.97).
"""

import numpy as np

from gripcomfort.hand.mesh import boundary_faces, stuff
from gripcomfort.solver import integrate
from gripcomfort.solver import materials as mats
from gripcomfort.solver.contact import contact_pressure, tributary_area
from gripcomfort.solver.model import ModelBuilder

R, DEPTH, R_FLAT = 10.0, 1.0, 1e4


def sphere_on_flat(h, material, e_star, pressure_average=False):
    X, T = stuff(lambda x: np.linalg.norm(x, axis=1) - R, [-R - 1] * 3, [R + 1] * 3, h,
                 origin=[0.3 * h, 0.17 * h, 0.41 * h])   # off-centre: no symmetric lattice
    F = boundary_faces(T)
    surf = np.unique(F)
    b = ModelBuilder()
    b.add_nodes(X)
    b.add_tets(T, b.add_material(material))
    b.fix(np.flatnonzero(X[:, 2] > 0.5 * R), "xyz")
    bottom = surf[X[surf, 2] < -0.3 * R]
    b.contact.add_pressure_surface(F)
    b.contact.add_cylinder(bottom, [0, 0, -R - R_FLAT], [0, 1, 0], R_FLAT,
                           stiffness=50.0 * e_star * tributary_area(X, F),
                           motion=([0, 0, 1], [[0, 0], [1, DEPTH]]))
    b.end_time = 1.0
    model = b.finalize(mass_scaling="uniform", pressure_average=pressure_average)
    run = integrate.solve_static(model, increments=5, tol=1e-4, ke_tol=1e-4)
    assert run.converged, run.failure
    assert run.ke_ratio < 1e-4
    load = abs(run.state.contact.interfaces[0].reaction[2])
    p = contact_pressure(model.contact, run.state.contact)
    r_eff = 1.0 / (1.0 / R + 1.0 / R_FLAT)
    a = (3 * load * r_eff / (4 * e_star)) ** (1 / 3)
    assert 2.5 < a < 3.5   # the contact spans about three cells as designed
    return p.max() / (3 * load / (2 * np.pi * a**2))


def test_stuffed_sphere_peak_pressure_is_hertz_for_a_compressible_solid():
    E, nu = 1e-3, 0.3
    ratio = sphere_on_flat(2.0, mats.elastic(1e-6, E, nu), E / (1 - nu**2))
    assert abs(ratio - 1) < 0.10, ratio


def test_stuffed_sphere_of_fat_needs_the_averaged_pressure_tet():
    mu, alpha, _ = mats.table4("two_term_kpa")
    nu = 0.48
    fat = mats.ogden(0.9e-6, mu, alpha, nu=nu)
    e_star = 2 * fat.shear_modulus * (1 + nu) / (1 - nu**2)   # small-strain E = 2 mu0 (1 + nu)
    plain = sphere_on_flat(2.0, fat, e_star)
    averaged = sphere_on_flat(2.0, fat, e_star, pressure_average=True)
    print(f"stuffed sphere of fat, peak / Hertz p0: plain {plain:.2f}, averaged {averaged:.2f}")
    assert abs(averaged - 1) < 0.12, averaged
    assert plain > 1.3, plain   # locked: the peak a plain-tet hand reports is too high
