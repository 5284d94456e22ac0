"""Density-invariant source of ISPH (Shao & Lo 2003), Eq. 8:

    b_i = (rho0 - rho*_i) / (rho0 dt^2)

Compression (rho* > rho0) gives b < 0 and so a positive pressure.
"""
from __future__ import annotations

from sphfoam.interfaces import PluginSettings, SourceTerm


def eq8_source(rho0: float, rho_star, dt: float):
    """(rho0 - rho*) / (rho0 dt^2), Eq. 8's right-hand side."""
    return (rho0 - rho_star) / (rho0 * dt ** 2)


class DensityInvariantSettings(PluginSettings):
    type: str = "densityInvariant"


class DensityInvariantSource(SourceTerm):
    type_name = "densityInvariant"
    summary = "(rho0 - rho*)/(rho0 dt^2)  (Eq. 8)"
    Settings = DensityInvariantSettings

    def source(self, state):
        return eq8_source(state.rho0, state.rho_star, state.dt)
