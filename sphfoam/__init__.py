"""sphfoam: Incompressible SPH (Khayyer, Gotoh & Shao 2009) with OpenFOAM-style
cases and pluggy plugins. The time step is in :mod:`sphfoam.projection`."""
__version__ = "0.1.0"

from .hookspecs import hookimpl  # noqa: E402,F401  (for plugin authors)
