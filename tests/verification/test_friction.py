"""Coulomb friction: stick and slip of an elastic block on a rigid plane (issue 4,
verification 6).

Problem: an elastic block 4 x 4 x 2 mm (E = 1 MPa, nu = 0.3, 4 x 4 x 2 cells of 6 tets) rests
on a rigid plane (two triangles of a fixed rigid body) with Coulomb friction mu = 0.6 and a
pressure penalty kappa = 50 E per mm. A uniform pressure q pushes it down (total N = q A),
then a uniform tangential traction on its top face pulls it along x with total T.

Exact answers (Coulomb):
- T = 0.8 mu N < mu N: the block sticks. Its bottom nodes move only by the elastic tangential
  penalty stretch (T / (kappa A) ~ 1e-4 mm here) and the Poisson sliver at the edges: every
  bottom node slips less than 0.01 mm, both in the quasi-static driver and in a dynamic run.
- T = 1.2 mu N > mu N: the block slides. With T(t) ramped from 0 to 1.2 mu N over [1, 2] ms and
  held, the friction force while sliding is the kinetic mu N, so after the ramp the centre of
  mass accelerates at (T - mu N) / M = 0.2 mu N / M (M the block mass). A dynamic run (physical
  masses) matches it within 3 % and the bottom nodes slide more than 0.5 mm.
"""

import numpy as np
import pytest

from gripcomfort.solver import integrate
from gripcomfort.solver import materials as mats
from gripcomfort.solver.contact import commit_friction, contact_forces, tributary_area
from gripcomfort.solver.model import ModelBuilder, State

from test_hertz import grid_tets, top_tris

E, MU, RHO = 1e-3, 0.6, 1e-6
Q = 5e-6          # GPa: 0.5 % strain
KAPPA = 50.0 * E  # kN/mm^3
AREA = 16.0


def _block(ratio, t_normal, t_tangent):
    """The block on the plane; normal load ramped over [0, t_normal], tangential over
    t_tangent = (t0, t1). Returns builder pieces and node sets."""
    P, tets, idx = grid_tets(np.linspace(0, 4, 5), np.linspace(0, 4, 5), np.linspace(0, 2, 3))
    b = ModelBuilder()
    b.add_nodes(P)
    plane = b.add_nodes(np.array([[-20.0, -20, 0], [40, -20, 0], [40, 40, 0], [-20, 40, 0]]))
    b.add_tets(tets, b.add_material(mats.elastic(RHO, E, 0.3)))
    b.skeleton.add_body("ground", plane, fixed=True)
    bottom = idx[:, :, 0].ravel()
    bot_tris = top_tris(idx[:, :, ::-1])
    b.contact.add_surface(bottom, [[plane[0], plane[1], plane[2]], [plane[0], plane[2], plane[3]]],
                          stiffness=KAPPA * tributary_area(P, bot_tris), friction=MU)
    top = idx[:, :, -1].ravel()
    top_area = tributary_area(P, top_tris(idx))
    fn = b.add_function([0.0, t_normal], [0.0, 1.0])
    ft = b.add_function(list(t_tangent), [0.0, 1.0])
    for i in top:
        b.add_force([i], "z", fn, -Q * top_area[i])
        b.add_force([i], "x", ft, ratio * MU * Q * top_area[i])
    return b, P, bottom, np.arange(len(P))


def test_sticks_below_the_coulomb_limit_quasi_static():
    b, P, bottom, block = _block(0.8, 0.5, (0.5, 1.0))
    b.end_time = 1.0
    model = b.finalize(mass_scaling="uniform")
    run = integrate.solve_static(model, increments=10, tol=1e-5, ke_tol=1e-4)
    assert run.converged, run.failure
    slip = run.state.node_x[bottom, :2] - P[bottom, :2]
    assert np.abs(slip).max() < 0.01
    # the plane carries the whole tangential load through friction
    reaction = run.state.contact.interfaces[0].reaction
    assert reaction[0] == pytest.approx(0.8 * MU * Q * AREA, rel=1e-3)
    assert reaction[2] == pytest.approx(-Q * AREA, rel=1e-3)


def _dynamic(ratio, t_end=4.0):
    """Dynamic run (physical masses); returns the final state and the history of the
    centre-of-mass x displacement."""
    b, P, bottom, block = _block(ratio, 1.0, (1.0, 2.0))
    b.end_time = t_end
    model = b.finalize()
    state = State(model)
    integrate.initialize(model, state, 0.0)
    m = model.node_mass[block]
    hist, t = [], 0.0
    while t < t_end:
        integrate.step(model, state, 0.9 * state.dt_stable, t)
        t = state.t
        hist.append((t, (m * (state.node_x[block, 0] - P[block, 0])).sum() / m.sum()))
    return state, P, bottom, m.sum(), np.array(hist)


