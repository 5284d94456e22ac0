"""Bad input: one clear error naming the file and the key, exit code 2, nothing written."""
import pytest

from sphfoam.cli import main

CASES = [
    # (file, old, new, expected fragments of the message)
    ("system/controlDict", "endTime         2.0;", "endTime         2.0",
     ["system/controlDict", "syntax error", "expected ';'"]),
    ("system/sphSchemes", "method      ISPH-HS;", "method ISPH-HS; sourceTerm { type divergance; }",
     ["system/sphSchemes", "sourceTerm.type", "Unknown sourceTerm type 'divergance'",
      "densityInvariant densityRelaxation higherOrder sinusoidal"]),
    ("system/sphSchemes", "method      ISPH-HS;", "method ISPH-XS;",
     ["system/sphSchemes", "'method'", "CISPH-HS-ASA"]),
    ("system/controlDict", "maxCo           0.1;", "maxCO           0.1;",
     ["system/controlDict", "'maxCO'", "unknown key", "maxCo"]),
    ("system/sphSchemes", "method      ISPH-HS;", "method ISPH-HS; freeSurface { type asa; alfaByD0 1; }",
     ["system/sphSchemes", "freeSurface.alfaByD0", "unknown key", "alphaByD0"]),
    ("system/sphSchemes", "method      ISPH-HS;", "method ISPH-HS; freeSurface { type densityThreshold; wallTest eq19; }",
     ["system/sphSchemes", "freeSurface.wallTest", "'density', 'fluidNeighbours' or 'hysteresis'"]),
    ("system/sphSchemes", "method      ISPH-HS;", "method ISPH-HS; particleShifting { type lind; }",
     ["system/sphSchemes", "particleShifting.type", "Unknown particleShifting type 'lind'", "(fickian none)"]),
    ("system/sphSchemes", "method      ISPH-HS;", "method ISPH-HS; particleShifting { type fickian; A 20; }",
     ["system/sphSchemes", "particleShifting.A", "less than or equal to 10"]),
    ("system/particleDict", "d0      0.04;", "d0      -0.04;",
     ["system/particleDict", "'d0'", "greater than 0"]),
    ("system/particleDict", "max ($parameters.width $parameters.depth)", "max (2.5 $parameters.depth)",
     ["system/particleDict", "fluid.water.max", "outside the walls"]),
    ("system/sphSolution", "solver      direct;", "solver      GAMG;",
     ["system/sphSolution", "PPE.solver", "amg bicgstab direct pcg twoLevelBiCGStab"]),
    ("system/controlDict", "type            probes;", "type            probe;",
     ["system/controlDict", "functions.probes.type", "Valid functionObject types are: (fluidExtent probes snapshots waveGauges)"]),
    ("system/particleDict", "dummySide   right;", "dummySide   right; motion { type flapWavemaker; }",
     ["system/particleDict", "walls.tank.motion.type", "Unknown boundaryMotion type 'flapWavemaker'", "(pistonWavemaker)"]),
    ("system/particleDict", "dummySide   right;", "dummySide   right; motion { type pistonWavemaker; period 1.7; depth 1; }",
     ["system/particleDict", "walls.tank.motion.waveHeight", "missing"]),
    ("system/particleDict", "d0      0.04;", "d0      1e-5;",
     ["system/particleDict", "'d0'", "about 1.08e+10 particles", "choose a larger d0"]),  # (1.04 / 1e-5 + 1)^2
    ("system/particleDict", "max ($parameters.width $parameters.depth)", "max (0.01 0.01)",
     ["system/particleDict", "'fluid'", "no fluid particle"]),
    ("system/controlDict", "probeLocations  ((0.52 0 0));", "probeLocations  ((0.52 0 0) (0.52 0.3 0));",
     ["system/controlDict", "functions.probes.probeLocations", "(0.52 0.3)", "from the nearest wall particle",
      "mode interpolated"]),
    ("system/controlDict", "mode            interpolated;\n        fields          (p);",
     "mode            interpolated;\n        fields          (p freeSurface);",
     ["system/controlDict", "functions.probesInside", "freeSurface is a particle flag", "wallParticle"]),
    ("system/controlDict", "probeLocations  ((0.52 0.04 0));", "probeLocations  ((5 0.04 0));",
     ["system/controlDict", "functions.probesInside.probeLocations", "(5 0.04)", "outside the particles"]),
    ("system/controlDict", "adjustTimeStep  yes;", "adjustTimeStep  no; deltaT 0.007;",
     ["system/controlDict", "above maxDeltaT", "lower deltaT or raise maxDeltaT"]),
    ("system/controlDict", "writeInterval   0.1;", "writeInterval   0.1; writeTimes (0.5 -1);",
     ["system/controlDict", "writeTimes [-1.0] are negative"]),
    ("constant/transportProperties", "[1 -3 0 0 0 0 0]", "[0 -3 0 0 0 0 0]",
     ["constant/transportProperties", "'rho'", "not a density", "expected [1 -3 0 0 0 0 0]"]),
    ("constant/g", "dimensions  [0 1 -2 0 0 0 0];", "dimensions  [0 1 -1 0 0 0 0];",
     ["constant/g", "'dimensions'", "not an acceleration"]),
    ("constant/g", "value       (0 -9.81 0);", "value       (0 -9.81 1);",
     ["constant/g", "'value'", "z component", "sphfoam is 2D"]),
    ("system/sphSchemes", "method      ISPH-HS;", "method ISPH-HS; freeSurface { type asa; lowerBound 0.995; }",
     ["system/sphSchemes", "freeSurface", "lowerBound (0.995) must be below beta (0.99)"]),
    ("system/controlDict", "mode            interpolated;", "mode            interpolated; writeControl timeStep; writeInterval 0.5;",
     ["system/controlDict", "functions.probesInside", "writeInterval 0.5", "whole number of steps"]),
    ("system/particleDict", "dummyLayers 2;", "dummyLayer 2;",
     ["system/particleDict", "walls.tank.dummyLayer", "unknown key", "dummyLayers dummySide"]),
    ("system/particleDict", "type        polyline;", "type        polyLine;",
     ["system/particleDict", "walls.tank", "unknown type 'polyLine'", "(polyline box)"]),
    ("system/controlDict", "application     sphfoam;", 'application     sphfoam; libs ("mySource.py");',
     ["system/controlDict", "'libs'", "cannot load 'mySource.py'", "no plugin file", "mySource.py"]),
    ("system/particleDict", "d0      0.04;", "d0      [0 2 0 0 0 0 0] 0.04;",
     ["system/particleDict", "'d0'", "not a length (m)", "expected [0 1 0 0 0 0 0]"]),
    ("system/controlDict", "probeLocations  ((0.52 0 0));", "probeLocations  ((0.52 0 0 0));",
     ["system/controlDict", "functions.probes.probeLocations.0", "at most 2 items", "(got [0.52, 0, 0, 0])"]),
    ("system/controlDict", "probeLocations  ((0.52 0 0));", "probeLocations  ((0.52 0 1));",
     ["system/controlDict", "functions.probes.probeLocations.0", "z must be 0"]),
    ("system/controlDict", "maxCo           0.1;", "maxCo           [0 1 0 0 0 0 0] 0.1;",
     ["system/controlDict", "'maxCo'", "(got [0 1 0 0 0 0 0] 0.1: a dimension set is taken by d0, rho, nu"]),
    ("system/controlDict", "probeLocations  ((0.52 0 0));", "probeLocations  0.52;",
     ["system/controlDict", "functions.probes.probeLocations", "valid list", "(got 0.52)"]),
    ("system/controlDict", "writeInterval   0.1;", "writeInterval   0.1; writeFields (p pp);",
     ["system/controlDict", "writeFields.1", "'p', 'U', 'rho', 'kind', 'freeSurface', 'id', 'mass' or 'body'",
      "(got 'pp')"]),
]


