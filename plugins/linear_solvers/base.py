"""Settings shared by the iterative solvers."""
from pydantic import Field

from sphfoam.interfaces import PluginSettings


class IterativeSettings(PluginSettings):
    tolerance: float = Field(1e-8, gt=0, lt=1, description="relative residual ||b-Ax||/||b|| to reach",
                             json_schema_extra={"units": "-"})
    maxIter: int = Field(1000, gt=0, description="iteration limit", json_schema_extra={"units": "-"})
