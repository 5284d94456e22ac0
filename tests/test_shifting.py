"""Particle shifting (plugins/shifting, not in the paper): Fickian shifting moves a
misplaced particle back towards its lattice site, finds the free surface by the
divergence of position and leaves it alone (but not a false Eq. 9 flag inside
the fluid), is capped, and costs nothing when a case does not select it."""
import numpy as np
import pytest

from sphfoam.interfaces import StepState
from sphfoam.neighbours import attach_kernel, find_neighbours
from sphfoam_plugins.kernels.cubic_spline import CubicSpline
from sphfoam_plugins.shifting.fickian import FickianShifting

from conftest import lattice, setup_ctx

D0, RHO0, N = 0.01, 1000.0, 15
CENTRE = 7 * N + 7


def _shift(x, surface=None, speed=1.0, dt=1e-3, **settings):
    k = CubicSpline(CubicSpline.Settings(), setup_ctx(D0))
    nbr = attach_kernel(find_neighbours(x, k.support), k)
    n = len(x)
    u = np.tile([0.6 * speed, 0.8 * speed], (n, 1))   # |u| = speed, along neither axis
    st = StepState(t=0, dt=dt, x=x, x_star=x, u=u, u_star=u, rho=np.full(n, RHO0), rho_star=np.full(n, RHO0),
                   m=np.full(n, RHO0 * D0 ** 2), kind=np.zeros(n, np.int64), nbr=nbr, rho0=RHO0, d0=D0, h=1.2 * D0)
    shifter = FickianShifting(FickianShifting.Settings(**settings), setup_ctx(D0))
    return shifter.displacement(st, np.zeros(n, bool) if surface is None else surface)


def test_a_displaced_particle_is_shifted_back_towards_its_site():
    x = lattice(N, D0)
    x[CENTRE] += (0.2 * D0, 0.1 * D0)
    dr = _shift(x)
    back = -np.array([0.2, 0.1]) / np.hypot(0.2, 0.1)
    assert dr[CENTRE] @ back > 0.9 * np.linalg.norm(dr[CENTRE])    # pointing back to the site
    assert 0 < np.linalg.norm(dr[CENTRE]) < 0.2 * D0              # without overshooting it
    far = 7 * N + 3          # 4 d0 from the displaced one and 3 d0 from the block's edge: shifted,
    assert np.linalg.norm(dr[far]) < 1e-12 * D0                  # but a regular lattice stays put


def test_the_shift_is_a_h_u_dt_grad_c_and_is_capped():
    from sphfoam_plugins.shifting.fickian import concentration_gradient

    x = lattice(N, D0)
    x[CENTRE] += (0.3 * D0, 0.2 * D0)
    k = CubicSpline(CubicSpline.Settings(), setup_ctx(D0))
    nbr = attach_kernel(find_neighbours(x, k.support), k)
    grad_c, _ = concentration_gradient(nbr.indptr, nbr.j, nbr.dx, nbr.dy, nbr.gx, nbr.gy,
                                       np.full(len(x), RHO0 * D0 ** 2), RHO0)
    dr = _shift(x, speed=0.5, dt=1e-3)[CENTRE]
    assert dr == pytest.approx(-2.0 * 1.2 * D0 * 0.5 * 1e-3 * grad_c[CENTRE], rel=1e-12)   # A = 2, h = 1.2 d0
    capped = _shift(x, speed=100.0, maxShiftByD0=0.05)[CENTRE]
    assert np.linalg.norm(capped) == pytest.approx(0.05 * D0, rel=1e-12)
    assert capped / np.linalg.norm(capped) == pytest.approx(dr / np.linalg.norm(dr), rel=1e-9)   # scaled, not clipped
    assert np.linalg.norm(_shift(x, speed=0.0)[CENTRE]) == 0.0      # still water is not shifted


