"""sphfoam: Incompressible SPH (Khayyer, Gotoh & Shao 2009) with OpenFOAM-style
cases and pluggy plugins. The time step is in :mod:`sphfoam.projection`."""
import os as _os

__version__ = "0.1.0"

# numba's threading layer: GNU OpenMP first, workqueue where OpenMP is missing.
# On this project's 2-core machines (benchmarks/README.md, 2026-12-13 re-run), with
# OpenBLAS single-threaded, one numba thread took 19.4 ms per step at 5.3k particles
# under omp and 29.6-30.5 ms under workqueue (cause not profiled). (An earlier note here measured omp 10-30x
# slower; that was OpenBLAS's spinning worker threads competing with omp's.)
# OpenBLAS worker threads compete with numba's on 2 cores; the solvers here gain
# nothing from them. This default takes effect when sphfoam is imported before numpy
# (as the `sphfoam` command does); `runner.run_case` also limits the loaded BLAS
# libraries at run time (threadpoolctl), for API users who import numpy first.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
if "NUMBA_THREADING_LAYER" not in _os.environ:
    import numba as _numba

    _numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

from .hookspecs import hookimpl  # noqa: E402  (for plugin authors)

__all__ = ["hookimpl", "__version__"]
