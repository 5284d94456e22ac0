"""BiCGStab with a Jacobi (diagonal) preconditioner: no extra dependency."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from sphfoam.interfaces import LinearSolver, SolveInfo, true_residual

from .base import IterativeSettings
from .cg_kernel import csr_arrays, csr_true_residual, jacobi_pcg


def jacobi(A):
    """The diagonal (Jacobi) preconditioner of A."""
    d = A.diagonal()
    return sp.diags(1.0 / np.where(d != 0, d, 1.0))


class IterationCounter:
    def __init__(self):
        self.n = 0

    def __call__(self, _):
        self.n += 1


class JacobiSettings(IterativeSettings):
    type: str = "bicgstab"


class JacobiBiCGStab(LinearSolver):
    type_name = "bicgstab"
    summary = "scipy BiCGStab, Jacobi preconditioner"
    Settings = JacobiSettings

    def solve(self, A, b, x0):
        if A.shape[0] == 0:
            return np.zeros(0), SolveInfo(0, 0.0, True, self.type_name)
        M, count, s = jacobi(A), IterationCounter(), self.settings
        x, _ = spla.bicgstab(A, b, x0=x0, rtol=s.tolerance, maxiter=s.maxIter, M=M, callback=count)
        res = true_residual(A, x, b)
        ok = bool(np.isfinite(res) and res <= 10 * s.tolerance)
        return x, SolveInfo(count.n, res, ok, self.type_name)


class PCGSettings(IterativeSettings):
    type: str = "pcg"


class JacobiPCG(LinearSolver):
    """Conjugate gradients with a Jacobi preconditioner, compiled (``cg_kernel``).

    The PPE matrix is symmetric except for the dummy-to-wall links (about 2 % in
    ||A - A^T|| / ||A|| in the dam break), and CG converges on it in about 150
    iterations at 5k unknowns, half of BiCGStab's time (one product per
    iteration instead of two). If CG does not reach the tolerance, scipy's
    BiCGStab continues from its result, so a non-converged solve is never
    returned silently."""
    type_name = "pcg"
    summary = "Jacobi-preconditioned CG (numba; BiCGStab fallback)"
    Settings = PCGSettings

    def solve(self, A, b, x0):
        if A.shape[0] == 0:
            return np.zeros(0), SolveInfo(0, 0.0, True, self.type_name)
        s = self.settings
        A = A.tocsr()
        arrays = csr_arrays(A)
        b = np.ascontiguousarray(b, dtype=np.float64)
        x, iters, _ = jacobi_pcg(*arrays, b, np.ascontiguousarray(x0, dtype=np.float64), s.tolerance, s.maxIter)
        return bicgstab_fallback(A, b, x, iters, s, self.type_name, arrays)


def bicgstab_fallback(A, b, x, iters: int, s: IterativeSettings, name: str, arrays=None):
    """Check a Krylov result's true residual (with ``arrays``, A's ``csr_arrays``,
    by the parallel product); if it misses the tolerance, let scipy's
    Jacobi-BiCGStab continue from it, so that a non-converged solve is never
    returned silently."""
    res = true_residual(A, x, b) if arrays is None else csr_true_residual(*arrays, x, b)
    if not (np.isfinite(res) and res <= 10 * s.tolerance):
        count = IterationCounter()
        x, _ = spla.bicgstab(A, b, x0=np.nan_to_num(x), rtol=s.tolerance, maxiter=s.maxIter, M=jacobi(A),
                             callback=count)
        iters += count.n
        res = true_residual(A, x, b)
        name = f"{name}+bicgstab"
    ok = bool(np.isfinite(res) and res <= 10 * s.tolerance)
    return x, SolveInfo(iters, res, ok, name)
