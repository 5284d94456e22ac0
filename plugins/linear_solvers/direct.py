"""Sparse direct solve (SuperLU via scipy): exact, for small cases and tests."""
from __future__ import annotations

import numpy as np
import scipy.sparse.linalg as spla
from pydantic import Field

from sphfoam.interfaces import LinearSolver, PluginSettings, SolveInfo, true_residual


class DirectSettings(PluginSettings):
    type: str = "direct"
    tolerance: float = Field(1e-8, gt=0, description="a residual above this is reported as not converged",
                             json_schema_extra={"units": "-"})


class DirectSolver(LinearSolver):
    type_name = "direct"
    summary = "scipy spsolve (SuperLU); exact, O(N^1.5) memory"
    Settings = DirectSettings

    def solve(self, A, b, x0):
        if A.shape[0] == 0:
            return np.zeros(0), SolveInfo(0, 0.0, True, self.type_name)
        x = spla.spsolve(A.tocsc(), b)
        res = true_residual(A, x, b)
        ok = bool(np.isfinite(res) and res <= self.settings.tolerance)
        return x, SolveInfo(1, res, ok, self.type_name)