def test_sticks_below_the_coulomb_limit_dynamic():
    state, P, bottom, M, hist = _dynamic(0.8)
    assert np.abs(state.node_x[bottom, :2] - P[bottom, :2]).max() < 0.01


def test_slides_above_the_coulomb_limit_with_the_kinetic_force():
    """Sliding under the held load T = 1.2 mu N: the centre of mass accelerates at exactly
    (T - mu N) / M = 0.2 mu N / M (fitted over t in [2.2, 4] ms, after the ramp) and the block
    has slid far beyond the stick bound. (Its position also depends on when slip starts, which
    the vertical vibrations of an undamped run move a little ahead of t_s; not compared.)"""
    state, P, bottom, M, hist = _dynamic(1.2)
    N = Q * AREA
    late = hist[:, 0] > 2.2
    accel = 2.0 * np.polyfit(hist[late, 0], hist[late, 1], 2)[0]
    assert accel == pytest.approx(0.2 * MU * N / M, rel=0.03)
    assert (state.node_x[bottom, 0] - P[bottom, 0]).min() > 0.5


def _pulled_at_the_bottom(main):
    """A taller block (4 x 4 x 8 mm, 8 layers): the pressure q on its top, the tangential load
    0.8 mu q per area on its bottom nodes, both ramped together over [0, 1] ms. ``main``: the
    rigid plane (triangles) or an exact cylinder of radius 1e4 mm under it (axis along y, the
    bottom nodes moved down onto its surface, so that every one starts in touch)."""
    P, tets, idx = grid_tets(np.linspace(0, 4, 5), np.linspace(0, 4, 5), np.linspace(0, 8, 9))
    bottom = idx[:, :, 0].ravel()
    R = 1e4
    if main == "cylinder":
        P[bottom, 2] = np.sqrt(R * R - (P[bottom, 0] - 2.0) ** 2) - R
    b = ModelBuilder()
    b.add_nodes(P)
    b.add_tets(tets, b.add_material(mats.elastic(RHO, E, 0.3)))
    area = tributary_area(P, top_tris(idx[:, :, ::-1]))
    if main == "plane":
        plane = b.add_nodes(np.array([[-20.0, -20, 0], [40, -20, 0], [40, 40, 0], [-20, 40, 0]]))
        b.skeleton.add_body("ground", plane, fixed=True)
        b.contact.add_surface(bottom, [[plane[0], plane[1], plane[2]],
                                       [plane[0], plane[2], plane[3]]],
                              stiffness=KAPPA * area, friction=MU)
    else:
        b.contact.add_cylinder(bottom, point=[2.0, 0.0, -R], direction=[0, 1, 0], radius=R,
                               stiffness=KAPPA * area, friction=MU)
    top = idx[:, :, -1].ravel()
    top_area = tributary_area(P, top_tris(idx))
    f = b.add_function([0.0, 1.0], [0.0, 1.0])
    for i in top:
        b.add_force([i], "z", f, -Q * top_area[i])
    for i in bottom:
        b.add_force([i], "x", f, 0.8 * MU * Q * area[i])
    b.end_time = 1.0
    return b.finalize(mass_scaling="uniform"), P, bottom


@pytest.mark.parametrize("main", ["plane", "cylinder"])
def test_proportional_load_gives_the_same_answer_in_any_number_of_increments(main):
    """Linear elasticity, a linear penalty and Coulomb friction are positively homogeneous, and
    the block starts in touch without load: under a load that grows in proportion from zero
    the quasi-static solution grows in proportion too (u(t) = t u(1)), with no history
    inside the ramp. So the answer may not depend on the number of load increments: with 1, 3
    and 10 increments every bottom node ends at the same place within 1 % of the largest
    bottom displacement (the 0.8 mu N pull on the bottom, against its Poisson spread, slips
    some edge nodes: a partial-slip field, which friction measured along the relaxation's
    fictitious path instead of from each equilibrium made 6 % different between 1 and 10
    increments, the mean pull 6.5 times larger). The plane carries T through friction."""
    ends = []
    for inc in (1, 3, 10):
        model, P, bottom = _pulled_at_the_bottom(main)
        run = integrate.solve_static(model, increments=inc, tol=1e-5, ke_tol=1e-4)
        assert run.converged, run.failure
        ends.append(run.state.node_x[bottom] - P[bottom])
        reaction = run.state.contact.interfaces[0].reaction
        assert reaction[0] == pytest.approx(0.8 * MU * Q * AREA, rel=1e-3)
    scale = np.abs(ends[-1][:, :2]).max()
    for u in ends[:-1]:
        assert np.abs(u - ends[-1]).max() < 0.01 * scale


