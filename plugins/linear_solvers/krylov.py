"""BiCGStab with a Jacobi (diagonal) preconditioner: no extra dependency."""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from sphfoam.interfaces import LinearSolver, SolveInfo, true_residual

from .base import IterativeSettings


class JacobiSettings(IterativeSettings):
    type: str = "bicgstab"


class JacobiBiCGStab(LinearSolver):
    type_name = "bicgstab"
    summary = "scipy BiCGStab, Jacobi preconditioner"
    Settings = JacobiSettings

    def solve(self, A, b, x0):
        if A.shape[0] == 0:
            return np.zeros(0), SolveInfo(0, 0.0, True, self.type_name)
        d = A.diagonal()
        M = sp.diags(1.0 / np.where(d != 0, d, 1.0))
        it = [0]

        def count(_):
            it[0] += 1

        s = self.settings
        x, _ = spla.bicgstab(A, b, x0=x0, rtol=s.tolerance, maxiter=s.maxIter, M=M, callback=count)
        res = true_residual(A, x, b)
        ok = bool(np.isfinite(res) and res <= 10 * s.tolerance)
        return x, SolveInfo(it[0], res, ok, self.type_name)
