"""Smoothed-aggregation AMG (pyamg) as the preconditioner of a Krylov solver.

The fastest PPE solver measured in shared/research/ecosystem.md (about 12
iterations at N = 19.6k). The hierarchy is rebuilt every step: reusing it after
particles moved failed in that measurement."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from sphfoam.interfaces import LinearSolver, SolveInfo, true_residual

from .base import IterativeSettings


class AMGSettings(IterativeSettings):
    type: str = "amg"
    accelerator: str = Field("bicgstab", pattern="^(bicgstab|cg|gmres)$",
                             description="Krylov method preconditioned by the AMG cycle")
    maxCoarse: int = Field(500, gt=1, description="size of the coarsest level")


class AMGSolver(LinearSolver):
    type_name = "amg"
    summary = "pyamg smoothed aggregation + BiCGStab"
    Settings = AMGSettings

    def solve(self, A, b, x0):
        import pyamg

        if A.shape[0] == 0:
            return np.zeros(0), SolveInfo(0, 0.0, True, self.type_name)
        s = self.settings
        ml = pyamg.smoothed_aggregation_solver(A, max_coarse=s.maxCoarse)
        residuals: list[float] = []
        x = ml.solve(b, x0=x0, tol=s.tolerance, maxiter=s.maxIter, accel=s.accelerator,
                     residuals=residuals)
        res = true_residual(A, x, b)
        ok = bool(np.isfinite(res) and res <= 10 * s.tolerance)
        return x, SolveInfo(max(len(residuals) - 1, 0), res, ok, self.type_name)
