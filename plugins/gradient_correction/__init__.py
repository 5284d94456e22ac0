"""Kernel-gradient corrections for the viscous term."""
from sphfoam import hookimpl

from .bonet_lok import BonetLokCorrection
from .none import NoCorrection


@hookimpl
def sphfoam_register(registry):
    registry.add(NoCorrection)
    registry.add(BonetLokCorrection)
