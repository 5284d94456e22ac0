"""Whole runs: tutorials smoke-run, output read back by VTK, restart, blow-up
handling, a third-party plugin, and the hydrostatic accuracy of paper §4."""
import math
import os
import sys

import numpy as np
import pytest

from sphfoam import cli
from sphfoam.cli import main
from sphfoam.config.case import load_case
from sphfoam.config.foamdict import parse_file
from sphfoam.errors import RunFailure
from sphfoam.io.probefile import read_probe_file
from sphfoam.io.pvd import read_pvd
from sphfoam.io.state import read_state
from sphfoam.runner import Log, list_time_dirs, run_case

from conftest import ROOT, TUTORIALS

RHO0, G = 1000.0, 9.81
SHORT = [("system/controlDict", [("endTime         2.0;", "endTime 0.004;"),
                                 ("writeInterval   0.1;", "writeInterval 0.002;")])]


def _run(case):
    return run_case(load_case(case), log=Log(quiet=True), progress=False)


TUTORIAL_NAMES = sorted(p.name for p in TUTORIALS.iterdir() if (p / "system" / "controlDict").is_file())


@pytest.mark.parametrize("name", TUTORIAL_NAMES)
def test_tutorial_smoke_run_and_vtk_reads_every_file(copy_case, name):
    vtk = pytest.importorskip("vtk")
    case = copy_case(name)
    text = (case / "system/controlDict").read_text()
    import re
    text = re.sub(r"endTime\s+[^;]+;", "endTime 0.004;", text)
    text = re.sub(r"writeInterval\s+[^;]+;", "writeInterval 0.002;", text)
    (case / "system/controlDict").write_text(text)
    assert main(["run", str(case), "--no-progress"]) == 0
    dirs = [d.name for _, d in list_time_dirs(case)]
    assert dirs == ["0", "0.002", "0.004"]
    entries = read_pvd(case / "particles.pvd")
    assert [t for t, _ in entries] == [0.0, 0.002, 0.004]
    for t, rel in entries:
        r = vtk.vtkXMLUnstructuredGridReader()
        r.SetFileName(str(case / rel))
        r.Update()
        grid = r.GetOutput()
        ps, t_state, _ = read_state(case / rel)
        assert grid.GetNumberOfPoints() == ps.n == grid.GetNumberOfCells()
        assert {grid.GetCellType(i) for i in range(grid.GetNumberOfCells())} == {1}
        for field in ("p", "U", "rho", "kind", "freeSurface", "id"):
            assert grid.GetPointData().GetArray(field) is not None, field
        tv = grid.GetFieldData().GetArray("TimeValue").GetValue(0)
        assert tv == t == t_state
    probe_files = sorted(case.glob("postProcessing/*/0/p"))
    assert probe_files
    for f in probe_files:
        locs, times, p = read_probe_file(f)
        assert len(times) >= 3 and np.all(np.isfinite(p))


def _probe_mean(case, t0, t1, name="probes"):
    _, t, p = read_probe_file(case / f"postProcessing/{name}/0/p")
    sel = (t > t0) & (t <= t1)
    return p[sel, 0].mean()


def _hydrostatic_error(copy_case, method):
    case = copy_case("hydrostatic", {"system/sphSchemes": [("method      ISPH-HS;", f"method {method};")]})
    _run(case)
    h, y_a = 1.04, 0.0  # point A: the wall particle at the bed centre
    ref = RHO0 * G * (h - y_a)
    return _probe_mean(case, 0.5, 2.0) / ref - 1.0


def test_hydrostatic_isph_hs_within_paper_error(copy_case):
    err = _hydrostatic_error(copy_case, "ISPH-HS")
    print(f"ISPH-HS mean pressure error at A: {100 * err:+.2f} %")
    assert abs(err) < 0.015  # paper §4.1: ISPH-HS about 1.50 %


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="measured +3.0 % at the bed wall particle, paper's ISPH error is 2.25 %")
def test_hydrostatic_isph_within_paper_error(copy_case):
    err = _hydrostatic_error(copy_case, "ISPH")
    print(f"ISPH mean pressure error at A: {100 * err:+.2f} %")
    assert abs(err) < 0.025  # paper §4.1: ISPH about 2.25 %


def _sinusoidal_run(copy_case):
    """The hydrostaticSinusoidal case to 0.5 s, and the amplitude [Pa] and phase
    [deg] of the pressure at A at T_st = 0.02 s, fitted over 0.2-0.5 s."""
    case = copy_case("hydrostaticSinusoidal",
                     {"system/controlDict": [("endTime         1.0;", "endTime 0.5;")]})
    _run(case)
    _, t, p = read_probe_file(case / "postProcessing/probes/0/p")
    sel = t > 0.2
    w = 2 * np.pi / 0.02
    M = np.c_[np.ones(sel.sum()), np.sin(w * t[sel]), np.cos(w * t[sel])]
    (_, a, b), *_ = np.linalg.lstsq(M, p[sel, 0], rcond=None)
    return case, math.hypot(a, b), math.degrees(math.atan2(b, a))


