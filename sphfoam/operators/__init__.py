"""SPH operators of the projection method, one file each, all numba-compiled
pure functions over the shared CSR pair list (see :mod:`sphfoam.neighbours`)."""
