"""No shifting: particles move by the step's position update alone (projection.py step 13, Shao & Lo 2003), as in the paper. The step skips
the shifting pass entirely (``active`` is False), so it costs nothing."""
from sphfoam.interfaces import ParticleShifting, PluginSettings


class NoShiftingSettings(PluginSettings):
    type: str = "none"


class NoShifting(ParticleShifting):
    type_name = "none"
    summary = "no shifting (the paper; no extra cost)"
    Settings = NoShiftingSettings
    active = False
