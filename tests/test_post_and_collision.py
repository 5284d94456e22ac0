"""Post-processing measures and the optional collision model."""
import numpy as np

from sphfoam.operators.collision import collision_velocity
from sphfoam.post.signals import false_zeros, noise, peak


def test_peak_and_false_zeros():
    t = np.linspace(0, 1, 1001)
    p = np.where(np.abs(t - 0.35) < 0.01, 1500.0, 100.0)
    p[700] = 0.0   # submerged: a false zero
    p[10] = 0.0    # dry: a true zero
    wet = np.where(t > 0.3, 8.0, 0.0)
    tp, pp = peak(t, p, 0.25, 0.5)
    assert abs(tp - 0.341) < 1.5e-3 and pp == 1500.0  # the first sample of the plateau
    assert false_zeros(p, wet) == 1
    assert noise(t, np.full_like(t, 3.0), 0.01) < 1e-12
    assert noise(t, np.sin(2 * np.pi * 200 * t), 0.01) > 0.5


def test_collision_removes_approach_and_conserves_momentum():
    x = np.array([[0.0, 0.0], [0.001, 0.0], [0.5, 0.5]])
    u = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 0.0]])
    indptr = np.array([0, 1, 2, 2])
    j = np.array([1, 0])
    fluid = np.array([True, True, True])
    du = collision_velocity(indptr, j, x, u, fluid, 0.002, 0.002, 0.0)
    new = u + du
    assert np.allclose(new[0], new[1])                 # fully inelastic: no approach left
    assert np.allclose(new.sum(axis=0), u.sum(axis=0))  # momentum conserved
    # separating pairs are left alone
    assert np.all(collision_velocity(indptr, j, x, -u, fluid, 0.002, 0.002, 0.0) == 0)
    # against a wall particle the fluid particle takes the whole impulse
    du = collision_velocity(indptr, j, x, np.array([[1.0, 0], [0, 0], [0, 0]]),
                            np.array([True, False, True]), 0.0005, 0.002, 1.0)
    assert np.allclose(du[0], [-2.0, 0.0]) and np.all(du[1] == 0)
