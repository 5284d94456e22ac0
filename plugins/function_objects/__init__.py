"""Run-time function objects (probes)."""
from sphfoam import hookimpl

from .fluid_extent import FluidExtent
from .probes import Probes


@hookimpl
def sphfoam_register(registry):
    registry.add(Probes)
    registry.add(FluidExtent)