def _one_node(main, k, mu, R=1e4):
    """One node at (0, 0, 1) above the plane z = 0 (``main`` "plane": two triangles of a fixed
    body) or an exact cylinder of radius R touching z = 0 along x = 1 (axis along y), with
    penalty stiffness k and friction mu; its model and state."""
    b = ModelBuilder()
    node = b.add_nodes(np.array([[0.0, 0.0, 1.0]]))
    b.add_node_mass(node, 1e-6)
    if main == "plane":
        plane = b.add_nodes(np.array([[-20.0, -20, 0], [40, -20, 0], [40, 40, 0], [-20, 40, 0]]))
        b.skeleton.add_body("ground", plane, fixed=True)
        b.contact.add_surface(node, [[plane[0], plane[1], plane[2]],
                                     [plane[0], plane[2], plane[3]]], stiffness=k, friction=mu)
    else:
        b.contact.add_cylinder(node, point=[1.0, -5.0, -R], direction=[0, 1, 0], radius=R,
                               stiffness=k, friction=mu)
    model = b.finalize()
    return model, State(model)


@pytest.mark.parametrize("main", ["plane", "cylinder"])
def test_a_contact_that_starts_sticks_where_its_path_met_the_surface(main):
    """Committed friction (`commit_friction`): a node that was 1 mm outside the surface at the
    last equilibrium, x_ref = (0, 0, 1), and is now at x = (1, 0, -0.01), 0.01 mm in, started
    its contact where the straight path between them crossed the surface, at x = 1 / 1.01 (the
    plane z = 0; for the cylinder of radius 1e4 below it the same to 1e-4). With stiffness k
    and mu = 1.5 the stick spring is stretched 1 - 1 / 1.01 = 0.0099 mm, below the slip bound
    mu pen = 0.015 mm: the friction force is exactly -k 0.0099 along x and the normal force
    k 0.01 (a stick point at x_ref's own projection would be 1 mm off and slip at mu k pen)."""
    k, mu = 2e-3, 1.5
    model, state = _one_node(main, k, mu)
    commit_friction(state.contact, state.node_x.copy())
    state.node_x[0] = [1.0, 0.0, -0.01]
    state.node_f[:] = 0.0
    contact_forces(model, state)
    f = state.node_f[0]
    assert f[2] == pytest.approx(k * 0.01, rel=1e-3)
    assert f[0] == pytest.approx(-k * (1.0 - 1.0 / 1.01), rel=2e-3)
    assert abs(f[1]) < 1e-12


@pytest.mark.parametrize("main", ["plane", "cylinder"])
def test_a_started_contact_keeps_its_first_stick_point_until_the_next_commit(main):
    """Committed friction: the stick point a contact found when it started holds for every
    evaluation until the next commit, wherever the relaxation moves the node meanwhile. The
    node of the test above (x_ref = (0, 0, 1)) first touches at x = (1, 0, -0.01): stick point
    x = 1 / 1.01. Then it is at x = (1.5, 0, -0.01): with mu = 100 (slip bound mu pen = 1 mm)
    the spring is stretched 1.5 - 1 / 1.01 = 0.50990 mm, the friction force exactly
    -k 0.50990 along x. (Found anew from x_ref, the stick point would be at 1.5 / 1.01 and the
    force -k 0.01485, 34 times smaller.) After a commit at x = (1.5, 0, -0.01) that force is
    unchanged (the spring sticks). A node that leaves and touches again after a commit starts
    afresh: from x_ref = (1.5, 0, 0.5) to (1, 0, -0.01) its path crosses at x = 1.5 - 0.5 x
    0.5 / 0.51, so the force is +k 0.5 (1 - 0.5 / 0.51) = k 0.0098."""
    k, mu = 2e-3, 100.0
    model, state = _one_node(main, k, mu)

    def force_at(x):
        state.node_x[0] = x
        state.node_f[:] = 0.0
        contact_forces(model, state)
        return state.node_f[0].copy()

    commit_friction(state.contact, state.node_x.copy())
    assert force_at([1.0, 0.0, -0.01])[0] == pytest.approx(-k * (1.0 - 1.0 / 1.01), rel=2e-3)
    held = -k * (1.5 - 1.0 / 1.01)
    assert force_at([1.5, 0.0, -0.01])[0] == pytest.approx(held, rel=1e-3)
    commit_friction(state.contact, state.node_x.copy())
    assert force_at([1.5, 0.0, -0.01])[0] == pytest.approx(held, rel=1e-3)
    assert force_at([1.5, 0.0, 0.5])[0] == 0.0                 # out of contact
    commit_friction(state.contact, state.node_x.copy())       # an equilibrium away from it
    f = force_at([1.0, 0.0, -0.01])                            # touches again, from (1.5, 0.5)
    assert f[0] == pytest.approx(k * 0.5 * (1.0 - 0.5 / 0.51), rel=2e-3)
