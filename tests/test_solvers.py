"""Every linear solver reaches its tolerance on a PPE matrix and reports the true residual."""
import numpy as np
import pytest

from sphfoam.operators.laplacian import assemble_ppe
from sphfoam.registry import get_registry

from conftest import setup_ctx
from test_ppe import D0, _setup


@pytest.mark.parametrize("name", ["direct", "bicgstab", "pcg", "amg"])
def test_solver_reaches_tolerance_and_reports_true_residual(name):
    k, x, nbr, m, rho = _setup(n=30, jitter=0.15)
    link = np.arange(len(x))
    top = x[:, 1] > 27.5 * D0
    A, rows = assemble_ppe(nbr, m, rho, link, ~top, eta2=0.01 * (1.2 * D0) ** 2)
    b = np.random.default_rng(0).normal(size=A.shape[0])
    cls = get_registry().get("linearSolver", name)
    solver = cls(cls.Settings(type=name, tolerance=1e-8), setup_ctx(D0))
    xs, info = solver.solve(A, b, np.zeros_like(b))
    true = np.linalg.norm(b - A @ xs) / np.linalg.norm(b)
    assert info.converged and info.residual == pytest.approx(true, rel=1e-6, abs=1e-15)
    assert true < 1e-7
    # a limit of one iteration cannot converge: it is reported, not hidden
    if name in ("bicgstab", "pcg", "amg"):
        s1 = cls(cls.Settings(type=name, tolerance=1e-12, maxIter=1), setup_ctx(D0))
        _, info1 = s1.solve(A, b, np.zeros_like(b))
        assert not info1.converged and info1.residual > 1e-12


def test_compiled_cg_follows_scipy_cg_iteration_for_iteration():
    import scipy.sparse.linalg as spla

    from sphfoam_plugins.linear_solvers.cg_kernel import csr_arrays, jacobi_pcg
    from sphfoam_plugins.linear_solvers.krylov import jacobi

    k, x, nbr, m, rho = _setup(n=30, jitter=0.15)
    top = x[:, 1] > 27.5 * D0
    A, rows = assemble_ppe(nbr, m, rho, np.arange(len(x)), ~top, eta2=0.01 * (1.2 * D0) ** 2)
    A = A.tocsr()
    b = np.random.default_rng(1).normal(size=A.shape[0])
    x0 = np.random.default_rng(2).normal(size=A.shape[0])
    count = [0]
    ref, _ = spla.cg(A, b, x0=x0, rtol=1e-9, M=jacobi(A), callback=lambda _: count.__setitem__(0, count[0] + 1))
    xs, iters, res = jacobi_pcg(*csr_arrays(A), b, x0, 1e-9, 1000)
    assert iters == count[0] and iters > 10
    assert res <= 1e-9 and np.linalg.norm(b - A @ xs) / np.linalg.norm(b) == pytest.approx(res, rel=1e-6)
    assert np.allclose(xs, ref, rtol=0, atol=1e-8 * np.abs(ref).max())
