"""Dam break after Hu & Kashiwagi (2004), CISPH-HS-ASA at d0 = 4 mm (issue 3),
and the surge front of a Martin & Moyce (1952) column (default suite, 20 s).

Slow (about 6 minutes on 2 cores for the single run, 10 more for the ensemble):
``pytest -m slow``. Tolerances are the issue's, set against the experiment (mean
of 8 runs): first peak 1576.9 Pa at 0.348 s, second peak 1192.3 Pa at 0.750 s.
The experiment's mean is matched by the mean trace of 8 runs whose fluid
particles start up to 4 um apart (a single run's peak is mostly a noise maximum:
tutorials/damBreakHu/README.md)."""
import numpy as np
import pytest

from sphfoam.config.case import load_case
from sphfoam.io.probefile import read_probe_file
from sphfoam.post.signals import ensemble_traces, false_zeros, peak
from sphfoam.runner import Log, run_case


@pytest.fixture(scope="module")
def dam_break(tmp_path_factory):
    from conftest import run_tutorial

    case = run_tutorial("damBreakHu", tmp_path_factory.mktemp("db") / "damBreakHu")
    _, t, p = read_probe_file(case / "postProcessing/pressureA/0/p")
    _, _, wet = read_probe_file(case / "postProcessing/pressureA/0/fluidNeighbours")
    return t, p[:, 0], wet[:, 0]


PEAKS = pytest.mark.parametrize("window,t_exp,p_exp,dt_tol", [((0.25, 0.5), 0.348, 1576.9, 0.015),
                                                              ((0.55, 0.95), 0.750, 1192.3, 0.03)],
                                ids=["first_peak", "second_peak"])


@pytest.fixture(scope="module")
def dam_break_ensemble(tmp_path_factory):
    """The mean trace at A of 8 members: the shipped case with jitterByD0 0.001,
    seeds 1-8, two serial runs at a time (``study.py ensemble``'s members)."""
    from conftest import copy_tutorial
    from sphfoam.post.variants import run_members, run_variant

    base = tmp_path_factory.mktemp("dbe")
    src = copy_tutorial("damBreakHu", base / "damBreakHu")

    def member(seed):
        dst = base / f"seed{seed}"
        info = run_variant(src, dst, {"system/particleDict": {"jitterByD0": "0.001", "seed": str(seed)}})
        assert info["rc"] == 0, f"member {seed}: {info['failure']}"
        _, t, p = read_probe_file(dst / "postProcessing/pressureA/0/p")
        return t, p[:, 0]

    traces = run_members(member, range(1, 9), jobs=2)   # each `sphfoam run` is serial by default
    grid, on_grid = ensemble_traces(traces)
    return grid, on_grid.mean(axis=0)


@pytest.mark.slow
@PEAKS
def test_ensemble_mean_peak(dam_break_ensemble, window, t_exp, p_exp, dt_tol):
    t, p = dam_break_ensemble
    tp, pp = peak(t, p, *window)
    print(f"mean of 8 members: peak {pp:.0f} Pa at {tp:.3f} s (experiment {p_exp} Pa at {t_exp} s)")
    assert abs(tp - t_exp) <= dt_tol
    assert abs(pp / p_exp - 1) <= 0.15


@pytest.mark.slow
@PEAKS
def test_peak(dam_break, window, t_exp, p_exp, dt_tol):
    t, p, _ = dam_break
    tp, pp = peak(t, p, *window)
    print(f"peak {pp:.0f} Pa at {tp:.3f} s (experiment {p_exp} Pa at {t_exp} s)")
    assert abs(tp - t_exp) <= dt_tol
    assert abs(pp / p_exp - 1) <= 0.15


@pytest.mark.slow
def test_asa_has_no_false_zeros(dam_break):
    t, p, wet = dam_break
    assert false_zeros(p, wet) == 0