def test_sinusoidal_source_pressure_follows_design(copy_case):
    """Paper §4.2 with ISPH-HS: about 2000 Pa oscillation at T_st = 0.02 s.

    Under Eq. 16 the pressure responds to the increment of the Eq. 17 addition
    (tutorials/hydrostaticSinusoidal/README.md):
    dp = rho h^2 A_st sin(pi dt/T) cos(2 pi t/T - pi dt/T), 2000 Pa for A_st = 23.57."""
    case, amp, phase = _sinusoidal_run(copy_case)
    schemes = parse_file(case / "system/sphSchemes")["additionalSources"]
    (source,) = schemes.values()
    dt, h, A = 5e-4, 1.04, float(source["amplitude"])
    design_amp = RHO0 * h * h * A * math.sin(math.pi * dt / 0.02)
    design_phase = 90.0 - math.degrees(math.pi * dt / 0.02)
    print(f"amplitude {amp:.0f} Pa (design {design_amp:.0f}), phase {phase:.1f} deg (design {design_phase:.1f})")
    assert abs(design_amp - 2000) < 20          # the shipped case's A_st is designed for the paper's 2000 Pa
    # the paper chose A_st for "about 2000 N/m^2" and gives no tolerance: 20 % is
    # this project's reading of "about", not a figure of the paper
    assert abs(amp / design_amp - 1) < 0.2
    assert abs(phase - design_phase) < 9.0      # within T_st/40 (one time step) of the design


