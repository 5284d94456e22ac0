"""The designed sinusoidal addition of paper §4.2, Eq. 17:

    S^M_i = S^I_i + A_st sin(2 pi t / T_st + phase),   phase = pi in the paper.

Selected under ``additionalSources`` in ``sphSchemes``; it is added at every
particle solved in the PPE. For a tank of depth h with p = 0 at the surface the
pressure response at the bed is -rho A_st h^2/2 sin(...), so A_st = 2 dp/(rho h^2)
gives an oscillation of amplitude dp there (3.70 s^-2 for 2000 Pa, h = 1.04 m).
"""
from __future__ import annotations

import numpy as np
from pydantic import Field

from sphfoam.interfaces import PluginSettings, SourceTerm


class SinusoidalSettings(PluginSettings):
    type: str = "sinusoidal"
    amplitude: float = Field(..., description="A_st, added to the PPE source", json_schema_extra={"units": "1/s^2"})
    period: float = Field(..., gt=0, description="T_st", json_schema_extra={"units": "s"})
    phase: float = Field(np.pi, description="phase offset (pi in Eq. 17)", json_schema_extra={"units": "rad"})


class SinusoidalSource(SourceTerm):
    type_name = "sinusoidal"
    summary = "A_st sin(2 pi t/T_st + pi) added to the source (Eq. 17)"
    Settings = SinusoidalSettings

    def value(self, t: float) -> float:
        s = self.settings
        return s.amplitude * np.sin(2.0 * np.pi * t / s.period + s.phase)

    def source(self, state):
        # evaluated at the new time level, where the PPE pressure lives
        return np.full(len(state.m), self.value(state.t + state.dt))
