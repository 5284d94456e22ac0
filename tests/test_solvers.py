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
