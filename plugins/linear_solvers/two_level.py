"""Two-level BiCGStab: Krylov iterations preconditioned by Jacobi plus an
aggregation coarse-grid correction (not in the paper; a solver choice, like the
paper's unnamed one).

Jacobi-CG needs more iterations as the particle count grows (180 at 4k unknowns,
360 at 18k in ``benchmarks/bench_step.py``), because Jacobi only damps the error
locally. Here the unknowns are grouped into aggregates of about nine strongly
coupled neighbours (``strong_aggregates``, from the matrix alone: no particle
positions), and every preconditioner application also solves the PPE restricted
to the aggregates, E = Z^T A Z, exactly (SuperLU, factorised once per solve).
On the captured PPEs (tolerance 1e-6) this took 9 BiCGStab iterations at 4k
unknowns (dam break) and 19 at 10k (flume, at the impact), where Jacobi-CG took
180-250 (benchmarks/README.md). CG with the same preconditioner stalled on the
flume's matrix, which is not symmetric next to the paddle.

If the coarse factorisation fails (a singular E) the solver falls back to
Jacobi-CG; if the result misses the tolerance, Jacobi-BiCGStab continues from it
(``bicgstab_fallback``).
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from pydantic import Field

from sphfoam.interfaces import LinearSolver, SolveInfo

from .base import IterativeSettings
from .cg_kernel import csr_arrays, jacobi_pcg
from .krylov import bicgstab_fallback
from .two_level_kernel import galerkin_coarse, strong_aggregates, two_level_bicgstab


class TwoLevelSettings(IterativeSettings):
    type: str = "twoLevelBiCGStab"
    strength: float = Field(0.25, ge=0, le=1, json_schema_extra={"units": "-"},
                            description="a link i-j is strong when |a_ij| >= strength max_k |a_ik|; "
                                        "aggregates grow over strong links (0: all links, larger aggregates)")


def coarse_factors(indptr, indices, data, agg, nc):
    """SuperLU factors of E = Z^T A Z as the flat arrays ``lu_solve`` takes."""
    e_ptr, e_ind, e_val = galerkin_coarse(indptr, indices, data, agg, nc)
    lu = spla.splu(sp.csr_matrix((e_val, e_ind, e_ptr), shape=(nc, nc)).tocsc(), permc_spec="MMD_AT_PLUS_A")
    L, U = lu.L.tocsc(), lu.U.tocsc()
    as64 = lambda a: np.ascontiguousarray(a, dtype=np.int64)  # noqa: E731
    return (as64(L.indptr), as64(L.indices), L.data, as64(U.indptr), as64(U.indices), U.data,
            as64(lu.perm_r), as64(lu.perm_c))


class TwoLevelBiCGStab(LinearSolver):
    type_name = "twoLevelBiCGStab"
    summary = "BiCGStab, Jacobi + aggregation coarse-grid preconditioner (numba + SuperLU)"
    Settings = TwoLevelSettings

    def solve(self, A, b, x0):
        if A.shape[0] == 0:
            return np.zeros(0), SolveInfo(0, 0.0, True, self.type_name)
        s = self.settings
        A = A.tocsr()
        arrays = csr_arrays(A)
        b = np.ascontiguousarray(b, dtype=np.float64)
        x0 = np.ascontiguousarray(x0, dtype=np.float64)
        agg, nc = strong_aggregates(*arrays, s.strength)
        try:
            factors = coarse_factors(*arrays, agg, nc)
        except RuntimeError:          # SuperLU: "Factor is exactly singular"
            x, iters, _ = jacobi_pcg(*arrays, b, x0, s.tolerance, s.maxIter)
            return bicgstab_fallback(A, b, x, iters, s, "pcg")
        x, iters, _ = two_level_bicgstab(*arrays, b, x0, agg, factors, s.tolerance, s.maxIter)
        return bicgstab_fallback(A, b, x, iters, s, self.type_name)