@pytest.mark.slow
@pytest.mark.parametrize("d0", [0.006, 0.005, 0.004])
def test_asa_with_the_fluid_neighbours_wall_test_has_no_false_zeros_while_covered(copy_case, d0):
    """``freeSurface { type asa; wallTest fluidNeighbours; }`` (not in the paper):
    no p = 0 sample at A (y = 0.01, 0.02, 0.03 m) while the sensor has as many
    fluid neighbours as a wall particle under the still column (about 2 minutes
    at 4 mm on one core)."""
    import importlib.util

    from conftest import TUTORIALS
    from sphfoam.post.variants import scheme_variant, set_entry

    spec = importlib.util.spec_from_file_location("dam_break_study", TUTORIALS / "damBreakHu/study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    case = copy_case("damBreakHu")
    set_entry(case / "system/particleDict", "d0", f"{d0:g}")
    _, _, append = scheme_variant("CISPH-HS-ASA", {"wallTest": "fluidNeighbours"})
    sch = case / "system/sphSchemes"
    sch.write_text(sch.read_text() + "\n" + append["system/sphSchemes"] + "\n")
    loaded = load_case(case)
    assert loaded.free_surface.settings.wallTest == "fluidNeighbours"
    run_case(loaded, log=Log(quiet=True), progress=False)
    covered = study.fully_covered(case)   # the fluid-neighbour count under the still column
    _, t, p = read_probe_file(case / "postProcessing/pressureA/0/p")
    _, _, wet = read_probe_file(case / "postProcessing/pressureA/0/fluidNeighbours")
    assert t[-1] > 0.999                    # ran to the end
    counts = [false_zeros(p[:, k], wet[:, k], covered) for k in range(3)]
    submerged = [false_zeros(p[:, k], wet[:, k]) for k in range(3)]
    print(f"d0 = {d0}: false zeros fully covered (>= {covered}) {counts}, submerged (>= 5) {submerged}")
    assert counts == [0, 0, 0]


MM_A = 2.25 * 0.0254


def test_surge_front_against_martin_moyce(copy_case):
    """The damBreakHu case with a Martin & Moyce column (a = 2.25 in, height 2a),
    d0 = a/20, to T = t sqrt(2g/a) = 5. Band: the front may lag the experiment by
    no more than its two column sizes differ (8 %), and lead it by no more than
    Koshizuka & Oka's (1996) MPS led their experiment (up to 22 % at T < 3; the
    experiments' gate release delays the front)."""
    from conftest import TUTORIALS
    from sphfoam.post.variants import set_entry

    case = copy_case("damBreakHu", dest="mm")
    t_end = 5.0 / np.sqrt(2 * 9.81 / MM_A)
    for key, value in (("d0", MM_A / 20), ("columnWidth", MM_A), ("columnHeight", 2 * MM_A), ("tankLength", 0.5)):
        set_entry(case / "system/particleDict", key, f"{value:.6g}")
    for key in ("endTime", "writeInterval"):
        set_entry(case / "system/controlDict", key, f"{t_end:.6g}")
    set_entry(case / "system/controlDict", "probeLocations", "((0.5 0.01 0))")   # sensor A on the moved wall
    set_entry(case / "system/controlDict", "locations", "(0.496 0.3)")           # the wallLevel gauges in the tank
    run_case(load_case(case), log=Log(quiet=True), progress=False)
    _, t, ext = read_probe_file(case / "postProcessing/front/0/extent")
    exp = np.loadtxt(TUTORIALS / "damBreakHu/data/martin_moyce_1952_a2.25in.csv", delimiter=",", skiprows=1)
    exp = exp[exp[:, 0] <= 5.0]
    Z = np.interp(exp[:, 0], t * np.sqrt(2 * 9.81 / MM_A), ext[:, 0] / MM_A)
    rel = Z / exp[:, 1] - 1
    print("front against Martin & Moyce:", np.round(100 * rel, 1), "%")
    assert np.all(rel > -0.08) and np.all(rel < 0.22)
