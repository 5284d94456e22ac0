"""sphfoam: Incompressible SPH (Khayyer, Gotoh & Shao 2009) with OpenFOAM-style
cases and pluggy plugins. The time step is in :mod:`sphfoam.projection`."""
import os as _os

__version__ = "0.1.0"

# numba's threading layer: on the 2-core CI-class machines the GNU OpenMP layer
# ran our kernels 10-30x slower than `workqueue` (e.g. the density sum over 121k
# pairs: 7.7 ms with omp, 0.36 ms with workqueue, 0.22 ms single-threaded), so
# sphfoam prefers workqueue unless NUMBA_THREADING_LAYER says otherwise.
# OpenBLAS worker threads compete with numba's on 2 cores (benchmarks/README.md:
# 1.7-3x slower steps up to 21k particles); the solvers here gain nothing from them.
# Effective only when sphfoam is imported before numpy (as the `sphfoam` command does).
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if "NUMBA_THREADING_LAYER" not in _os.environ:
    import numba as _numba

    _numba.config.THREADING_LAYER = "workqueue"

from .hookspecs import hookimpl  # noqa: E402,F401  (for plugin authors)