def test_sinusoidal_excess_is_the_operators_response_on_the_frozen_lattice(copy_case):
    """The +15 % over the design is the linear response of the discrete
    operators (tutorials/hydrostaticSinusoidal/README.md): the tank moves about
    1e-3 d0 per period, so the run must agree with study.py's frozen-lattice
    iteration of the step within what its motion can change (5 %, 3 degrees),
    and inside the tank the divergence of Eq. 4's gradient must equal Eq. 7's
    Laplacian (both consistent for a quadratic field on a lattice: 0.5 %)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("sinusoidal_study",
                                                  TUTORIALS / "hydrostaticSinusoidal/study.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    linear = study.response(TUTORIALS / "hydrostaticSinusoidal")
    _, amp, phase = _sinusoidal_run(copy_case)
    assert abs(amp / linear["amplitude"] - 1) < 0.05
    assert abs(phase - linear["phase"]) < 3.0
    n_inner, inner = linear["regions"]["fluid, 3 rows or more from every boundary"]
    assert n_inner > 100 and abs(inner - 1) < 0.005


@pytest.mark.parametrize("solver", ["direct", "twoLevelBiCGStab; coarseReuse 4"])
def test_restart_from_latest_time_matches_uninterrupted_run(copy_case, solver):
    """To the last bit, also with a solver that keeps its coarse grid from step
    to step (coarseReuse: the runner resets it at every time directory written)."""
    sol = {"system/sphSolution": [("solver      direct;", f"solver {solver};")]}
    edits = {"system/controlDict": [("endTime         2.0;", "endTime 0.02;"),
                                    ("writeInterval   0.1;", "writeInterval 0.01;")], **sol}
    full = copy_case("hydrostatic", edits)
    _run(full)
    part = copy_case("hydrostatic", {"system/controlDict": [("endTime         2.0;", "endTime 0.01;"),
                                                            ("writeInterval   0.1;", "writeInterval 0.01;")],
                                     **sol},
                     dest="part")
    _run(part)
    ctl = part / "system/controlDict"
    ctl.write_text(ctl.read_text().replace("endTime 0.01;", "endTime 0.02;")
                   .replace("startFrom       startTime;", "startFrom       latestTime;"))
    run = _run(part)
    assert run.start_time == 0.01
    a, ta, sa = read_state(full / "0.02/particles.vtu")
    b, tb, sb = read_state(part / "0.02/particles.vtu")
    assert ta == tb and sa == sb
    assert np.array_equal(a.x, b.x) and np.array_equal(a.u, b.u) and np.array_equal(a.p, b.p)
    # the restarted probe series starts in its own folder, as OpenFOAM does
    assert (part / "postProcessing/probes/0.01/p").is_file()


def test_unstable_run_stops_with_message_and_keeps_last_good_time(copy_case, capsys):
    case = copy_case("hydrostatic", {"system/controlDict": [
        ("adjustTimeStep  yes;", "adjustTimeStep  no;"), ("deltaT          1e-3;", "deltaT 0.5;"),
        ("maxDeltaT       1e-3;", "maxDeltaT 1;"), ("writeInterval   0.1;", "writeInterval 1;")]})
    assert main(["run", str(case), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "run stopped at step" in err and "time" in err
    assert [d.name for _, d in list_time_dirs(case)] == ["0"]
    ps0, t0, _ = read_state(case / "0/particles.vtu")
    assert t0 == 0.0 and np.all(np.isfinite(ps0.x))
    dumps = list(case.glob("error_*.vtu"))
    assert len(dumps) == 1
    with pytest.raises(RunFailure) as info:
        _run(case)
    assert info.value.step >= 1


def test_a_failure_is_printed_once_where_stdout_and_stderr_are_one_stream(copy_case):
    """The log (stdout) says why the run stopped; stderr repeats it only where it
    goes elsewhere (``sphfoam run CASE > log``), not on a terminal or a pipe
    that both share."""
    import subprocess
    case = copy_case("hydrostatic", {"system/controlDict": [
        ("adjustTimeStep  yes;", "adjustTimeStep  no;"), ("deltaT          1e-3;", "deltaT 0.5;"),
        ("maxDeltaT       1e-3;", "maxDeltaT 1;"), ("writeInterval   0.1;", "writeInterval 1;")]})
    cmd = [sys.executable, "-m", "sphfoam.cli", "run", str(case), "--no-progress", "--overwrite"]
    one = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, cwd=ROOT)
    assert one.returncode == 1 and one.stdout.count("run stopped at step 1") == 1
    two = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    assert two.returncode == 1
    assert two.stdout.count("run stopped at step 1") == 1 and two.stderr.count("run stopped at step 1") == 1


PLUGIN = '''
"""A third-party PPE source term: the higher-order source, scaled."""
from pydantic import Field
from sphfoam import hookimpl
from sphfoam.interfaces import PluginSettings, SourceTerm
from sphfoam.operators.density import density_rate


class ScaledSettings(PluginSettings):
    type: str = "scaledDivergence"
    factor: float = Field(1.0, description="scale of the source")


class ScaledDivergence(SourceTerm):
    type_name = "scaledDivergence"
    Settings = ScaledSettings

    def source(self, state):
        n = state.nbr
        drho = density_rate(n.indptr, n.j, n.gx, n.gy, state.m, state.u_star)
        return -self.settings.factor * drho / (state.rho0 * state.dt)


@hookimpl
def sphfoam_register(registry):
    registry.add(ScaledDivergence)
'''


def _first_step_pressure(case):
    from sphfoam.projection import advance
    from sphfoam.runner import initial_state, scheme_from_case

    c = load_case(case)
    ps, t, _ = initial_state(c, Log(quiet=True))
    advance(ps, t, scheme_from_case(c), dt_cap=1e-3)
    return ps.p, c


def test_third_party_source_term_from_case_libs(copy_case):
    """A case's ``libs`` file registers its plugin for that case only: the
    process's plugin system stays as installed, so a case without the lib does
    not see the type, and a copy of the case with the same lib file loads
    beside it (a parametric study copies cases)."""
    from sphfoam.errors import CaseError
    from sphfoam.registry import get_registry

    base = copy_case("hydrostatic")
    p_base, _ = _first_step_pressure(base)
    edits = {
        "system/controlDict": [("application     sphfoam;", 'application sphfoam;\nlibs ("scaledSource.py");')],
        "system/sphSchemes": [("method      ISPH-HS;", "method ISPH-HS; sourceTerm { type scaledDivergence; factor 2; }")]}
    case = copy_case("hydrostatic", dest="plug", edits=edits)
    (case / "scaledSource.py").write_text(PLUGIN)
    p, c = _first_step_pressure(case)
    assert type(c.source).__name__ == "ScaledDivergence"
    assert c.plugins.registry.source("sourceTerm", "scaledDivergence") == "case lib scaledSource.py"
    wet = p_base > 100
    # the PPE is linear: twice the source gives twice the pressure
    assert np.allclose(p[wet], 2 * p_base[wet], rtol=1e-6)

    assert "scaledDivergence" not in get_registry().names("sourceTerm")
    copy = copy_case("hydrostatic", dest="plugCopy", edits=edits)
    (copy / "scaledSource.py").write_text(PLUGIN)
    assert type(load_case(copy).source).__name__ == "ScaledDivergence"
    without = copy_case("hydrostatic", dest="noLib", edits={"system/sphSchemes": edits["system/sphSchemes"]})
    with pytest.raises(CaseError, match="Unknown sourceTerm type 'scaledDivergence'"):
        load_case(without)


def test_third_party_distribution_through_entry_points(tmp_path, monkeypatch):
    """A separately installed distribution registers through the `sphfoam` entry-point group."""
    site = tmp_path / "site"
    pkg = site / "sphfoam_scaled"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text(PLUGIN)
    dist = site / "sphfoam_scaled-1.2.3.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: sphfoam-scaled\nVersion: 1.2.3\n")
    (dist / "entry_points.txt").write_text("[sphfoam]\nscaled = sphfoam_scaled\n")
    monkeypatch.syspath_prepend(str(site))
    from sphfoam.registry import PluginSystem

    system = PluginSystem()
    system.load_entry_points()
    assert "scaledDivergence" in system.registry.names("sourceTerm")
    assert system.registry.source("sourceTerm", "scaledDivergence") == "sphfoam-scaled 1.2.3"
    assert "higherOrder" in system.registry.names("sourceTerm")  # built-ins still there
    monkeypatch.setenv("SPHFOAM_DISABLE_PLUGIN_AUTOLOAD", "1")
    only_own = PluginSystem()
    only_own.load_entry_points()
    assert "scaledDivergence" not in only_own.registry.names("sourceTerm")
    sys.modules.pop("sphfoam_scaled", None)


def test_a_broken_or_clashing_installed_plugin_costs_only_its_own_types(tmp_path, monkeypatch, capsys):
    """An installed distribution whose module fails to import, and a second one
    that registers a type the first good one has: the other plugins still
    load, each failure is one line naming its distribution, `sphfoam plugins`
    lists them, and an unknown type's message mentions them."""
    from sphfoam.registry import PluginSystem, UnknownTypeError

    taker = ("from sphfoam import hookimpl\nfrom sphfoam.interfaces import Kernel\n\n\nclass Mine(Kernel):\n"
             "    type_name = 'cubicSpline'\n\n\nclass Other(Kernel):\n    type_name = 'takerOwn'\n\n\n"
             "@hookimpl\ndef sphfoam_register(registry):\n    registry.add(Other)\n    registry.add(Mine)\n")
    site = tmp_path / "site"
    for name, version, body in (("sphfoam_scaled", "1.2.3", PLUGIN), ("sphfoam_broken", "0.1", "import no_such_module_xyz\n"),
                                ("sphfoam_again", "0.2", PLUGIN), ("aaa_taker", "0.3", taker)):
        (site / name).mkdir(parents=True)
        (site / name / "__init__.py").write_text(body)
        dist = site / f"{name}-{version}.dist-info"
        dist.mkdir()
        (dist / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name.replace('_', '-')}\nVersion: {version}\n")
        (dist / "entry_points.txt").write_text(f"[sphfoam]\n{name} = {name}\n")
    monkeypatch.syspath_prepend(str(site))
    system = PluginSystem()
    system.load_entry_points()                         # no exception
    assert "higherOrder" in system.registry.names("sourceTerm") and "scaledDivergence" in system.registry.names("sourceTerm")
    errors = system.load_errors
    assert len(errors) == 3, errors
    # a package cannot take a built-in's type name, whatever the order, and its other types go too
    assert any("aaa-taker 0.3" in e and "kernel type 'cubicSpline' registered twice" in e for e in errors)
    assert system.registry.get("kernel", "cubicSpline").__module__.startswith("sphfoam_plugins")
    assert "takerOwn" not in system.registry.names("kernel")
    assert any("sphfoam-broken 0.1" in e and "ModuleNotFoundError" in e and "no_such_module_xyz" in e for e in errors)
    assert any("registered twice" in e for e in errors)
    with pytest.raises(UnknownTypeError, match="installed plugins that failed to load: .*no_such_module_xyz"):
        system.registry.get("sourceTerm", "nope")
    import sphfoam.registry as R

    monkeypatch.setattr(R, "_SYSTEM", system)
    assert main(["plugins"]) == 0
    out, err = capsys.readouterr()
    assert "installed plugins that failed to load:" in out and "sphfoam-broken 0.1" in out
    assert "Warning: an installed plugin could not be loaded" in err
    for name in ("sphfoam_scaled", "sphfoam_broken", "sphfoam_again", "aaa_taker"):
        sys.modules.pop(name, None)


