"""Density relaxation: a fraction of the density-invariant source (Eq. 8) added to
the higher-order source (Eq. 16). Not in the paper.

    b_i += gamma (rho0 - rho*_i) / (rho0 dt^2)

Eq. 16 drives the velocity divergence to zero but nothing in it returns a
particle's density to rho0 once it has drifted; with gamma > 0 a compressed
particle (rho* > rho0) gets a little more pressure and a dilated one a little
less, as with Eq. 8. Selected under ``additionalSources`` in ``sphSchemes``;
gamma = 1 would add all of Eq. 8 and with it its noise.
"""
from __future__ import annotations

from pydantic import Field

from sphfoam.interfaces import PluginSettings, SourceTerm

from .density_invariant import eq8_source


class DensityRelaxationSettings(PluginSettings):
    type: str = "densityRelaxation"
    gamma: float = Field(..., gt=0, le=1, description="fraction of the Eq. 8 source added",
                         json_schema_extra={"units": "-"})


class DensityRelaxationSource(SourceTerm):
    type_name = "densityRelaxation"
    summary = "gamma (rho0 - rho*)/(rho0 dt^2) added to the source (a fraction of Eq. 8)"
    Settings = DensityRelaxationSettings

    def source(self, state):
        return self.settings.gamma * eq8_source(state.rho0, state.rho_star, state.dt)
