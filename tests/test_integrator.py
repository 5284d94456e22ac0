"""The fused explicit updates (sphfoam/integrator.py) give the numpy
expressions they replace to the last bit, so the trajectory did not change."""
import numpy as np

from sphfoam.integrator import correct, move, predict, predictor_acceleration


def test_fused_updates_equal_the_numpy_expressions_bit_for_bit():
    rng = np.random.default_rng(7)
    n = 1000
    u, x, a, a_p = (rng.normal(size=(n, 2)) for _ in range(4))
    a_p[::5] = -1.0    # u* + dt a_p < 0 on rows that are not fluid: they must read +0.0, as numpy's
    x[::7] = -0.0                              # signed zeros stay as numpy leaves them
    fluid = rng.random(n) < 0.8
    g = np.array([0.0, -9.81])
    dt = 1.234e-4
    assert np.array_equal(predictor_acceleration(a, g, fluid), a + g * fluid[:, None])
    u_star, x_star = predict(u, x, a, dt, fluid)
    assert np.array_equal(u_star, u + dt * a)
    want = x + dt * (u + dt * a) * fluid[:, None]
    assert np.array_equal(x_star, want) and np.array_equal(np.signbit(x_star), np.signbit(want))
    u_new = u_star + dt * a_p
    u_new[~fluid] = 0.0
    got = correct(u_star, a_p, dt, fluid)
    assert np.array_equal(got, u_new) and np.array_equal(np.signbit(got), np.signbit(u_new))
    want = x + dt * 0.5 * (u + u_new) * fluid[:, None]
    got = move(x, u, u_new, dt, fluid)
    assert np.array_equal(got, want) and np.array_equal(np.signbit(got), np.signbit(want))
