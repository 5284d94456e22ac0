"""Kernel consistency (the checks that would have caught DualSPHysics #369) and
the Bonet-Lok correction (Eqs. 10-11)."""
import numpy as np
import pytest

from sphfoam.interfaces import StepState
from sphfoam.neighbours import attach_kernel, find_neighbours
from sphfoam.operators.density import summation_density
from sphfoam_plugins.gradient_correction.bonet_lok import BonetLokCorrection, BonetLokSettings
from sphfoam_plugins.kernels.cubic_spline import CubicSpline
from sphfoam_plugins.kernels.wendland import WendlandC2

from conftest import lattice, setup_ctx

KERNELS = [CubicSpline, WendlandC2]


def make(cls, d0=0.01):
    return cls(cls.Settings(), setup_ctx(d0))


@pytest.mark.parametrize("cls", KERNELS)
def test_kernel_integrates_to_one(cls):
    k = make(cls)
    r = np.linspace(0, k.support, 200001)
    w, dw = k.evaluate(r)
    integral = np.trapezoid(2 * np.pi * r * w, r)
    assert abs(integral - 1.0) < 1e-6
    # dW/dr is the derivative of W
    assert np.allclose(np.gradient(w, r)[10:-10], dw[10:-10], atol=1e-3 * np.abs(dw).max())
    assert w[-1] == 0.0 and np.all(w >= 0)


# lattice quadrature error: the cubic spline is accurate at the paper's h = 1.2 d0;
# Wendland C2 needs a wider h (it is usually run at h >= 1.3 d0)
@pytest.mark.parametrize("cls,h_by_d0,tol", [(CubicSpline, 1.2, 1e-3), (WendlandC2, 1.5, 1e-2)])
def test_partition_of_unity_and_zero_gradient_sum_on_lattice(cls, h_by_d0, tol):
    d0 = 0.01
    k = cls(cls.Settings(), setup_ctx(d0, h_by_d0))
    x = lattice(21, d0)
    nbr = attach_kernel(find_neighbours(x, k.support), k)
    centre = 10 * 21 + 10
    s = slice(nbr.indptr[centre], nbr.indptr[centre + 1])
    unity = d0 * d0 * (nbr.w[s].sum() + nbr.w0)
    assert abs(unity - 1.0) < tol
    assert abs(nbr.gx[s].sum()) < 1e-9 * np.abs(nbr.gx[s]).max()
    assert abs(nbr.gy[s].sum()) < 1e-9 * np.abs(nbr.gy[s]).max()


def _state(x, nbr, rho0=1000.0, d0=0.01):
    n = len(x)
    m = np.full(n, rho0 * d0 * d0)
    rho = summation_density(nbr.indptr, nbr.j, nbr.w, m, nbr.w0)
    return StepState(t=0, dt=1e-4, x=x, x_star=x, u=np.zeros((n, 2)), u_star=np.zeros((n, 2)),
                     rho=rho, rho_star=rho, m=m, kind=np.zeros(n, np.int64), nbr=nbr, rho0=rho0,
                     d0=d0, h=1.2 * d0)


def test_corrected_gradient_of_linear_field_is_exact_on_disordered_lattice():
    d0 = 0.01
    k = make(CubicSpline, d0)
    x = lattice(16, d0, jitter=0.2, seed=3)
    nbr = attach_kernel(find_neighbours(x, k.support), k)
    st = _state(x, nbr)
    corr = BonetLokCorrection(BonetLokSettings(), setup_ctx(d0))
    cgx, cgy = corr.corrected_gradients(st)
    f = 3.0 * x[:, 0] - 2.0 * x[:, 1] + 0.5
    i = nbr.row_of_pairs()
    v = st.m[nbr.j] / st.rho[nbr.j]
    df = f[nbr.j] - f[i]
    gx = np.bincount(i, v * df * cgx, len(x))
    gy = np.bincount(i, v * df * cgy, len(x))
    # interior particles (full support): exact to round-off
    inner = np.all((x > 3 * d0) & (x < 12 * d0), axis=1)
    assert np.max(np.abs(gx[inner] - 3.0)) < 1e-10
    assert np.max(np.abs(gy[inner] + 2.0)) < 1e-10
    # the plain gradient is not exact there: the correction does real work
    pgx = np.bincount(i, v * df * nbr.gx, len(x))
    assert np.max(np.abs(pgx[inner] - 3.0)) > 1e-3


def test_correction_falls_back_to_identity_where_support_is_truncated():
    d0 = 0.01
    k = make(CubicSpline, d0)
    x = np.array([[0.0, 0.0], [d0, 0.0]])  # a lone pair: the moment matrix is singular
    nbr = attach_kernel(find_neighbours(x, k.support), k)
    st = _state(x, nbr)
    L = BonetLokCorrection(BonetLokSettings(), setup_ctx(d0)).matrices(st)
    assert np.allclose(L, np.eye(2))
