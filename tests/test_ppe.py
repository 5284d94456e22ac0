"""PPE: the Eq. 7 Laplacian, matrix symmetry, and the sign/magnitude agreement
of the two source terms (Eq. 8 and Eq. 16)."""
import numpy as np

from sphfoam.interfaces import StepState
from sphfoam.neighbours import attach_kernel, find_neighbours
from sphfoam.operators.density import density_at, summation_density
from sphfoam.operators.laplacian import assemble_ppe
from sphfoam_plugins.kernels.cubic_spline import CubicSpline
from sphfoam_plugins.source_terms.density_invariant import DensityInvariantSource
from sphfoam_plugins.source_terms.higher_order import HigherOrderSource

from conftest import lattice, setup_ctx

D0, RHO0 = 0.01, 1000.0


def _setup(n=25, jitter=0.0, skin=0.0):
    k = CubicSpline(CubicSpline.Settings(), setup_ctx(D0))
    x = lattice(n, D0, jitter=jitter, seed=1)
    nbr = attach_kernel(find_neighbours(x, k.support + skin), k)
    m = np.full(len(x), RHO0 / (k.evaluate(np.hypot(*np.meshgrid(np.arange(-4, 5) * D0, np.arange(-4, 5) * D0)).ravel())[0].sum()))
    rho = summation_density(nbr.indptr, nbr.j, nbr.w, m, nbr.w0)
    return k, x, nbr, m, rho


def _lattice_laplacian_of_quadratic(k, m, eta2):
    """Eq. 7 at an interior lattice particle for p = x^2 + 2 y^2, summed here by
    numpy over the lattice offsets: p_i - p_j = -grad p . r - (r_x^2 + 2 r_y^2)
    with r = x_j - x_i, and the grad p term cancels over the symmetric lattice,
    so L p_i = -sum_j m 8/(2 rho0)^2 (r . grad W) / (r^2 + eta^2) (r_x^2 + 2 r_y^2)."""
    a, b = np.meshgrid(np.arange(-4, 5) * D0, np.arange(-4, 5) * D0)
    rx, ry = a.ravel(), b.ravel()
    r = np.hypot(rx, ry)
    keep = r > 0
    rx, ry, r = rx[keep], ry[keep], r[keep]
    _, dwdr = k.evaluate(r)
    coef = m * 8.0 / (2 * RHO0) ** 2 * (r * dwdr) / (r * r + eta2)   # r_ij . grad_i W_ij = r W'(r)
    return -np.sum(coef * (rx * rx + 2 * ry * ry))


def test_laplacian_of_quadratic_field():
    """The assembled PPE matrix (the solver's, A = -L) applied to a quadratic
    field equals Eq. 7 summed independently over the lattice, with and without
    the eta^2 regularisation; and it approximates lap p / rho = 6 / rho0."""
    k, x, nbr, m, rho = _setup()
    p = x[:, 0] ** 2 + 2.0 * x[:, 1] ** 2  # lap p = 6
    inner = np.all((x > 3 * D0) & (x < 21 * D0), axis=1)
    for eta2 in (0.0, 0.01 * (1.2 * D0) ** 2):
        A, rows = assemble_ppe(nbr, m, rho, np.arange(len(x)), np.ones(len(x), bool), eta2=eta2)
        assert np.array_equal(rows, np.arange(len(x)))
        lap = -(A @ p)
        expected = _lattice_laplacian_of_quadratic(k, m[0], eta2)
        assert np.allclose(lap[inner], expected, rtol=1e-10, atol=0)
        # Eq. 7 is div(1/rho grad p) = lap p / rho for constant rho; the lattice sum
        # at h = 1.2 d0 and the Shao & Lo eta^2 = 0.01 h^2 keep it within 2 %
        assert abs(expected * RHO0 / 6.0 - 1) < 0.02


def test_matrix_is_symmetric_with_equal_masses_and_an_M_matrix():
    k, x, nbr, m, rho = _setup(jitter=0.15)
    link = np.arange(len(x))
    top = x[:, 1] > 22.5 * D0  # Dirichlet rows (a free surface)
    A, rows = assemble_ppe(nbr, m, rho, link, ~top, eta2=0.01 * (1.2 * D0) ** 2)
    asym = abs(A - A.T).max()
    assert asym <= 1e-12 * abs(A).max()
    assert np.all(A.diagonal() > 0)
    off = A - __import__("scipy.sparse", fromlist=["diags"]).diags(A.diagonal())
    assert off.max() <= 0.0
    assert len(rows) == int((~top).sum())


def _sources(strain_rate):
    """Both sources for the uniform compression u = -strain_rate * (x - xc)."""
    skin = 0.2 * D0
    k, x, nbr, m, rho = _setup(skin=skin)
    xc = x.mean(axis=0)
    u = -strain_rate * (x - xc)
    dt = 1e-3
    x_star = x + dt * u
    rho_star = density_at(nbr, x_star, m, k)
    st = StepState(t=0.0, dt=dt, x=x, x_star=x_star, u=np.zeros_like(u), u_star=u, rho=rho,
                   rho_star=rho_star, m=m, kind=np.zeros(len(x), np.int64), nbr=nbr, rho0=RHO0,
                   d0=D0, h=1.2 * D0)
    ctx = setup_ctx(D0)
    b8 = DensityInvariantSource(DensityInvariantSource.Settings(), ctx).source(st)
    b16 = HigherOrderSource(HigherOrderSource.Settings(), ctx).source(st)
    inner = np.all(np.abs(x - xc) < 6 * D0, axis=1)
    # Eq. 8 compares with rho0; remove the lattice's own small density offset
    b8_rel = b8 - (RHO0 - rho) / (RHO0 * dt ** 2)
    return b8_rel[inner], b16[inner], dt


