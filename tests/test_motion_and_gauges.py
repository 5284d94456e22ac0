"""Moving walls (the piston wavemaker) and wave gauges."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import setup_ctx
from sphfoam.config.case import load_case
from sphfoam.io.probefile import read_probe_file
from sphfoam.io.state import read_state
from sphfoam.particles import FLUID, WALL
from sphfoam.runner import Log, run_case
from sphfoam.neighbours import find_neighbours
from sphfoam_plugins.function_objects.connected import bulk_maximum
from sphfoam_plugins.motions.piston_wavemaker import (PistonWavemaker, PistonWavemakerSettings,
                                                      piston_height_to_stroke, wavenumber)

G = 9.81


@pytest.mark.parametrize("T,h", [(1.7, 0.2), (1.0, 1.0), (5.0, 0.1)])
def test_wavenumber_satisfies_linear_dispersion(T, h):
    k = wavenumber(T, h, G)
    assert (2 * math.pi / T) ** 2 == pytest.approx(G * k * math.tanh(k * h), rel=1e-12)


def test_piston_transfer_function_limits():
    # shallow water: H/S -> kh (the displaced volume S h equals the crest volume H/k);
    # deep water: H/S -> 2 (Dean & Dalrymple 1991, Fig. 6.4)
    assert piston_height_to_stroke(0.01) == pytest.approx(0.01, rel=1e-3)
    assert piston_height_to_stroke(10.0) == pytest.approx(2.0, rel=1e-6)


def test_piston_transfer_function_between_the_limits():
    """Biesel's piston transfer function in its other form, H/S = 4 sinh^2 kh /
    (2 kh + sinh 2 kh) (Dean & Dalrymple 1991, ch. 6), and two values worked
    by hand: kh = 0.5 gives 0.49934, kh = 1 gives 0.98179."""
    for kh in (0.1, 0.3, 0.5, 0.554, 1.0, 1.5, 3.0):
        assert piston_height_to_stroke(kh) == pytest.approx(
            4 * np.sinh(kh) ** 2 / (2 * kh + np.sinh(2 * kh)), rel=1e-12)
    assert piston_height_to_stroke(0.5) == pytest.approx(0.49934, rel=1e-4)
    assert piston_height_to_stroke(1.0) == pytest.approx(0.98179, rel=1e-4)


def test_paddle_starts_from_rest_and_velocity_is_the_displacement_rate():
    s = PistonWavemakerSettings(waveHeight=0.047, period=1.7, depth=0.2, rampPeriods=1)
    mo = PistonWavemaker(s, setup_ctx())
    assert np.all(mo.displacement(0.0) == 0) and np.all(mo.velocity(0.0) == 0)
    eps = 1e-6
    for t in (0.3, 1.0, 1.7, 2.5):
        num = (mo.displacement(t + eps) - mo.displacement(t - eps)) / (2 * eps)
        assert np.allclose(mo.velocity(t), num, atol=1e-7)
    # after the ramp the stroke is S = H / (H/S)
    ts = np.linspace(2 * 1.7, 3 * 1.7, 2001)
    x = np.array([mo.displacement(t)[0] for t in ts])
    assert x.max() - x.min() == pytest.approx(0.047 / piston_height_to_stroke(mo.k * 0.2), rel=1e-4)


@pytest.mark.parametrize("spray", [5, 40])   # 40: more than the rejections before the one-pass test
def test_bulk_maximum_skips_spray_and_equals_counting_every_particle(spray):
    """The front and the gauges' surface: the highest value over the fluid
    particles with at least 3 fluid neighbours inside their support, as a brute
    force count over every pair gives it. Not the
    bulk: lone droplets above the water, a droplet ahead of it that touches
    only wall particles, and a loose cluster on top whose members have 3-6
    neighbours each within the search radius but outside the support (w = 0)."""
    d0, support, search = 0.01, 0.024, 0.03
    g = np.arange(0.0, 0.3, d0)
    X, Y = np.meshgrid(g, g[:10])
    eta = 0.05 + 0.02 * np.sin(2 * np.pi * X / 0.3)
    bulk_pts = np.c_[X[Y <= eta], Y[Y <= eta]]
    k = np.arange(spray)
    drops = np.c_[0.005 + 0.29 * k / spray, 0.2 + 0.05 * k]          # one per 5 cm: no neighbours
    ang = np.arange(6) * np.pi / 3                                      # a hexagon and its centre, 2.7 cm
    cluster = np.r_[[[0.15, 3.0]], np.c_[0.15 + 0.027 * np.cos(ang), 3.0 + 0.027 * np.sin(ang)]]
    walls = np.c_[np.full(10, 0.4), np.arange(10) * d0]
    beside = [[0.39, 0.05]]                                              # 1 cm off the wall
    x = np.vstack([bulk_pts, drops, cluster, walls, beside])
    kind = np.full(len(x), FLUID)
    kind[len(bulk_pts) + spray + 7:len(x) - 1] = WALL
    nbr = find_neighbours(x, search)
    nbr.w = np.where(nbr.r < support, 1.0, 0.0)
    fluid = kind == FLUID
    dist = np.hypot(x[:, None, 0] - x[None, :, 0], x[:, None, 1] - x[None, :, 1])
    count = ((dist < support) & fluid[None, :]).sum(axis=1) - fluid    # brute force, self excluded
    assert np.array_equal(nbr.count_within_support(fluid), count)
    assert count[-1] == 0 and nbr.count_within_support(kind == WALL)[-1] >= 3
    hexagon = slice(len(bulk_pts) + spray, len(bulk_pts) + spray + 7)
    assert (count[hexagon] == 0).all() and (np.diff(nbr.indptr)[hexagon] >= 3).all()   # 3-6 pairs, all w = 0
    in_bulk = (kind == FLUID) & (count >= 3)
    run = SimpleNamespace(ps=SimpleNamespace(x=x, kind=kind, n=len(x)),
                          report=SimpleNamespace(state=SimpleNamespace(nbr=nbr)))
    everyone = np.ones(len(x), bool)
    column = np.abs(x[:, 0] - 0.1) <= d0
    for values, keep in ((x[:, 0], everyone), (x[:, 1], everyone), (x[:, 1], column)):
        assert bulk_maximum(run, values, keep, 3) == values[in_bulk & keep].max()
    assert bulk_maximum(run, x[:, 0], everyone, 3) < 0.3     # not the droplet by the wall, nor the wall
    assert bulk_maximum(run, x[:, 1], everyone, 3) < 0.1     # not the spray or the cluster
    assert np.isnan(bulk_maximum(run, x[:, 1], np.abs(x[:, 0] - 0.39) <= d0 / 2, 3))   # only the droplet
    run.report = None            # before the first step: every fluid particle
    assert bulk_maximum(run, x[:, 1], everyone, 3) == x[kind == FLUID, 1].max()


FLUME = """FoamFile {{ version 2.0; format ascii; class dictionary; object particleDict; }}
d0 {d0};
fluid {{ water {{ type box; min (0 0); max ({L} {h}); }} }}
walls
{{
    flume {{ type polyline; points ((-0.1 0) ({L} 0) ({L} 0.4)); dummyLayers 2; dummySide right; }}
    paddle
    {{
        type polyline; points ((0 {foot}) (0 0.4)); dummyLayers 2; dummySide left;
        motion {{ type pistonWavemaker; waveHeight {H}; period {T}; depth {h}; rampPeriods 1; }}
    }}
}}
"""


def _flume(copy_case, d0, L, h, H, T, end, gauges):
    case = copy_case("flipThrough", dest="flume")
    (case / "system/particleDict").write_text(FLUME.format(d0=d0, L=L, h=h, H=H, T=T, foot=d0 / 2))
    cd = (case / "system/controlDict").read_text()
    import re
    cd = re.sub(r"endTime\s+[^;]+;", f"endTime {end};", cd)
    cd = re.sub(r"writeInterval\s+[^;]+;", f"writeInterval {end};", cd, count=1)
    cd = re.sub(r"maxDeltaT\s+[^;]+;", f"maxDeltaT {5e-4 * (d0 / 0.01) ** 0.5:g};", cd)
    start = cd.index("functions")
    cd = cd[:start] + ("functions { gauges { type waveGauges; locations (%s); stillWaterLevel %g; } }\n"
                       % (" ".join(map(str, gauges)), h))
    (case / "system/controlDict").write_text(cd)
    return case


def test_moving_paddle_follows_its_motion_and_fluid_stays_in_front(copy_case):
    case = _flume(copy_case, d0=0.02, L=0.6, h=0.2, H=0.047, T=1.7, end=0.5, gauges=[0.3])
    c = load_case(case)
    run = run_case(c, log=Log(quiet=True), progress=False)
    ps0, _, _ = read_state(case / "0/particles.vtu")
    ps, t, _ = read_state(case / "0.5/particles.vtu")
    paddle = ps.body == 0
    assert paddle.sum() > 0 and (ps0.body == 0).sum() == paddle.sum()
    order0, order = np.argsort(ps0.id[paddle]), np.argsort(ps.id[paddle])
    shift = ps.x[paddle][order] - ps0.x[ps0.body == 0][order0]
    assert np.allclose(shift, c.motions[0].displacement(t), atol=1e-12)
    assert np.allclose(ps.u[paddle], c.motions[0].velocity(t), atol=1e-12)
    x_paddle = ps.x[paddle & (ps.kind == WALL), 0].max()
    assert ps.x[ps.kind == FLUID, 0].min() > x_paddle
    assert run.t == pytest.approx(0.5)


def test_gauges_read_each_station_s_own_surface_above_the_still_water_level(copy_case):
    """Water 0.2 m deep over x < 0.3 m and 0.1 m deep beyond (a step), gauges
    over both parts and a still water level (0.15 m) that is neither depth: at
    t = 0 each station reads the top of its own column, found here by brute
    force over the built particles, minus the level (+0.05 and -0.05 m up to
    the lattice offset)."""
    from sphfoam.geometry import build_particles

    d0, swl = 0.02, 0.15
    case = _flume(copy_case, d0=d0, L=0.6, h=0.2, H=1e-9, T=1.7, end=0.002, gauges=[0.15, 0.45])
    pd = case / "system/particleDict"
    pd.write_text(pd.read_text().replace(
        "fluid { water { type box; min (0 0); max (0.6 0.2); } }",
        "fluid { deep { type box; min (0 0); max (0.3 0.2); } shallow { type box; min (0.3 0); max (0.6 0.1); } }"))
    cd = case / "system/controlDict"
    cd.write_text(cd.read_text().replace("stillWaterLevel 0.2;", f"stillWaterLevel {swl};"))
    c = load_case(case)
    ps = build_particles(c.particle_dict, c.setup.rho0, c.kernel)
    fluid = ps.kind == FLUID
    top = [ps.x[fluid & (np.abs(ps.x[:, 0] - xs) <= d0), 1].max() for xs in (0.15, 0.45)]
    assert top[0] - top[1] == pytest.approx(0.1, abs=1e-9)
    run_case(c, log=Log(quiet=True), progress=False)
    _, t, eta = read_probe_file(case / "postProcessing/gauges/0/eta")
    assert t[0] == 0.0
    assert eta[0] == pytest.approx(np.array(top) - swl, abs=1e-12)
    assert abs(eta[0, 0] - 0.05) <= d0 and abs(eta[0, 1] + 0.05) <= d0


def test_still_tank_gauge_reads_zero(copy_case):
    case = _flume(copy_case, d0=0.02, L=0.6, h=0.2, H=1e-9, T=1.7, end=0.2, gauges=[0.2, 0.4])
    run_case(load_case(case), log=Log(quiet=True), progress=False)
    _, t, eta = read_probe_file(case / "postProcessing/gauges/0/eta")
    assert eta[0].tolist() == [0.0, 0.0]
    assert np.abs(eta).max() < 0.5 * 0.02  # settles by less than half a particle


@pytest.mark.slow
def test_generated_wave_height_matches_first_order_wavemaker_theory(copy_case):
    """A flat 3 m flume at d0 = 10 mm (under 2 minutes on the AMD EPYC VM). Gauges 1.5 h0 and 3 h0
    from the paddle, beyond its evanescent modes; the wave height over one period
    from t = 1.5 T (the ramp is one period; the reflection from the far wall comes
    back after t = 4.3 s) is compared with the target H the stroke was set for. 15 %: the
    accuracy of linear wavemaker theory for a wave of this steepness (Ursell
    number about 30)."""
    h, H, T = 0.2, 0.047, 1.7
    case = _flume(copy_case, d0=0.01, L=3.0, h=h, H=H, T=T, end=2.5 * T, gauges=[1.5 * h, 3 * h])
    run_case(load_case(case), log=Log(quiet=True), progress=False)
    _, t, eta = read_probe_file(case / "postProcessing/gauges/0/eta")
    sel = (t > 1.5 * T) & (t <= 2.5 * T)
    measured = eta[sel].max(axis=0) - eta[sel].min(axis=0)
    print(f"wave height {measured} m against {H} m")
    assert np.all(np.abs(measured / H - 1) < 0.15), measured


def test_restart_continues_the_paddle_motion_exactly(copy_case):
    from sphfoam.post.variants import set_entry

    def flume(dest, end):
        case = _flume(copy_case, d0=0.02, L=0.6, h=0.2, H=0.047, T=1.7, end=end, gauges=[0.3])
        case = case.rename(case.parent / dest)
        set_entry(case / "system/controlDict", "writeInterval", "0.05")
        (case / "system/sphSolution").write_text("PPE { solver direct; }\n")
        return case

    full = flume("full", 0.1)
    run_case(load_case(full), log=Log(quiet=True), progress=False)
    part = flume("part", 0.05)
    run_case(load_case(part), log=Log(quiet=True), progress=False)
    set_entry(part / "system/controlDict", "endTime", "0.1")
    set_entry(part / "system/controlDict", "startFrom", "latestTime")
    run_case(load_case(part), log=Log(quiet=True), progress=False)
    a, _, sa = read_state(full / "0.1/particles.vtu")
    b, _, sb = read_state(part / "0.1/particles.vtu")
    assert sa == sb and np.array_equal(a.body, b.body) and (a.body == 0).any()
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u)


def test_wall_clearance_keeps_the_fluid_off_a_slope(copy_case):
    """Fluid lattice points near a wall that is off the lattice (the flume's 1:5
    slope) start compressed; wallClearanceByD0 0.8 keeps every fluid particle's
    initial density within 5 % of rho0 (0.5 d0 lets some start at 1.35 rho0)."""
    from sphfoam.geometry import build_particles
    from sphfoam.neighbours import attach_kernel, find_neighbours
    from sphfoam.operators.density import summation_density
    from sphfoam.post.variants import set_entry

    case = copy_case("flipThroughCoarse")
    peaks = {}
    for clearance in ("0.5", "0.8"):
        set_entry(case / "system/particleDict", "wallClearanceByD0", clearance)
        c = load_case(case)
        ps = build_particles(c.particle_dict, 1000.0, c.kernel)
        nb = attach_kernel(find_neighbours(ps.x, c.kernel.support), c.kernel)
        rho = summation_density(nb.indptr, nb.j, nb.w, ps.m, nb.w0)
        peaks[clearance] = rho[ps.kind == FLUID].max() / 1000.0
    assert peaks["0.8"] < 1.05 < peaks["0.5"]


def test_jitter_offsets_only_fluid_particles_within_bound_and_repeats_by_seed(copy_case):
    """jitterByD0 (ensemble members): fluid particles move by at most jitter d0
    per direction, walls stay, the same seed gives the same offsets and 0 keeps
    the lattice."""
    from sphfoam.geometry import build_particles
    from sphfoam.post.variants import set_entry

    case = copy_case("damBreakHu")
    set_entry(case / "system/particleDict", "d0", "0.01")
    c = load_case(case)
    base = build_particles(c.particle_dict, 1000.0, c.kernel)
    runs = {}
    for seed in ("1", "1", "2"):
        set_entry(case / "system/particleDict", "jitterByD0", "0.001")
        set_entry(case / "system/particleDict", "seed", seed)
        c = load_case(case)
        runs.setdefault(seed, []).append(build_particles(c.particle_dict, 1000.0, c.kernel).x)
    fluid = base.kind == FLUID
    assert np.allclose(np.round(base.x[fluid] / 0.01) * 0.01, base.x[fluid], rtol=0, atol=1e-12)
    off = runs["1"][0] - base.x
    assert np.all(off[~fluid] == 0.0)
    assert 0.0 < np.abs(off[fluid]).max() <= 0.001 * 0.01
    assert np.array_equal(runs["1"][0], runs["1"][1])
    assert not np.array_equal(runs["1"][0], runs["2"][0])


def test_flip_through_calibration_trial_moves_the_sensors_with_the_wall(tmp_path):
    import importlib.util

    from conftest import TUTORIALS

    spec = importlib.util.spec_from_file_location("flip_study", TUTORIALS / "flipThrough/study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    case = load_case(study.trial_case(1.75, 0.08, 0.01, tmp_path / "trial"))
    fos = {fo.name: fo.settings for fo in case.function_objects}
    assert {x for x, _ in fos["wallPressure"].probeLocations} == {1.75}
    assert {x for x, _ in fos["wallArray"].probeLocations} == {1.75}
    assert min(y for _, y in fos["wallArray"].probeLocations) == pytest.approx(0.13)   # 1 cm above the shelf
    assert max(fos["gauges"].locations) == pytest.approx(1.74)
    assert case.control.endTime == pytest.approx(3.4)                               # one-period ramp + 1 period
    assert case.particle_dict.walls["paddle"].motion["rampPeriods"] == 1
    walls = case.particle_dict.walls["flume"].points
    assert walls[-2] == pytest.approx((1.75, 0.12)) and walls[2] == pytest.approx((1.2, 0.12))
    ramped = load_case(study.trial_case(1.85, 0.07, 0.01, tmp_path / "ramped", ramp=2, end=5.1))
    assert ramped.control.endTime == 5.1
    assert ramped.particle_dict.walls["paddle"].motion["rampPeriods"] == 2
    assert ramped.extra_sources == []
    relaxed = load_case(study.trial_case(1.85, 0.07, 0.01, tmp_path / "relaxed", ramp=2, relax=0.001))
    assert [(s.type_name, s.settings.gamma) for s in relaxed.extra_sources] == [("densityRelaxation", 0.001)]
    milder = load_case(study.trial_case(2.1, 0.08, 0.01, tmp_path / "milder", ramp=2, slope=10))
    assert milder.particle_dict.walls["flume"].points[2] == pytest.approx((1.8, 0.12))   # 1:10 from x = 0.6 m
    with pytest.raises(ValueError, match="behind the wall"):
        study.trial_case(1.75, 0.07, 0.01, tmp_path / "bad", slope=10)
    sloped = load_case(study.trial_case(1.8, 0.08, 0.01, tmp_path / "sloped", slope=10, on_slope=True))
    flume = sloped.particle_dict.walls["flume"].points
    assert flume[2] == pytest.approx((1.8, 0.12)) and flume[3] == pytest.approx((1.8, 0.12))  # no shelf
    assert min(y for _, y in {fo.name: fo.settings for fo in sloped.function_objects}["wallArray"].probeLocations) \
        == pytest.approx(0.13)
    with pytest.raises(ValueError, match="not at the wall"):
        study.trial_case(1.7, 0.08, 0.01, tmp_path / "bad2", slope=10, on_slope=True)


def test_flip_through_incident_trial_moves_the_wall_but_not_the_gauges(tmp_path):
    """``study.py incident``: the wall stands 1.65 m further on, the gauges stay
    where a wall at 1.85 m has them, and ``wave_near_wall`` measures H_F, the
    trough and the mean level at the design wall's gauges."""
    import importlib.util

    from conftest import TUTORIALS
    from sphfoam.io.probefile import ProbeFileWriter

    spec = importlib.util.spec_from_file_location("flip_study", TUTORIALS / "flipThrough/study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    dst = study.trial_case(1.85, 0.07, 0.01, tmp_path / "far", ramp=2, end=5.1, far_wall=3.5)
    case = load_case(dst)
    fos = {fo.name: fo.settings for fo in case.function_objects}
    assert {x for x, _ in fos["wallPressure"].probeLocations} == {3.5}
    assert {x for x, _ in fos["wallArray"].probeLocations} == {3.5}
    assert min(y for _, y in fos["wallArray"].probeLocations) == pytest.approx(0.14)   # 1 cm above the shelf
    assert fos["gauges"].locations[3:] == pytest.approx([1.55, 1.7, 1.75, 1.8, 1.84, 2.2, 2.6, 3.0])
    flume = case.particle_dict.walls["flume"].points
    assert flume[-2] == pytest.approx((3.5, 0.13)) and flume[2] == pytest.approx((1.25, 0.13))
    assert study.design_wall_x(dst) == 1.85 and study.wall_x(dst) == 3.5
    assert study.flume(dst) == {"d0": 0.01, "method": "CISPH-HS", "shelf": 0.07, "slope": 5.0, "wall": 3.5}
    with pytest.raises(ValueError, match="at least 1.2 m"):
        study.trial_case(1.85, 0.07, 0.01, tmp_path / "near", far_wall=2.5)
    # a synthetic record: the level 5 mm down; at 4.6 s a trough of 30 mm below
    # the initial level 1 cm before the wall, at 4.9 s a crest of 40 mm at every
    # gauge; a higher crest before the last second (2.5 s) does not count
    locs = np.c_[fos["gauges"].locations, np.full(len(fos["gauges"].locations), 0.2)]
    w = ProbeFileWriter(dst / "postProcessing/gauges/0/eta", locs)
    for t in np.arange(0.0, 5.1, 0.01):
        eta = np.full(len(locs), -0.005)
        if abs(t - 4.6) < 0.005:
            eta[7] = -0.03
        if abs(t - 4.9) < 0.005:
            eta[:] = 0.04
            eta[8:] = 0.2                   # beyond the design wall: not counted
        if abs(t - 2.5) < 0.005:
            eta[:] = 0.09
        w.write(t, eta)
    w.close()
    m = study.wave_near_wall(dst)
    assert m["t_c"] == pytest.approx(4.9)
    assert m["H_F"] == pytest.approx(0.045)      # 40 mm crest on the -5 mm level, gauges 5-15 cm off
    assert m["trough"] == pytest.approx(0.03)
    assert m["level"] == pytest.approx(-0.005)
    assert m["h_d"] == pytest.approx(0.025)
    w = ProbeFileWriter(dst / "postProcessing/gauges/0/eta", locs)   # a run stopped at 4.5 s
    for t in np.arange(0.0, 4.5, 0.01):
        w.write(t, np.zeros(len(locs)))
    w.close()
    assert study.wave_near_wall(dst) is None
    # incident_report finds each incident run's twin by its folder name
    for args in (("CISPH-HS", 0.005, 1.85, 0.09, 2, 5.0), ("ISPH", 0.01, 2.1, 0.075, 1, 10.0)):
        name = study.incident_name(*args, far_wall=3.25)
        assert name.endswith("_farwall3.25")
        assert study.incident_twin(name) == study.trial_name(*args[:5], slope=args[5])
    # the up-rush gauge 1 cm before the wall: the far wall at 3.5 m has none
    with pytest.raises(ValueError, match="no wave gauge within 2 mm of x = 3.49 m"):
        study.jet_time(dst)


def test_flip_through_study_sees_no_impact_in_a_run_shortened_below_its_ramp(tmp_path):
    """A trial shortened with --end (a quick look) has only still water or the
    ramp's first waves in its last second: the reports must not measure an
    "impact" there (they did, and overwrote committed rows)."""
    import importlib.util

    from conftest import TUTORIALS

    spec = importlib.util.spec_from_file_location("flip_study", TUTORIALS / "flipThrough/study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    full = study.trial_case(1.75, 0.08, 0.01, tmp_path / "full")            # endTime 3.4 s: ramp 1.7 s + 1 period
    short = study.trial_case(1.75, 0.08, 0.01, tmp_path / "short", end=0.5)
    assert study.long_enough(full) and not study.long_enough(short)
    assert not study.reached_impact(short)            # decided before any output is read