@pytest.mark.parametrize("rel,old,new,fragments", CASES, ids=[c[3][1] for c in CASES])
def test_bad_input_gives_one_clear_error(copy_case, capsys, rel, old, new, fragments):
    case = copy_case("hydrostatic", {rel: [(old, new)]})
    before = sorted(p.name for p in case.iterdir())
    assert main(["run", str(case)]) == 2
    err = capsys.readouterr().err
    for frag in fragments:
        assert frag in err, (frag, err)
    assert sorted(p.name for p in case.iterdir()) == before  # nothing written
    assert main(["check", str(case)]) == 2


def test_check_accepts_the_tutorials(capsys):
    from conftest import TUTORIALS

    for case in sorted(TUTORIALS.iterdir()):
        if (case / "system" / "controlDict").is_file():
            assert main(["check", str(case)]) == 0, case
    assert "OK" in capsys.readouterr().out


def test_help_and_plugins_listing(capsys):
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    for name in ("cubicSpline", "wendlandC2", "bonetLok", "higherOrder", "asa", "amg", "probes",
                 "CISPH-HS-ASA"):
        assert name in out
    assert "sphfoam 0.1.0" in out
    assert main(["help", "freeSurface", "asa"]) == 0
    out = capsys.readouterr().out
    assert "alphaByD0" in out and "default 1.0" in out
    assert main(["help", "freeSurface", "nope"]) == 2


