"""No correction: the viscous term uses the plain kernel gradient (ISPH, ISPH-HS)."""
from sphfoam.interfaces import GradientCorrection, PluginSettings


class NoCorrectionSettings(PluginSettings):
    type: str = "none"


class NoCorrection(GradientCorrection):
    type_name = "none"
    summary = "plain grad W (no extra cost)"
    Settings = NoCorrectionSettings

    def corrected_gradients(self, state):
        return state.nbr.gx, state.nbr.gy
