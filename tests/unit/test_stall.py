"""The quasi-static driver's stall detector (integrate.Stall) on residual histories."""

from gripcomfort.solver.integrate import Stall

TOL, KE_TOL = 1e-3, 1e-4


def _first_stall(history, steps=1000, every=10):
    """Step at which Stall fires on [(residual, ke ratio), ...] checked every `every` steps."""
    s = Stall(steps, TOL, KE_TOL)
    for k, (res, ratio) in enumerate(history):
        if s.stalled(k * every, res, ratio):
            return k * every
    return None


def test_frozen_cycle_fires_after_the_window():
    """The 5 mm grasp's stall: residual alternating 3.2e-3 / 3.2e-2 at ke/ie 1e-10."""
    cycle = [(3.2e-3 if k % 2 else 3.2e-2, 1e-10) for k in range(300)]
    assert _first_stall(cycle) == 1010     # first frozen check at step 0, best from step 10


def test_converging_or_moving_increments_do_not_fire():
    # frozen but the residual falls 5 % per 100 steps: still converging
    slow = [(3e-3 * 0.95 ** (k / 10), 1e-10) for k in range(600)]
    assert _first_stall(slow) is None
    # stuck residual but kinetic energy above 1e-3 ke_tol: moving, the step budget decides
    moving = [(3.2e-3, 1e-6)] * 600
    assert _first_stall(moving) is None
    # below tol with ke/ie tiny is convergence, not a stall
    done = [(5e-4, 1e-10)] * 600
    assert _first_stall(done) is None
    # off when steps = 0
    assert _first_stall([(3.2e-3, 1e-10)] * 600, steps=0) is None


def test_motion_restarts_the_window():
    """Frozen for 900 steps, moving once, frozen again: the window starts over."""
    hist = [(3.2e-3, 1e-10)] * 90 + [(3.2e-3, 1e-3)] + [(3.2e-3, 1e-10)] * 150
    assert _first_stall(hist) == 910 + 1000