def test_an_unreadable_restart_file_is_named(copy_case, capsys):
    """startFrom latestTime with a truncated particles.vtu: one message naming
    the file and the way out, exit 2, nothing written."""
    case = copy_case("hydrostatic", {"system/controlDict": [("startFrom       startTime;",
                                                             "startFrom       latestTime;")]})
    (case / "0.1").mkdir()
    (case / "0.1/particles.vtu").write_text("<?xml version='1.0'?><VTKFile>")
    before = sorted(str(p.relative_to(case)) for p in case.rglob("*"))
    assert main(["run", str(case)]) == 2
    err = capsys.readouterr().err
    for frag in ("0.1/particles.vtu", "cannot read the restart state", "startFrom startTime"):
        assert frag in err, (frag, err)
    assert sorted(str(p.relative_to(case)) for p in case.rglob("*")) == before
    assert main(["check", str(case)]) == 2                 # check says what run would
    assert "cannot read the restart state" in capsys.readouterr().err


def _short_hydrostatic(copy_case, end="0.004"):
    return copy_case("hydrostatic", {"system/controlDict": [("endTime         2.0;", f"endTime {end};"),
                                                            ("writeInterval   0.1;", "writeInterval 0.002;")]})


def _set(case, old, new):
    ctl = case / "system/controlDict"
    ctl.write_text(ctl.read_text().replace(old, new))


def test_a_rerun_from_start_time_stops_at_an_earlier_runs_time_directories(copy_case, capsys):
    """A run from startTime into a case that an earlier, longer run wrote:
    without --overwrite it stops and names the directories (exit 2, nothing
    changed); with it they go, postProcessing folders of restarts from them
    too, and the .pvd lists this run's directories only."""
    from sphfoam.io.pvd import read_pvd

    case = _short_hydrostatic(copy_case)
    assert main(["run", str(case), "--no-progress"]) == 0
    (case / "postProcessing/probes/0.004").mkdir()        # as a restart from 0.004 would leave
    _set(case, "endTime 0.004;", "endTime 0.002;")
    before = sorted(str(p.relative_to(case)) for p in case.rglob("*"))
    capsys.readouterr()
    assert main(["run", str(case), "--no-progress"]) == 2
    err = capsys.readouterr().err
    for frag in ("system/controlDict", "'startFrom'", "2 time directories after startTime 0", "(0.002 0.004)",
                 "--overwrite", "startFrom latestTime"):
        assert frag in err, (frag, err)
    assert sorted(str(p.relative_to(case)) for p in case.rglob("*")) == before
    # `check` validates the case: the earlier run's output is a note naming the ways on (exit 0)
    assert main(["check", str(case)]) == 0
    out = capsys.readouterr().out
    assert "OK" in out and "2 time directories of an earlier run" in out and "--overwrite" in out, out
    _set(case, "probeLocations  ((0.52 0.04 0));", "probeLocations  ((5 0.04 0));")   # a case that fails its checks
    assert main(["run", str(case), "--no-progress", "--overwrite"]) == 2
    assert sorted(str(p.relative_to(case)) for p in case.rglob("*")) == before    # removes nothing
    _set(case, "probeLocations  ((5 0.04 0));", "probeLocations  ((0.52 0.04 0));")
    capsys.readouterr()
    assert main(["run", str(case), "--no-progress", "--overwrite"]) == 0
    assert "removed 2 time directories" in capsys.readouterr().out
    assert not (case / "0.004").exists() and not (case / "postProcessing/probes/0.004").exists()
    assert [(t, f) for t, f in read_pvd(case / "particles.pvd")] == [(0.0, "0/particles.vtu"),
                                                                     (0.002, "0.002/particles.vtu")]