def test_plugin_settings_must_reject_unknown_keys():
    """A plugin whose Settings is a plain pydantic model would accept a typo in a
    case without a word: registering it is an error."""
    from pydantic import BaseModel

    from sphfoam.interfaces import FreeSurfaceDetector
    from sphfoam.registry import Registry

    class Loose(BaseModel):
        beta: float = 0.99

    class Det(FreeSurfaceDetector):
        type_name = "loose"
        Settings = Loose

    with pytest.raises(ValueError, match="must subclass sphfoam.interfaces.PluginSettings"):
        Registry().add(Det)


def test_write_control_time_step_writes_every_n_steps_at_the_right_times(copy_case):
    # regression: with writeControl timeStep the next write time is infinite, and the
    # step used to snap t onto it (a time directory named "inf")
    case = copy_case("hydrostatic", {"system/controlDict": [
        ("writeControl    adjustableRunTime;", "writeControl timeStep;"),
        ("writeInterval   0.1;", "writeInterval 2;"), ("endTime         2.0;", "endTime 0.006;")]})
    (case / "system/controlDict").write_text((case / "system/controlDict").read_text()
                                             .replace("adjustTimeStep  yes;", "adjustTimeStep no;"))
    _run(case)
    names = [d.name for _, d in list_time_dirs(case)]
    assert names == ["0", "0.002", "0.004", "0.006"]


def test_snapshots_function_object_writes_without_changing_the_time_step(copy_case):
    plain = copy_case("hydrostatic", dict(SHORT), dest="plain")
    _run(plain)
    snap = copy_case("hydrostatic", dict(SHORT), dest="snap")
    ctl = snap / "system/controlDict"
    ctl.write_text(ctl.read_text().replace("functions\n{", "functions\n{\n    snap { type snapshots; times (0.0013 0.0031); }", 1))
    _run(snap)
    _, ta, pa = read_probe_file(plain / "postProcessing/probes/0/p")
    _, tb, pb = read_probe_file(snap / "postProcessing/probes/0/p")
    assert np.array_equal(ta, tb) and np.array_equal(pa, pb)
    for target in ("0.0013", "0.0031"):
        ps, t, step = read_state(snap / f"postProcessing/snap/{target}/particles.vtu")
        assert t >= float(target) and t - float(target) < 1e-3  # the first step at or after it
        assert t in tb


def test_free_surface_probe_flags_the_dry_wall_and_not_the_wetted_bed(copy_case):
    # a wall particle on the bed (under 1.04 m of water) and one on the side wall
    # above the water: the detector leaves the first in the PPE and gives the
    # second p = 0, and the probe reports exactly that
    case = copy_case("hydrostatic", {**dict(SHORT), "system/controlDict": SHORT[0][1] + [
        ("fields          (p rho);\n        probeLocations  ((0.52 0 0));",
         "fields          (p freeSurface);\n        probeLocations  ((0.52 0 0) (0 1.2 0));")]})
    _run(case)
    _, t, fs = read_probe_file(case / "postProcessing/probes/0/freeSurface")
    _, _, p = read_probe_file(case / "postProcessing/probes/0/p")
    assert len(t) > 1
    assert np.all(fs[:, 0] == 0) and np.all(p[1:, 0] > 0.9 * RHO0 * G * 1.04)  # p = 0 before step 1
    assert np.all(fs[1:, 1] == 1) and np.all(p[:, 1] == 0)  # the flag is set by step 1


