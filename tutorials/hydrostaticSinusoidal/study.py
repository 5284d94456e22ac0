"""Why the designed source of paper §4.2 gives more than its design amplitude.

    python tutorials/hydrostaticSinusoidal/study.py response

The tank's motion is tiny (|u| ~ 0.01 m/s, a displacement of 1e-3 d0 per
period), so the response of the pressure at A to Eq. 17 is the linear response
of the discrete operators on the initial lattice. ``response`` iterates the
step of sphfoam/projection.py on that frozen lattice (no gravity, which adds
the hydrostatic part only): the Eq. 16 source plus Eq. 17, the Eq. 7 PPE, the
Eq. 4 correction, the dummies' pressures. It prints

* the amplitude and phase at A against the design of README.md (which assumes
  an exact projection: the corrected velocity's divergence equal to Eq. 7's
  Laplacian of the pressure);
* the static response of the PPE to a uniform source against rho h^2 / 2;
* where the projection is not exact: for that static pressure, the divergence
  of the Eq. 4 gradient over the Eq. 7 Laplacian, by region and by row.
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def frozen_lattice(case_dir: Path):
    """The initial particles, pair list, densities and free-surface flags of a case."""
    from sphfoam.config.case import load_case
    from sphfoam.geometry import build_particles
    from sphfoam.neighbours import attach_kernel, find_neighbours
    from sphfoam.operators.density import summation_density
    from sphfoam.particles import DUMMY
    from sphfoam.runner import scheme_from_case

    case = load_case(case_dir)
    scheme = scheme_from_case(case)
    ps = build_particles(case.particle_dict, case.setup.rho0, case.kernel)
    nbr = attach_kernel(find_neighbours(ps.x, scheme.kernel.support), scheme.kernel)
    rho = summation_density(nbr.indptr, nbr.j, nbr.w, ps.m, nbr.w0)
    rho[ps.kind == DUMMY] = scheme.rho0
    fs = (rho < 0.99 * scheme.rho0) & (ps.kind != DUMMY)        # Eq. 9
    return case, scheme, ps, nbr, rho, fs


def response(case_dir: Path = HERE) -> dict:
    import scipy.sparse.linalg as spla

    from sphfoam.operators.density import density_rate
    from sphfoam.operators.laplacian import assemble_ppe
    from sphfoam.operators.pressure_gradient import pressure_acceleration
    from sphfoam.particles import DUMMY, FLUID, WALL

    case, scheme, ps, nbr, rho, fs = frozen_lattice(case_dir)
    (src,) = case.extra_sources                 # Eq. 17
    dt, rho0 = case.control.deltaT, scheme.rho0
    fluid = ps.kind == FLUID
    depth = ps.x[fluid, 1].max()                # the top row, where p = 0 (the bed's wall particles at y = 0)
    A, rows = assemble_ppe(nbr, ps.m, rho, ps.dummy_wall, (ps.kind != DUMMY) & ~fs, scheme.eta2)
    lu = spla.splu(A.tocsc())
    (probe,) = [f for f in case.function_objects if f.name == "probes"]
    loc = probe.settings.probeLocations[0]
    walls = np.flatnonzero(ps.kind == WALL)
    a_idx = walls[np.argmin(np.hypot(ps.x[walls, 0] - loc[0], ps.x[walls, 1] - loc[1]))]

    def solve(b):
        p = np.zeros(ps.n)
        p[rows] = lu.solve(-b[rows])
        return p[ps.dummy_wall]                 # dummies take their wall particle's pressure

    u = np.zeros_like(ps.u)
    t, ts, pa = 0.0, [], []
    for _ in range(int(round(0.5 / dt))):
        b = -density_rate(nbr.indptr, nbr.j, nbr.gx, nbr.gy, ps.m, u) / (rho0 * dt)      # Eq. 16
        b = b + src.value(t + dt)                                                        # Eq. 17
        p = solve(b)
        u[fluid] += dt * pressure_acceleration(nbr.indptr, nbr.j, nbr.gx, nbr.gy, ps.m, rho, p, fluid)[fluid]
        t += dt
        ts.append(t)
        pa.append(p[a_idx])
    ts, pa = np.array(ts), np.array(pa)
    sel = ts > 0.2
    period, amp = src.settings.period, src.settings.amplitude
    w = 2 * np.pi / period
    (_, s, c), *_ = np.linalg.lstsq(np.c_[np.ones(sel.sum()), np.sin(w * ts[sel]), np.cos(w * ts[sel])],
                                    pa[sel], rcond=None)
    out = {"free_surface": int(fs.sum()), "amplitude": float(np.hypot(s, c)),
           "phase": float(np.degrees(np.arctan2(c, s))),
           "design_amplitude": rho0 * depth ** 2 * amp * np.sin(np.pi * dt / period),
           "design_phase": 90.0 - np.degrees(np.pi * dt / period)}

    p_static = solve(np.ones(ps.n))             # L p = 1 on the PPE rows
    out["static_ratio"] = float(-p_static[a_idx] / (rho0 * depth ** 2 / 2))
    acc = np.zeros_like(ps.u)
    acc[fluid] = pressure_acceleration(nbr.indptr, nbr.j, nbr.gx, nbr.gy, ps.m, rho, p_static, fluid)[fluid]
    div = -density_rate(nbr.indptr, nbr.j, nbr.gx, nbr.gy, ps.m, acc) / rho0       # div of -(1/rho) grad p
    lap = np.zeros(ps.n)
    lap[rows] = -(A @ p_static[rows])           # Eq. 7: (1/rho) lap p
    ratio = np.full(ps.n, np.nan)
    ratio[rows] = -div[rows] / lap[rows]
    x, y, d0 = ps.x[:, 0], ps.x[:, 1], case.particle_dict.d0
    top = y[fluid].max()
    inner = (x > 3.5 * d0) & (x < x.max() - 3.5 * d0)
    solved = np.isfinite(ratio)
    regions = {
        "fluid, 3 rows or more from every boundary": fluid & inner & (y > 3.5 * d0) & (y < top - 3.5 * d0),
        "fluid, the 3 rows under the free surface": fluid & (y > top - 3.5 * d0),
        "fluid, the 3 rows over the bed": fluid & (y < 3.5 * d0),
        "fluid, the 3 columns by a side wall": fluid & ~inner & (y > 3.5 * d0) & (y < top - 3.5 * d0),
        "wall particles of the bed": (ps.kind == WALL) & (y < 0.5 * d0),
    }
    out["regions"] = {k: (int((m & solved).sum()), float(np.median(ratio[m & solved])))
                      for k, m in regions.items() if (m & solved).any()}
    out["rows"] = {int(round(r / d0)): float(np.median(ratio[fluid & inner & solved & (np.abs(y - r) < d0 / 4)]))
                   for r in np.unique(np.round(y[fluid & inner & solved] / d0) * d0)}
    return out


def print_response(r: dict) -> None:
    print(f"Frozen lattice, {r['free_surface']} free-surface particles (Eq. 9)")
    print(f"  amplitude at A {r['amplitude']:.0f} Pa against the design {r['design_amplitude']:.0f} Pa "
          f"({r['amplitude'] / r['design_amplitude'] - 1:+.1%}); phase {r['phase']:.1f} deg "
          f"against {r['design_phase']:.1f}")
    print(f"  static response at A to a uniform source: {r['static_ratio']:.4f} x rho h^2 / 2")
    print("  divergence of the Eq. 4 gradient / Eq. 7 Laplacian, static pressure (1 = exact projection):")
    for k, (n, med) in r["regions"].items():
        print(f"    {k:44s} {n:4d} particles, median {med:.3f}")
    print("    by fluid row (away from the side walls): " +
          "; ".join(f"{k} {v:.3f}" for k, v in r["rows"].items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("response", help="linear response of the discrete operators on the frozen lattice")
    ap.parse_args()
    print_response(response())


if __name__ == "__main__":
    main()