def test_divergence_of_position_finds_the_free_surface():
    from sphfoam_plugins.shifting.fickian import concentration_gradient

    x = lattice(N, D0)
    k = CubicSpline(CubicSpline.Settings(), setup_ctx(D0))
    nbr = attach_kernel(find_neighbours(x, k.support), k)
    grad_c, div_r = concentration_gradient(nbr.indptr, nbr.j, nbr.dx, nbr.dy, nbr.gx, nbr.gy,
                                           np.full(len(x), RHO0 * D0 ** 2), RHO0)
    assert div_r[CENTRE] == pytest.approx(2.0, abs=0.02)          # a full 2D support
    top_middle = (N - 1) * N + 7
    assert 1.0 < div_r[top_middle] < 1.5                           # a flat free surface (1.28 here)
    assert div_r[N * N - 1] < 1.0                                  # a corner of the block (0.79)
    assert np.linalg.norm(grad_c[CENTRE]) < 1e-9 / D0
    assert grad_c[top_middle, 1] < 0                               # C falls towards the surface


def test_the_surface_band_is_not_shifted_and_false_flags_inside_are():
    x = lattice(N, D0, jitter=0.1, seed=3)
    flags = np.zeros(len(x), bool)
    flags[CENTRE] = True              # a false Eq. 9 free-surface particle in the bulk
    dr = _shift(x, flags)
    edge = 0.5 * D0                   # the outer rows of the block (jitter 0.1 d0): surface particles by div r
    on_edge = (x.min(axis=1) < edge) | (x.max(axis=1) > (N - 1) * D0 - edge)
    band = np.array([np.any(on_edge & (np.hypot(*(x - xi).T) < 2.4 * D0)) for xi in x])
    assert np.all(dr[band] == 0.0)                                # the surface and its support: untouched
    inner = (x.min(axis=1) > 3.5 * D0) & (x.max(axis=1) < (N - 4.5) * D0)
    assert inner[CENTRE] and np.all(np.linalg.norm(dr[inner], axis=1) > 0)   # the jittered bulk is shifted


def _unusable(*args, **kwargs):
    raise AssertionError("a shifting kernel ran with no particleShifting selected")


def test_no_shifting_is_the_default_and_costs_nothing(copy_case):
    from sphfoam.config.case import load_case
    from sphfoam.runner import scheme_from_case

    import sphfoam_plugins.shifting.fickian as fickian
    from sphfoam.geometry import build_particles
    from sphfoam.projection import advance

    case = copy_case("hydrostatic")
    c = load_case(case)
    scheme = scheme_from_case(c)
    assert scheme.shifting is None
    # advance() skips the pass: a step runs with the shifting kernels made unusable
    ps = build_particles(c.particle_dict, c.setup.rho0, c.kernel)
    with pytest.MonkeyPatch.context() as mp:
        for name in ("concentration_gradient", "fickian_displacement"):
            mp.setattr(fickian, name, _unusable)
        mp.setattr(fickian.FickianShifting, "displacement", _unusable)
        advance(ps, 0.0, scheme, dt_cap=1e-3)
    assert np.isfinite(ps.x).all()
    sch = case / "system/sphSchemes"
    sch.write_text(sch.read_text() + "\nparticleShifting { type fickian; A 3; }\n")
    shifting = scheme_from_case(load_case(case)).shifting
    assert isinstance(shifting, FickianShifting) and shifting.settings.A == 3


def test_the_step_adds_the_shift_to_the_fluid_only(copy_case):
    """30 steps of a coarse dam break (d0 = 1 cm) with and without shifting, at
    one fixed dt: only fluid particles differ, by a small fraction of d0."""
    from sphfoam.config.case import load_case
    from sphfoam.geometry import build_particles
    from sphfoam.particles import FLUID
    from sphfoam.projection import advance
    from sphfoam.runner import scheme_from_case

    case = copy_case("damBreakHu", {"system/particleDict": [("d0      0.004;", "d0      0.01;")]})
    sch = case / "system/sphSchemes"
    plain = load_case(case)
    sch.write_text(sch.read_text() + "\nparticleShifting { type fickian; }\n")
    shifted = load_case(case)
    runs = []
    for c in (plain, shifted):
        ps = build_particles(c.particle_dict, c.setup.rho0, c.kernel)
        scheme = scheme_from_case(c)
        t = 0.0
        for _ in range(30):
            t += advance(ps, t, scheme, dt_cap=1e-3, fixed_dt=5e-4).dt
        runs.append(ps)
    moved = np.linalg.norm(runs[1].x - runs[0].x, axis=1)
    fluid = runs[0].kind == FLUID
    assert np.all(moved[~fluid] == 0.0)
    print(f"largest difference {moved[fluid].max() / 0.01:.4f} d0")
    assert 0.0 < moved[fluid].max() < 0.3 * 0.01
