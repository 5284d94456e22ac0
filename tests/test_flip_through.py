"""Flip-through after Hattori et al. (1994), CISPH-HS at d0 = 5 mm (issue 4).

Slow (5.4 minutes on 2 cores with the PPE solved by twoLevelBiCGStab, thirteenth session; 12.6
with pcg on 2 idle cores, eighth session): ``pytest -m slow``. Targets are the
issue's: the CISPH-HS peak p* = p / (rho g H_F) at P3 within 20 % of the
experiment's 9.30, the largest wall pressure near the still water level, and no
false zero pressure at P1-P4 with a higher-order-source method."""
import numpy as np
import pytest

from sphfoam.io.probefile import read_probe_file
from sphfoam.post.signals import false_zeros, false_zeros_under_water

RHO_G_H_F = 1000 * 9.81 * 0.069
T_UNIT = 0.069 / 1500.0
SWL = 0.2


@pytest.fixture(scope="module")
def flip_through(tmp_path_factory):
    from conftest import run_tutorial

    case = run_tutorial("flipThrough", tmp_path_factory.mktemp("ft") / "flipThrough")
    out = {}
    for name in ("wallPressure", "wallArray"):
        locs, t, p = read_probe_file(case / f"postProcessing/{name}/0/p")
        _, _, wet = read_probe_file(case / f"postProcessing/{name}/0/fluidNeighbours")
        out[name] = (locs, t, p, wet)
    out["gauges"] = read_probe_file(case / "postProcessing/gauges/0/eta")
    return out


@pytest.mark.slow
def test_cisph_hs_peak_at_p3(flip_through):
    _, t, p, _ = flip_through["wallPressure"]
    peak = p[:, 2].max() / RHO_G_H_F
    print(f"P3 peak p* = {peak:.2f} (experiment 9.30, paper CISPH-HS 10.85)")
    assert abs(peak / 9.30 - 1) <= 0.20


@pytest.mark.slow
def test_largest_wall_pressure_at_p3_near_still_water_level(flip_through):
    """The paper's peak on the wall is at P3, near still water (p*_M3 = p*_p,
    Khayyer et al. 2009 §6): the largest of P1-P4 is P3's, and the wall array's
    (every 1 cm) is within half the sensors' 2 cm spacing of SWL (y = 0.19-0.21
    m), no nearer P2 or P4 than P3. (Until 2026-12-14 this test allowed 2 cm,
    from P2 to P4, which admitted the shipped run's largest at P4.)"""
    _, _, pw, _ = flip_through["wallPressure"]
    peaks = pw.max(axis=0) / RHO_G_H_F
    locs, t, p, _ = flip_through["wallArray"]
    y = locs[np.argmax(p.max(axis=0)), 1]
    print(f"P1-P4 peaks p* {np.round(peaks, 2)}; largest wall pressure at y = {y:.3f} m (SWL {SWL} m)")
    assert np.argmax(peaks) == 2
    assert abs(y - SWL) <= 0.01 + 1e-12


@pytest.mark.slow
def test_no_false_zeros_at_p1_to_p4_with_the_shipped_wall_test(flip_through):
    """No p = 0 at P1-P4 while the sensor has at least 5 fluid neighbours, over
    the report's window t* = -1800 ... 2200 (t* = 200 at the P3 peak). The
    shipped case tests wall particles by their fluid neighbours
    (``freeSurface { wallTest fluidNeighbours; }``, not in the paper): the
    paper's claim for CISPH-HS with Eq. 9 on wall particles too is not what
    this tests; with that, the eighth session's three runs had 6, 8 and 27
    false zeros under water (tutorials/flipThrough/README.md)."""
    _, t, p, wet = flip_through["wallPressure"]
    t200 = t[np.argmax(p[:, 2])]
    window = np.abs((t - t200) / T_UNIT) < 2000
    assert [false_zeros(p[window, k], wet[window, k]) for k in range(4)] == [0, 0, 0, 0]


@pytest.mark.slow
def test_no_false_zeros_under_water_at_p1_to_p4(flip_through):
    """The paper's false zero: a sensor marked free surface inside the water.
    Here: p = 0 while the surface 1 cm before the wall stands at least the kernel
    support (2h = 1.2 cm) above the sensor. (This measure was added after the
    test above had failed on zeros taken with the surface at the sensor.)"""
    locs, t, p, _ = flip_through["wallPressure"]
    gl, tg, eta = flip_through["gauges"]
    k = int(np.argmin(np.abs(gl[:, 0] - (locs[0, 0] - 0.01))))
    assert abs(gl[k, 0] - (locs[0, 0] - 0.01)) < 1e-9
    surface = np.interp(t, tg, SWL + eta[:, k])
    t200 = t[np.argmax(p[:, 2])]
    window = np.abs((t - t200) / T_UNIT) < 2000
    assert [false_zeros_under_water(p[window, k], locs[k, 1], surface[window], 2 * 1.2 * 0.005)
            for k in range(4)] == [0, 0, 0, 0]
