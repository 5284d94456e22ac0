"""Free-surface detectors (particles that get p = 0)."""
from sphfoam import hookimpl

from .asa import AsymmetryDetector
from .density_threshold import DensityThresholdDetector


@hookimpl
def sphfoam_register(registry):
    registry.add(DensityThresholdDetector)
    registry.add(AsymmetryDetector)
