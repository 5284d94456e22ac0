"""Run-time function objects (probes)."""
from sphfoam import hookimpl

from .probes import Probes


@hookimpl
def sphfoam_register(registry):
    registry.add(Probes)