def test_a_restart_past_end_time_says_so(copy_case, capsys):
    """startFrom latestTime with endTime before the latest time directory is an
    error naming both; at endTime, the log says the run is complete."""
    case = _short_hydrostatic(copy_case)
    assert main(["run", str(case), "--no-progress"]) == 0
    _set(case, "startFrom       startTime;", "startFrom       latestTime;")
    _set(case, "endTime 0.004;", "endTime 0.002;")
    capsys.readouterr()
    assert main(["run", str(case), "--no-progress"]) == 2
    err = capsys.readouterr().err
    for frag in ("'endTime'", "latest time directory (0.004) is after endTime (0.002)", "raise endTime"):
        assert frag in err, (frag, err)
    _set(case, "endTime 0.002;", "endTime 0.004;")
    before = {str(p.relative_to(case)): p.stat().st_mtime_ns for p in case.rglob("*")}
    assert main(["run", str(case), "--no-progress"]) == 0
    assert "the run is complete" in capsys.readouterr().out
    # nothing written: no time directory rewritten, no probe folder for a restart at 0.004
    assert {str(p.relative_to(case)): p.stat().st_mtime_ns for p in case.rglob("*")} == before


def test_an_override_without_type_keeps_the_methods_plugin(copy_case, capsys):
    """``freeSurface { wallTest fluidNeighbours; }`` changes a setting of the
    method's own detector (Eq. 9 for ISPH-HS, ASA for CISPH-HS-ASA); with a
    type it selects another plugin; a key the method's plugin lacks names it."""
    from sphfoam.config.case import load_case

    for method, detector in (("ISPH-HS", "densityThreshold"), ("CISPH-HS-ASA", "asa")):
        case = copy_case("hydrostatic", {"system/sphSchemes": [
            ("method      ISPH-HS;", f"method {method}; freeSurface {{ wallTest fluidNeighbours; beta 0.97; }}")]},
            dest=method)
        fs = load_case(case).free_surface
        assert (fs.type_name, fs.settings.wallTest, fs.settings.beta) == (detector, "fluidNeighbours", 0.97)
    case = copy_case("hydrostatic", {"system/sphSchemes": [
        ("method      ISPH-HS;", "method ISPH-HS; freeSurface { type asa; }")]}, dest="typed")
    assert load_case(case).free_surface.type_name == "asa"
    case = copy_case("hydrostatic", {"system/sphSchemes": [
        ("method      ISPH-HS;", "method ISPH-HS; freeSurface { alphaByD0 2; }")]}, dest="bad")
    assert main(["check", str(case)]) == 2
    err = capsys.readouterr().err
    assert "freeSurface.alphaByD0" in err and "unknown key" in err and "wallTest" in err


def test_help_lists_categories_and_types(capsys):
    assert main(["help"]) == 0
    out = capsys.readouterr().out
    assert "freeSurface" in out and "asa densityThreshold" in out
    assert main(["help", "kernel"]) == 0
    out = capsys.readouterr().out
    assert "cubicSpline" in out and "wendlandC2" in out
    assert main(["help", "controlDict"]) == 0
    out = capsys.readouterr().out
    assert "maxCo" in out and "default 0.1" in out and "endTime" in out and "(required)" in out