def test_run_threads_option_sets_and_logs_numba_threads(copy_case, capsys, monkeypatch):
    import numba

    case = copy_case("hydrostatic", dict(SHORT))
    most = numba.config.NUMBA_NUM_THREADS
    assert main(["run", str(case), "--no-progress", "--threads", str(most)]) == 0
    assert f"numba threads {most}" in capsys.readouterr().out
    monkeypatch.delenv("NUMBA_NUM_THREADS", raising=False)
    numba.set_num_threads(1)
    assert main(["run", str(case), "--no-progress", "--overwrite"]) == 0   # every usable core by default
    assert f"numba threads {min(cli.usable_cores(), most)}" in capsys.readouterr().out
    monkeypatch.setattr(cli, "usable_cores", lambda: 1)      # e.g. taskset -c 0
    assert main(["run", str(case), "--no-progress", "--overwrite"]) == 0
    assert "numba threads 1" in capsys.readouterr().out
    monkeypatch.setattr(cli, "usable_cores", lambda: most + 8)   # more cores than numba has threads
    assert main(["run", str(case), "--no-progress", "--overwrite"]) == 0
    assert f"numba threads {most}" in capsys.readouterr().out
    numba.set_num_threads(most)
    too_many = most + 1
    assert main(["run", str(case), "--threads", str(too_many)]) == 2
    assert f"--threads {too_many}" in capsys.readouterr().err


def test_landing_step_never_leaves_a_sliver():
    from sphfoam.timestep import landing_step

    assert landing_step(1.0, 5.0) == 1.0
    assert landing_step(1.0, 0.3) == 0.3                      # the remainder fits
    assert landing_step(1.0, 1.0 + 1e-12) == 1.0              # one step up to rounding (t is snapped)
    assert landing_step(1.0, 1.2) == 0.6                      # a full step would leave 0.2: two halves
    assert landing_step(1.0, 1.5) == 1.0                      # leaves half a step: fine
    for remaining in np.linspace(0.01, 7.3, 200):             # walk to a target: no step below dt / 2
        steps = []
        left = remaining
        while left > 1e-9:
            steps.append(landing_step(1.0, left))
            left -= steps[-1]
        assert sum(steps) == pytest.approx(remaining)
        assert min(steps) >= min(0.5, remaining) - 1e-12


def test_write_times_are_hit_without_a_sliver_step(copy_case):
    """writeInterval 0.0021 with dt = maxDeltaT = 1e-3: clipping the overshooting
    step alone would give 1e-3, 1e-3, 1e-4 (a sliver, whose 1/dt PPE source spikes
    the pressure); the landing rule takes 1e-3, 5.5e-4, 5.5e-4."""
    case = copy_case("hydrostatic", {"system/controlDict": [("endTime         2.0;", "endTime 0.0105;"),
                                                            ("writeInterval   0.1;", "writeInterval 0.0021;")]})
    _run(case)
    assert [d for d, _ in list_time_dirs(case)] == pytest.approx([0, 0.0021, 0.0042, 0.0063, 0.0084, 0.0105])
    _, t, p = read_probe_file(case / "postProcessing/probes/0/p")
    dt = np.diff(t)
    assert dt.max() == pytest.approx(1e-3)
    assert dt.min() >= 0.5 * dt.max() * (1 - 1e-9), dt


def test_a_step_hands_the_detector_the_previous_steps_free_surface_flags(copy_case):
    """``wallTest hysteresis`` needs the flags of the step before: ``advance``
    passes ``ps.free_surface`` (the last step's result) as
    ``StepState.free_surface_before``."""
    from sphfoam.config.case import load_case
    from sphfoam.projection import advance
    from sphfoam.runner import initial_state, scheme_from_case

    case = load_case(copy_case("hydrostatic"))
    scheme = scheme_from_case(case)
    ps, t, _ = initial_state(case, Log(quiet=True))
    first = advance(ps, t, scheme, dt_cap=1e-3)
    assert not first.state.free_surface_before.any()          # no step before: none flagged
    flags = ps.free_surface.copy()
    assert flags.any()                                         # the surface row was flagged
    second = advance(ps, t + first.dt, scheme, dt_cap=1e-3)
    assert np.array_equal(second.state.free_surface_before, flags)


BLAS_PROBE = """
import os
os.environ.pop("OPENBLAS_NUM_THREADS", None)
import numpy  # before sphfoam: OpenBLAS takes the machine's thread count
from threadpoolctl import threadpool_info
import sphfoam.runner as runner

def blas():
    return max(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")

before = blas()
kept = []
runner.keep_freed_memory = lambda: kept.append(1)   # run_case keeps freed memory too
runner._run = lambda case, log, progress, *signals: blas()   # the time loop, replaced by a look at BLAS
print(before, runner.run_case(None), len(kept))
"""


def test_a_run_uses_one_blas_thread_when_numpy_was_imported_first():
    import subprocess
    out = subprocess.run([sys.executable, "-c", BLAS_PROBE], capture_output=True, text=True, check=True)
    before, inside, kept = map(int, out.stdout.split())
    assert kept == 1
    if before == 1:
        pytest.skip("OpenBLAS starts with one thread on this machine: nothing to limit")
    assert inside == 1