def test_eq8_and_eq16_agree_in_sign_and_magnitude_under_compression():
    b8, b16, dt = _sources(strain_rate=1e-2)
    # compression: both right-hand sides are negative, i.e. positive pressure
    assert np.all(b8 < 0) and np.all(b16 < 0)
    # the continuum value: div u = -2 eps, b = div(u*)/dt = -2 eps/dt
    assert np.allclose(b16, -2e-2 / dt, rtol=0.01)
    # a small uniform compression: Eq. 8 = Eq. 16 to first order in eps dt
    assert np.allclose(b8, b16, rtol=1e-3)


def test_expansion_gives_negative_pressure_source_sign_flips():
    b8, b16, _ = _sources(strain_rate=-1e-2)
    assert np.all(b8 > 0) and np.all(b16 > 0)


def test_compressed_block_gets_positive_pressure():
    """End to end through the solver: compression -> p > 0 inside, with either source."""
    from sphfoam_plugins.linear_solvers.direct import DirectSolver

    skin = 0.2 * D0
    k, x, nbr, m, rho = _setup(skin=skin)
    xc = x.mean(axis=0)
    edge = np.any((x < 1.5 * D0) | (x > 22.5 * D0), axis=1)  # Dirichlet frame
    A, rows = assemble_ppe(nbr, m, rho, np.arange(len(x)), ~edge, eta2=0.01 * (1.2 * D0) ** 2)
    solver = DirectSolver(DirectSolver.Settings(), setup_ctx(D0))
    u = -1e-2 * (x - xc)
    st = StepState(t=0, dt=1e-3, x=x, x_star=x + 1e-3 * u, u=0 * u, u_star=u, rho=rho,
                   rho_star=density_at(nbr, x + 1e-3 * u, m, k), m=m, kind=np.zeros(len(x), np.int64),
                   nbr=nbr, rho0=RHO0, d0=D0, h=1.2 * D0)
    st.rho_star = st.rho_star - rho + RHO0  # remove the lattice offset for Eq. 8
    for src in (DensityInvariantSource, HigherOrderSource):
        b = src(src.Settings(), setup_ctx(D0)).source(st)
        p, info = solver.solve(A, -b[rows], np.zeros(len(rows)))
        assert info.converged
        assert p.min() > 0, src.__name__


def test_density_relaxation_is_a_fraction_of_eq8_with_its_sign():
    """The optional densityRelaxation addition pushes the way Eq. 8 does: a
    compressed particle (rho* > rho0) gets b < 0, i.e. more pressure."""
    from sphfoam_plugins.source_terms.density_relaxation import DensityRelaxationSource

    rho_star = RHO0 * np.array([1.05, 1.0, 0.95])
    st = StepState(t=0.0, dt=1e-3, x=np.zeros((3, 2)), x_star=None, u=None, u_star=None, rho=rho_star,
                   rho_star=rho_star, m=np.ones(3), kind=np.zeros(3, np.int64), nbr=None, rho0=RHO0,
                   d0=D0, h=1.2 * D0)
    ctx = setup_ctx(D0)
    b8 = DensityInvariantSource(DensityInvariantSource.Settings(), ctx).source(st)
    relax = DensityRelaxationSource(DensityRelaxationSource.Settings(gamma=0.05), ctx).source(st)
    assert relax[0] < 0 < relax[2] and relax[1] == 0
    # Eq. 8's right-hand side (rho0 - rho*) / (rho0 dt^2), times gamma
    assert np.allclose(b8, [-5.0e4, 0.0, 5.0e4], rtol=1e-12, atol=1e-9)
    assert np.allclose(relax, [-2500.0, 0.0, 2500.0], rtol=1e-12, atol=1e-9)


def test_density_relaxation_needs_a_gamma_in_range():
    import pydantic
    import pytest

    from sphfoam_plugins.source_terms.density_relaxation import DensityRelaxationSource

    for bad in ({}, {"gamma": 0}, {"gamma": 1.5}):
        with pytest.raises(pydantic.ValidationError):
            DensityRelaxationSource.Settings(**bad)


def test_merged_assembly_is_the_canonical_matrix_in_pair_order():
    """``sorted_columns=False`` (for solvers that read the CSR arrays): the same
    entries as scipy's canonical matrix, each column once per row, the diagonal
    first, no stored zeros; here two rows of particles stand for the row above
    them, as dummies for their wall particle, so that columns are shared."""
    k, x, nbr, m, rho = _setup(jitter=0.15)
    link = np.arange(len(x))
    low = np.flatnonzero(x[:, 1] < 1.5 * D0)
    link[low] = low + 2 * 25                       # two lattice rows up (n = 25 per row)
    solve = (x[:, 1] >= 1.5 * D0) & (x[:, 1] < 22.5 * D0)
    eta2 = 0.01 * (1.2 * D0) ** 2
    A, rows = assemble_ppe(nbr, m, rho, link, solve, eta2)
    B, rows_b = assemble_ppe(nbr, m, rho, link, solve, eta2, sorted_columns=False)
    assert np.array_equal(rows, rows_b) and A.nnz == B.nnz
    assert abs(A - B).max() <= 1e-14 * abs(A).max()
    for r in range(B.shape[0]):
        cols = B.indices[B.indptr[r]:B.indptr[r + 1]]
        assert cols[0] == r and len(set(cols.tolist())) == len(cols)
    assert np.all(B.data != 0.0)
    unknown = np.full(len(x), -1)
    unknown[rows] = np.arange(len(rows))
    shared = 0
    for i in rows:                                 # rows where two pairs land in one column
        c = unknown[link[nbr.j[nbr.indptr[i]:nbr.indptr[i + 1]]]]
        c = c[c >= 0]
        shared += len(c) > len(set(c.tolist()))
    assert shared > 0
