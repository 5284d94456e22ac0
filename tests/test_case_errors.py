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
