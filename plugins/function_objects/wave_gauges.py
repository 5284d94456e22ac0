"""Wave gauges: the free-surface elevation eta(t) at given x stations, written
like a probe file to ``postProcessing/<name>/<startTime>/eta`` (metres above
``stillWaterLevel``; ``nan`` while a station is dry).

The surface at a station is the highest fluid particle within ``halfWidthByD0``
d0 of it; fluid particles with fewer than ``minNeighbours`` fluid neighbours
(spray, droplets) are ignored. Fluid particles sit on the lattice rows, so a tank
at rest reads eta = 0 exactly; in motion the reading resolves the surface to
about d0/2.
"""
from __future__ import annotations

import numpy as np
from pydantic import Field, field_validator

from sphfoam.interfaces import FunctionObject, PluginSettings
from sphfoam.io.probefile import ProbeFileWriter

from .connected import bulk_maximum
from .probes import check_inside


class WaveGaugesSettings(PluginSettings):
    type: str = "waveGauges"
    locations: list[float] = Field(..., min_length=1, description="x of each gauge",
                                   json_schema_extra={"units": "m"})
    stillWaterLevel: float = Field(..., description="y of the still water surface", json_schema_extra={"units": "m"})
    halfWidthByD0: float = Field(1.0, gt=0, description="half width of the column searched, in d0")
    minNeighbours: int = Field(3, ge=0, description="ignore fluid particles with fewer fluid neighbours")
    writeInterval: int = Field(1, ge=1, description="write every N steps")

    @field_validator("locations", mode="before")
    @classmethod
    def _listify(cls, v):
        return [v] if isinstance(v, (int, float)) else v


class WaveGauges(FunctionObject):
    type_name = "waveGauges"
    summary = "free-surface elevation at given x stations (probe-file format)"
    Settings = WaveGaugesSettings

    def check(self, ps, case):
        """Every station within the particles' x range."""
        check_inside(np.c_[self.settings.locations], ps, "system/controlDict",
                     f"functions.{self.name}.locations", axes=(0,))

    def start(self, run):
        s = self.settings
        self.stations = np.asarray(s.locations, float)
        folder = run.path / "postProcessing" / self.name / run.start_name
        self.writer = ProbeFileWriter(folder / "eta", np.c_[self.stations, np.full(len(self.stations), s.stillWaterLevel)],
                                      header=(f"waveGauges: eta [m], the surface above stillWaterLevel "
                                              f"{s.stillWaterLevel:g} m at each station x; nan while it is dry",))
        self.execute(run, force=True)

    def execute(self, run, force=False):
        s = self.settings
        if not force and run.step % s.writeInterval:
            return
        x = run.ps.x
        half_width = s.halfWidthByD0 * self.setup.d0
        y = np.array([bulk_maximum(run, x[:, 1], np.abs(x[:, 0] - xs) <= half_width, s.minNeighbours)
                      for xs in self.stations])
        self.writer.write(run.t, y - s.stillWaterLevel)

    def end(self, run):
        if hasattr(self, "writer"):
            self.writer.close()
