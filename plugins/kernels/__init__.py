"""Smoothing kernels."""
from sphfoam import hookimpl

from .cubic_spline import CubicSpline
from .wendland import WendlandC2


@hookimpl
def sphfoam_register(registry):
    registry.add(CubicSpline)
    registry.add(WendlandC2)
