"""Extent of the fluid: the largest x and y of the bulk's fluid particles (those
with at least ``minNeighbours`` fluid neighbours), every step, written like a probe file with one column per quantity:
``postProcessing/<name>/<startTime>/extent``. Column 0 is the dam-break surge
front. Column 1 is the top of the bulk anywhere in the tank, not the run-up at a
wall: a sheet thrown up elsewhere counts (in the dam break, the arc ejected at
the left wall before the impact). For the water level at a wall, put a
``waveGauges`` station next to it."""
from __future__ import annotations

import numpy as np
from pydantic import Field

from sphfoam.interfaces import FunctionObject, PluginSettings
from sphfoam.io.probefile import ProbeFileWriter

from .connected import bulk_maximum


class FluidExtentSettings(PluginSettings):
    type: str = "fluidExtent"
    minNeighbours: int = Field(3, ge=0, description="ignore fluid particles with fewer fluid neighbours "
                               "(isolated droplets) when taking the extent")
    writeInterval: int = Field(1, ge=1, description="write every N steps")


class FluidExtent(FunctionObject):
    type_name = "fluidExtent"
    summary = "max x and max y of the fluid (surge front, top of the bulk) per step"
    Settings = FluidExtentSettings

    def start(self, run):
        folder = run.path / "postProcessing" / self.name / run.start_name
        # two pseudo-probes: column 0 = front x_max, column 1 = top y_max
        self.writer = ProbeFileWriter(folder / "extent", np.zeros((2, 2)), header=(
            "fluidExtent: column 0 (probe 0) is the surge front, the largest x of the bulk [m];",
            "column 1 (probe 1) is the top of the bulk, its largest y [m] (the locations are placeholders)"))
        self.execute(run, force=True)

    def execute(self, run, force=False):
        if not force and run.step % self.settings.writeInterval:
            return
        everyone = np.ones(run.ps.n, dtype=np.bool_)
        top = [bulk_maximum(run, run.ps.x[:, d], everyone, self.settings.minNeighbours) for d in (0, 1)]
        if np.isnan(top[0]):   # no fluid particle in the bulk
            return
        self.writer.write(run.t, np.array(top))

    def end(self, run):
        if hasattr(self, "writer"):
            self.writer.close()