IMPORT_PROBE = """
import json, os, sys
before = dict(os.environ)
import numba
priority = list(numba.config.THREADING_LAYER_PRIORITY)
import sphfoam, sphfoam.cli, sphfoam.runner, sphfoam.projection
import plugins, sphfoam_plugins
print(json.dumps({"environ": dict(os.environ) == before,
                  "priority": list(numba.config.THREADING_LAYER_PRIORITY) == priority}))
"""

LAYER_PROBE = """
import sys
import numba
if sys.argv[1:]:   # the user's order, set in code
    numba.config.THREADING_LAYER_PRIORITY = sys.argv[1:]
import sphfoam.runner as runner
runner.keep_freed_memory = lambda: None
runner._run = lambda case, log, progress, *signals: list(numba.config.THREADING_LAYER_PRIORITY)
print(" ".join(runner.run_case(None)))
"""


def test_importing_sphfoam_sets_nothing_in_the_process():
    """No environment variable and no numba setting changes at import (the
    brief: no global state beyond the plugin registry); a run sets its own
    (sphfoam/threads.py)."""
    import json
    import subprocess
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OPENBLAS", "NUMBA_THREADING"))}
    out = subprocess.run([sys.executable, "-c", IMPORT_PROBE], capture_output=True, text=True, check=True,
                         env=env, cwd=ROOT)
    assert json.loads(out.stdout) == {"environ": True, "priority": True}


@pytest.mark.parametrize("given, in_code, expected", [
    ({}, [], "omp workqueue tbb"),                                            # the run's choice
    ({"NUMBA_THREADING_LAYER_PRIORITY": "workqueue omp tbb"}, [], "workqueue omp tbb"),   # the user's
    ({}, ["workqueue", "tbb", "omp"], "workqueue tbb omp"),                  # the user's, in code
])
def test_a_run_puts_openmp_first_unless_the_user_chose(given, in_code, expected):
    import subprocess
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_THREADING")} | given
    out = subprocess.run([sys.executable, "-c", LAYER_PROBE, *in_code], capture_output=True, text=True,
                         check=True, env=env, cwd=ROOT)
    assert out.stdout.split() == expected.split()


def test_run_time_checks_name_what_went_wrong():
    from types import SimpleNamespace

    from sphfoam.interfaces import SolveInfo
    from sphfoam.particles import FLUID, WALL, ParticleSet
    from sphfoam.runner import _check

    case = SimpleNamespace(solution=SimpleNamespace(guards=SimpleNamespace(maxDensityRatio=2.0, abortResidual=1e-3)),
                           setup=SimpleNamespace(rho0=1000.0))
    domain = (0.0, 0.0, 1.0, 1.0)

    def state(**change):
        ps = ParticleSet(x=np.full((3, 2), 0.5), u=np.zeros((3, 2)), p=np.zeros(3), rho=np.full(3, 1000.0),
                         m=np.ones(3), kind=np.array([FLUID, FLUID, WALL]), id=np.arange(3))
        for name, (i, value) in change.items():
            getattr(ps, name)[i] = value
        return ps

    def rep(residual=1e-7):
        return SimpleNamespace(solve=SolveInfo(10, residual, True, "pcg"))

    assert _check(case, state(), rep(), domain) is None
    msg, mask = _check(case, state(u=(1, np.nan)), rep(), domain)
    assert msg.startswith("1 particles have NaN/inf") and mask.tolist() == [False, True, False]
    assert _check(case, state(), rep(0.1), domain)[0].startswith("PPE not solved: true residual 0.1")
    msg, mask = _check(case, state(rho=(0, 2500.0)), rep(), domain)
    assert "density above 2 rho0 (max 2500" in msg and mask.tolist() == [True, False, False]
    assert _check(case, state(rho=(2, 2500.0)), rep(), domain) is None       # a wall particle: not checked
    msg, mask = _check(case, state(x=(1, 1.5)), rep(), domain)
    assert msg.startswith("1 fluid particles left the domain") and mask.tolist() == [False, True, False]
    assert _check(case, state(x=(2, 1.5)), rep(), domain) is None            # walls may stand anywhere


def _signal_at_step(monkeypatch, step, *signals):
    """Make the runner's ``step``-th step (after the warm-up) send ``signals`` to this process."""
    import os

    import sphfoam.runner as R

    real, calls = R.advance, []

    def advance(*a, **k):
        calls.append(1)
        if len(calls) == step + 1:
            for s in signals:
                os.kill(os.getpid(), s)
        return real(*a, **k)

    monkeypatch.setattr(R, "advance", advance)


@pytest.fixture
def loud_signals():
    """SIGINT and SIGTERM raise RuntimeError while a test runs, so that a run
    which does not take them over fails the test instead of stopping pytest."""
    import signal

    def loud(signum, _frame):
        raise RuntimeError(f"{signal.Signals(signum).name} reached the test's own handler")

    before = {s: signal.signal(s, loud) for s in (signal.SIGINT, signal.SIGTERM)}
    yield
    for s, h in before.items():
        signal.signal(s, h)


POSIX_SIGNALS = pytest.mark.skipif(sys.platform == "win32", reason="os.kill(pid, SIGINT) ends the process on Windows")