def test_a_plugin_adds_a_command_and_a_broken_one_only_warns(capsys):
    """The ``sphfoam_add_cli_options`` hook: a plugin's sub-command runs; a
    plugin whose hook raises leaves the other commands working, with a warning."""
    from sphfoam.hookspecs import hookimpl
    from sphfoam.registry import get_plugins

    class Greeter:
        @hookimpl
        def sphfoam_add_cli_options(self, subparsers):
            g = subparsers.add_parser("greet", help="a plugin's command")
            g.set_defaults(func=lambda args: print("hello from a plugin") or 0)

    class Broken:
        @hookimpl
        def sphfoam_add_cli_options(self, subparsers):
            raise RuntimeError("broken plugin")

    pm = get_plugins().pm
    plugins = (Greeter(), Broken())
    for plugin in plugins:
        pm.register(plugin)
    try:
        assert main(["greet"]) == 0                    # the healthy plugin keeps its command
        captured = capsys.readouterr()
        assert "hello from a plugin" in captured.out
        assert "broken plugin" in captured.err and "Warning" in captured.err
        assert main(["plugins"]) == 0
    finally:
        for plugin in plugins:
            pm.unregister(plugin)


def test_too_few_time_digits_raise_the_precision_instead_of_losing_a_state(copy_case, capsys):
    """With timePrecision 1 the times 0.01 and 0.011 would both be written as
    0.01, the second replacing the first: the precision rises where a name
    would be taken, the log says so, and every state is in a directory named
    by its time."""
    from sphfoam.io.pvd import read_pvd
    from sphfoam.io.state import read_state
    from sphfoam.runner import list_time_dirs

    case = copy_case("hydrostatic", {"system/controlDict": [
        ("endTime         2.0;", "endTime 0.012; timePrecision 1;"), ("writeInterval   0.1;", "writeInterval 0.001;")]})
    assert main(["run", str(case), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "timePrecision raised from 1 to 2" in out and "0.011 would be written as 0.01" in out, out
    dirs = list_time_dirs(case)
    assert len(dirs) == 13                             # 0, 0.001, ..., 0.012
    for t, d in dirs:
        assert read_state(d / "particles.vtu")[1] == pytest.approx(t, abs=1e-12), d.name
    assert [t for t, _ in read_pvd(case / "particles.pvd")] == pytest.approx([k * 1e-3 for k in range(13)])
    # 0.15 with one digit reads back as 0.1 or 0.2, a neighbour's time: written as 0.15
    case = copy_case("hydrostatic", {"system/controlDict": [
        ("endTime         2.0;", "endTime 0.2; timePrecision 1;"), ("writeInterval   0.1;", "writeInterval 0.05;")]},
        dest="coarse")
    assert main(["run", str(case), "--no-progress"]) == 0
    assert [d.name for _, d in list_time_dirs(case)] == ["0", "0.05", "0.1", "0.15", "0.2"]


def test_a_restart_after_an_edit_of_the_geometry_is_an_error(copy_case, capsys):
    """A restart keeps the particles of its time directory: with d0 edited
    since, the run would use the new h with the old particles, so `check` and
    `run` stop and name the key (exit 2, nothing written)."""
    case = _short_hydrostatic(copy_case)
    assert main(["run", str(case), "--no-progress"]) == 0
    _set(case, "startFrom       startTime;", "startFrom       latestTime;")
    _set(case, "endTime 0.004;", "endTime 0.006;")
    pd = case / "system/particleDict"
    pd.write_text(pd.read_text().replace("d0      0.04;", "d0      0.05;"))
    before = {str(p.relative_to(case)): p.stat().st_mtime_ns for p in case.rglob("*")}
    capsys.readouterr()
    for cmd in ("check", "run"):
        assert main([cmd, str(case), "--no-progress"] if cmd == "run" else [cmd, str(case)]) == 2
        err = capsys.readouterr().err
        for frag in ("system/particleDict", "'d0'", "time directory 0.004", "d0 = 0.05 m", "d0 = 0.04 m would match",
                     "startFrom startTime"):
            assert frag in err, (frag, err)
    assert {str(p.relative_to(case)): p.stat().st_mtime_ns for p in case.rglob("*")} == before
    pd.write_text(pd.read_text().replace("d0      0.05;", "d0      0.04;"))
    assert main(["run", str(case), "--no-progress"]) == 0


def test_d0_takes_a_dimension_set_as_rho_and_nu_do(copy_case):
    from sphfoam.config.case import load_case

    case = copy_case("hydrostatic", {"system/particleDict": [("d0      0.04;", "d0      [0 1 0 0 0 0 0] 0.04;")]})
    assert load_case(case).setup.d0 == 0.04


def test_unit_names_in_dimension_sets_are_checked_as_the_exponents(copy_case):
    """``[m]``, ``[kg m^-3]`` and ``[m^2/s]`` are OpenFOAM's dimension sets too;
    a wrong unit is the same error as wrong exponents."""
    from sphfoam.config.case import load_case
    from sphfoam.errors import CaseError

    case = copy_case("hydrostatic", {
        "system/particleDict": [("d0      0.04;", "d0      [m] 0.04;")],
        "constant/transportProperties": [("[1 -3 0 0 0 0 0]", "[kg m^-3]"), ("[0 2 -1 0 0 0 0]", "[m^2/s]")]})
    c = load_case(case)
    assert (c.setup.d0, c.transport.rho, c.transport.nu) == (0.04, 1000, 1e-06)
    bad = copy_case("hydrostatic", {"constant/transportProperties": [("[0 2 -1 0 0 0 0]", "[m^2 s^-2]")]}, dest="bad")
    with pytest.raises(CaseError) as e:
        load_case(bad)
    assert "constant/transportProperties" in str(e.value) and "'nu'" in str(e.value), str(e.value)
    assert "dimensions [0 2 -2 0 0 0 0]" in str(e.value), str(e.value)


def test_times_after_end_time_are_a_note_from_check_and_run(copy_case, capsys):
    """writeTimes and snapshot times after endTime are valid but do nothing:
    `check` and the run's log say so."""
    case = copy_case("hydrostatic", {"system/controlDict": [
        ("endTime         2.0;", "endTime 0.004; writeTimes (0.002 0.5);"), ("writeInterval   0.1;", "writeInterval 0.002;"),
        ("functions\n{", "functions\n{\n    snap { type snapshots; times (0.003 0.9); }")]})
    for cmd in (["check", str(case)], ["run", str(case), "--no-progress"]):
        assert main(cmd) == 0
        out = capsys.readouterr().out
        assert "Note: writeTimes 0.5 after endTime 0.004" in out, out
        assert "Note: snapshots 0.9 of functions.snap after endTime 0.004" in out, out
    assert (case / "postProcessing/snap").is_dir()


def test_a_restart_names_its_probe_folder_after_its_start_directory(copy_case, capsys):
    """With too few digits, a restart from the directory 0.011 writes its probes
    to postProcessing/<probes>/0.011, not to 0.01 (whose file, the first run's,
    it would truncate); a startTime of 0.15 with one digit is written as 0.15."""
    from sphfoam.io.probefile import read_probe_file

    case = copy_case("hydrostatic", {"system/controlDict": [
        ("endTime         2.0;", "endTime 0.011; timePrecision 1;"), ("writeInterval   0.1;", "writeInterval 0.001;")]})
    assert main(["run", str(case), "--no-progress"]) == 0
    first = (case / "postProcessing/probes/0/p").read_text()
    _set(case, "startFrom       startTime;", "startFrom       latestTime;")
    for end, start in (("0.012", "0.011"), ("0.013", "0.012")):
        _set(case, "endTime 0.011;" if start == "0.011" else "endTime 0.012;", f"endTime {end};")
        assert main(["run", str(case), "--no-progress"]) == 0
        _, t, _ = read_probe_file(case / f"postProcessing/probes/{start}/p")
        assert t[-1] == pytest.approx(float(end)), start
    assert not (case / "postProcessing/probes/0.01").exists()
    assert (case / "postProcessing/probes/0/p").read_text() == first
    capsys.readouterr()
    assert main(["run", str(case), "--no-progress"]) == 0          # again: complete, named as on disk
    assert "latest time directory (0.013) is at endTime" in capsys.readouterr().out
    late = copy_case("hydrostatic", {"system/controlDict": [
        ("startTime       0;", "startTime 0.15;"),
        ("endTime         2.0;", "endTime 0.152; timePrecision 1;"), ("writeInterval   0.1;", "writeInterval 0.1;")]},
        dest="late")
    assert main(["run", str(late), "--no-progress"]) == 0
    assert (late / "0.15/particles.vtu").is_file() and not (late / "0.1").exists()
