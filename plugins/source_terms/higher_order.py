"""Higher-order source of ISPH-HS, Eq. 16, from the density rate of Eq. 14.

As printed, Eq. 16 reads b = +(1/(rho0 dt)) sum_j m_j grad_i W_ij . u*_ij, which
has the opposite sign to Eq. 8 with u_ij = u_i - u_j (the sum is D rho/Dt > 0
under compression). sphfoam implements the sign that agrees with Eq. 8, so that a
compressed particle gets a positive pressure:

    b_i = -(1/(rho0 dt)) sum_j m_j u*_ij . grad_i W_ij = -(1/(rho0 dt)) (D rho*/Dt)_i

(tests/test_ppe.py shows both sources agree in sign and, for a small uniform
compression, in magnitude.)
"""
from __future__ import annotations

from sphfoam.interfaces import PluginSettings, SourceTerm
from sphfoam.operators.density import density_rate


class HigherOrderSettings(PluginSettings):
    type: str = "higherOrder"


class HigherOrderSource(SourceTerm):
    type_name = "higherOrder"
    summary = "-(1/(rho0 dt)) sum_j m_j u*_ij . grad W_ij  (Eq. 16, sign as Eq. 8)"
    Settings = HigherOrderSettings

    def source(self, state):
        n = state.nbr
        drho = density_rate(n.indptr, n.j, n.gx, n.gy, state.m, state.u_star)
        return -drho / (state.rho0 * state.dt)