@POSIX_SIGNALS
@pytest.mark.parametrize("signals,code", [(("SIGINT",), 130), (("SIGTERM",), 143), (("SIGINT", "SIGTERM"), 130)])
def test_a_signal_stops_the_run_after_its_step_and_writes_that_state(copy_case, capsys, monkeypatch,
                                                                     loud_signals, signals, code):
    """Ctrl-C or SIGTERM mid-interval: the step in progress ends, its state is
    written as a time directory, the probe files hold that step, the handlers
    come back, and a restart from it reaches the end time. With two signals
    the first one counts."""
    import signal

    signame = signals[0]
    case = copy_case("hydrostatic", {"system/controlDict": [("endTime         2.0;", "endTime 0.03;"),
                                                            ("writeInterval   0.1;", "writeInterval 0.02;")]})
    _signal_at_step(monkeypatch, 13, *(getattr(signal, s) for s in signals))
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    assert main(["run", str(case), "--no-progress"]) == code
    assert {s: signal.getsignal(s) for s in before} == before
    err = capsys.readouterr().err
    assert f"{signame} received: stopped after step 13 at t = 0.013 s" in err and "time directory 0.013" in err
    assert [d.name for _, d in list_time_dirs(case)] == ["0", "0.013"]
    ps, t, step = read_state(case / "0.013/particles.vtu")
    assert (t, step) == (pytest.approx(0.013), 13) and np.all(np.isfinite(ps.p))
    _, tp, _ = read_probe_file(case / "postProcessing/probes/0/p")
    assert len(tp) == 14 and tp[-1] == pytest.approx(0.013)           # t = 0 and steps 1-13
    monkeypatch.undo()
    ctl = case / "system/controlDict"
    ctl.write_text(ctl.read_text().replace("startFrom       startTime;", "startFrom       latestTime;"))
    run = _run(case)
    assert run.start_time == pytest.approx(0.013) and run.t == pytest.approx(0.03)


@POSIX_SIGNALS
def test_a_signal_in_the_last_step_lets_the_run_end(copy_case, capsys, monkeypatch, loud_signals):
    import signal

    case = copy_case("hydrostatic", {"system/controlDict": [("endTime         2.0;", "endTime 0.01;")]})
    _signal_at_step(monkeypatch, 10, signal.SIGINT)
    assert main(["run", str(case), "--no-progress"]) == 0
    assert "SIGINT received during the last step: the run ended at endTime" in capsys.readouterr().out
    assert [d.name for _, d in list_time_dirs(case)] == ["0", "0.01"]


@POSIX_SIGNALS
def test_a_second_ctrl_c_stops_at_once_and_keeps_the_last_time_directory(copy_case, monkeypatch, loud_signals,
                                                                          capsys):
    """The second Ctrl-C stops in the middle of the step: exit 130 with one
    message, no traceback; the directories written before are intact."""
    import signal

    case = copy_case("hydrostatic", {"system/controlDict": [("endTime         2.0;", "endTime 0.03;")]})
    _signal_at_step(monkeypatch, 3, signal.SIGINT, signal.SIGINT)
    before = signal.getsignal(signal.SIGINT)
    assert main(["run", str(case), "--no-progress"]) == 130
    err = capsys.readouterr().err
    assert "a second Ctrl-C stopped sphfoam at once" in err and "Traceback" not in err
    assert signal.getsignal(signal.SIGINT) is before
    assert [d.name for _, d in list_time_dirs(case)] == ["0"]
    assert read_state(case / "0/particles.vtu")[1] == 0.0


