"""PPE source terms (right-hand side b of div(1/rho* grad p) = b)."""
from sphfoam import hookimpl

from .density_invariant import DensityInvariantSource
from .density_relaxation import DensityRelaxationSource
from .higher_order import HigherOrderSource
from .sinusoidal import SinusoidalSource


@hookimpl
def sphfoam_register(registry):
    registry.add(DensityInvariantSource)
    registry.add(DensityRelaxationSource)
    registry.add(HigherOrderSource)
    registry.add(SinusoidalSource)