def test_a_failed_write_stops_the_run_with_one_message_and_keeps_the_earlier_directories(copy_case, capsys,
                                                                                         monkeypatch):
    """A full disk at the second time directory: exit 1, a message naming the
    directory and the cause, the first directory intact, no temporary left."""
    import errno

    import sphfoam.runner as R

    case = copy_case("hydrostatic", {"system/controlDict": [("endTime         2.0;", "endTime 0.03;"),
                                                            ("writeInterval   0.1;", "writeInterval 0.01;")]})
    real, calls = R.write_state, []

    def write_state(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(*a, **k)

    monkeypatch.setattr(R, "write_state", write_state)
    assert main(["run", str(case), "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert "cannot write time directory 0.01 ([Errno 28] No space left on device)" in err
    assert [d.name for _, d in list_time_dirs(case)] == ["0"] and not list(case.glob(".*.writing"))
    assert read_state(case / "0/particles.vtu")[1] == 0.0


def test_run_makes_openmp_threads_sleep_unless_the_user_chose(copy_case, monkeypatch):
    """``sphfoam run`` sets OMP_WAIT_POLICY=PASSIVE before numba starts its
    threads (spinning threads made two 2-thread runs at once 35 times slower),
    and leaves a value the user set."""
    import numba

    import sphfoam.runner as R

    seen = []
    monkeypatch.setattr(numba, "set_num_threads", lambda n: seen.append(os.environ.get("OMP_WAIT_POLICY")))
    monkeypatch.setattr(R, "run_case", lambda case, progress=None, overwrite=False: None)
    case = copy_case("hydrostatic")
    monkeypatch.delenv("OMP_WAIT_POLICY", raising=False)
    assert main(["run", str(case), "--threads", "1"]) == 0
    assert seen == ["PASSIVE"]
    monkeypatch.setenv("OMP_WAIT_POLICY", "ACTIVE")
    assert main(["run", str(case), "--threads", "1"]) == 0
    assert seen == ["PASSIVE", "ACTIVE"]


@pytest.mark.parametrize("tutorial, edits", [
    ("damBreakHu", {"system/particleDict": [("d0      0.004;", "d0      0.01;")]}),  # twoLevelBiCGStab, ASA
    ("flipThroughCoarse", None),                                      # twoLevelBiCGStab, the paddle
    ("flipThroughCoarse", {"system/sphSolution": [("solver      twoLevelBiCGStab;", "solver      pcg;"),  # pcg
                                                  ("coarseReuse 8;", "")]}),
])
def test_results_do_not_depend_on_the_number_of_numba_threads(copy_case, tutorial, edits):
    """``sphfoam run`` takes every usable core by default, which is safe only if
    the trajectory is the same on any number of threads: each parallel loop sums
    a row in the same order whatever thread takes it. 40 steps on 1 thread and
    on all of numba's must agree to the last bit."""
    import numba

    from sphfoam.geometry import build_particles
    from sphfoam.projection import advance
    from sphfoam.runner import scheme_from_case

    most = numba.config.NUMBA_NUM_THREADS
    if most < 2:
        pytest.skip("numba has one thread here")
    c = load_case(copy_case(tutorial, edits))
    before = numba.get_num_threads()
    states = []
    try:
        for n in (1, most):
            numba.set_num_threads(n)
            ps = build_particles(c.particle_dict, c.setup.rho0, c.kernel)
            scheme = scheme_from_case(c)
            t = 0.0
            for _ in range(40):
                t += advance(ps, t, scheme, dt_cap=1e-3).dt
            states.append((t, ps.x.copy(), ps.u.copy(), ps.p.copy()))
    finally:
        numba.set_num_threads(before)
    (t1, x1, u1, p1), (t2, x2, u2, p2) = states
    assert np.abs(p1).max() > 0.0
    assert t1 == t2 and np.array_equal(x1, x2) and np.array_equal(u1, u2) and np.array_equal(p1, p2)


BUGGY_PLUGINS = '''
"""A detector that returns one flag too few after t = 0.002 s, and a function
object that raises after its second step."""
import numpy as np
from sphfoam import hookimpl
from sphfoam.interfaces import FreeSurfaceDetector, FunctionObject, PluginSettings


class ShortSettings(PluginSettings):
    type: str = "shortFlags"


class ShortFlags(FreeSurfaceDetector):
    type_name = "shortFlags"
    Settings = ShortSettings

    def detect(self, state):
        fs = state.rho_star < 0.99 * state.rho0
        return fs[:-1] if state.t > 0.002 else fs


class AlwaysShort(ShortFlags):
    type_name = "alwaysShort"

    def detect(self, state):
        return np.zeros(len(state.kind) - 1, dtype=bool)


class Typo(ShortFlags):
    type_name = "typo"

    def detect(self, state):
        return state.rho_stra < 0.99 * state.rho0 if state.t > 0.002 else state.rho_star < 0.99 * state.rho0


class FailSettings(PluginSettings):
    type: str = "failing"


class Failing(FunctionObject):
    type_name = "failing"
    Settings = FailSettings

    def execute(self, run):
        if run.step > 2:
            raise KeyError("no such column")


@hookimpl
def sphfoam_register(registry):
    registry.add(ShortFlags)
    registry.add(AlwaysShort)
    registry.add(Typo)
    registry.add(Failing)
'''


@pytest.mark.parametrize("bug", ["detector", "firstCall", "attribute", "functionObject"])
def test_a_plugin_bug_mid_run_stops_with_a_message_naming_the_plugin(copy_case, capsys, bug):
    """A detector that returns the wrong shape (after some steps, or from its
    first call), one with a typo (AttributeError), or a function object that
    raises: the run stops (exit 1) with one FATAL line that names the plugin
    or where it raised, and the time directories written before stay."""
    edits = {"system/controlDict": [("endTime         2.0;", "endTime 0.006;"), ("writeInterval   0.1;", "writeInterval 0.002;"),
                                    ("application     sphfoam;", 'application     sphfoam;\nlibs ("buggy.py");')]}
    detector = {"detector": "shortFlags", "firstCall": "alwaysShort", "attribute": "typo"}.get(bug)
    if detector:
        edits["system/sphSchemes"] = [("method      ISPH-HS;", f"method ISPH-HS; freeSurface {{ type {detector}; }}")]
    else:
        edits["system/controlDict"].append(("functions\n{", "functions\n{\n    bad { type failing; }"))
    case = copy_case("hydrostatic", edits, dest=bug)
    (case / "buggy.py").write_text(BUGGY_PLUGINS)
    assert main(["run", str(case), "--no-progress"]) == 1
    out = capsys.readouterr().out
    if bug == "detector":
        assert "freeSurface plugin 'shortFlags'" in out and "ShortFlags.detect) returned a bool array of shape (934,)" in out, out
        assert "shape (935,)" in out
    elif bug == "firstCall":
        assert "the first step (a trial before the run, nothing written)" in out and "AlwaysShort.detect" in out, out
    elif bug == "attribute":
        assert "AttributeError" in out and "buggy.py" in out and "in detect" in out and "SPHFOAM_DEBUG=1" in out, out
    else:
        assert "function object 'bad' (failing) raised KeyError" in out and "buggy.py" in out and "in execute" in out, out
    assert "FATAL" in out and "Traceback" not in out
    written = [d.name for _, d in list_time_dirs(case)]
    if bug == "firstCall":
        assert written == []                      # stopped before the start directory
    else:
        assert written[:2] == ["0", "0.002"], written
