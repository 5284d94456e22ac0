"""Tests for the OpenFOAM dictionary parser sphfoam.config.foamdict."""

import pickle
import re

import pytest

from sphfoam.config.foamdict import Dimensions, FoamSyntaxError, parse_file, parse_string

CONTROL_DICT = r"""/*--------------------------------*- C++ -*----------------------------------*\
  =========                 |
  \\      /  F ield         | sphfoam case
\*---------------------------------------------------------------------------*/
FoamFile
{
    version     2.0;
    format      ascii;
    class       dictionary;
    object      controlDict;
}
// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //

application     sphFoam;
method          CISPH-HS-ASA;   // the projection scheme
kernel          cubicSpline;
startFrom       latestTime;
startTime       0;
endTime         1.5;
deltaT          1e-4;
writeControl    adjustableRunTime;
writeInterval   0.05;
writeFormat     binary compressed;
adjustTimeStep  yes;
maxCo           0.25;
gravity         (0 -9.81 0);
title           "dam break, 2D";

functions
{
    probes
    {
        type            probes;
        probeLocations  ((0.5 0 0) (0.5 0.1 0));
        fields          (p U);
    }
}

// ************************************************************************* //
"""


def test_realistic_control_dict():
    d = parse_string(CONTROL_DICT, "system/controlDict")
    assert d["FoamFile"] == {"version": 2.0, "format": "ascii",
                             "class": "dictionary", "object": "controlDict"}
    assert d["application"] == "sphFoam"
    assert d["method"] == "CISPH-HS-ASA"
    assert d["kernel"] == "cubicSpline"
    assert d["startFrom"] == "latestTime"
    assert d["writeFormat"] == ["binary", "compressed"]
    assert d["adjustTimeStep"] == "yes"  # not converted to bool
    assert d["gravity"] == [0, -9.81, 0]
    assert d["title"] == "dam break, 2D"
    probes = d["functions"]["probes"]
    assert probes == {"type": "probes",
                      "probeLocations": [[0.5, 0, 0], [0.5, 0.1, 0]],
                      "fields": ["p", "U"]}
    # insertion order is preserved
    keys = list(d)
    assert keys[:4] == ["FoamFile", "application", "method", "kernel"]
    assert keys[-1] == "functions"


def test_number_types():
    d = parse_string("i 10; n -3; f 0.5; e 1e-6; g -9.81; h 2.; p +4; w 1e5x; s \"10\";")
    assert d["i"] == 10 and type(d["i"]) is int
    assert d["n"] == -3 and type(d["n"]) is int
    assert type(d["f"]) is float and d["f"] == 0.5
    assert type(d["e"]) is float and d["e"] == 1e-6
    assert type(d["g"]) is float and d["g"] == -9.81
    assert type(d["h"]) is float and d["h"] == 2.0
    assert d["p"] == 4 and type(d["p"]) is int
    assert d["w"] == "1e5x"
    assert d["s"] == "10"


def test_words_and_strings():
    d = parse_string('a yes; b no; c on; d "quoted \\"x\\" y"; "quoted key" 1; e.f:g-h 2;')
    assert d["a"] == "yes" and d["b"] == "no" and d["c"] == "on"
    assert d["d"] == 'quoted "x" y'
    assert d["quoted key"] == 1
    assert d["e.f:g-h"] == 2


def test_dimensioned_value():
    d = parse_string("nu [0 2 -1 0 0 0 0] 1e-06;\nrho rho [1 -3 0 0 0] 1000;\ndims [0 1 0 0 0 0 0];")
    dims, value = d["nu"]
    assert isinstance(dims, Dimensions) and isinstance(dims, tuple)
    assert dims == (0, 2, -1, 0, 0, 0, 0)
    assert value == 1e-06 and type(value) is float
    assert d["rho"][0] == "rho" and d["rho"][1] == Dimensions([1, -3, 0, 0, 0])
    assert d["rho"][2] == 1000
    assert isinstance(d["dims"], Dimensions)
    assert str(d["dims"]) == "[0 1 0 0 0 0 0]"


def test_symbolic_dimension_sets_are_the_exponents_of_their_units():
    """OpenFOAM's unit names: ``[m^2 s^-1]`` is ``[0 2 -1 0 0 0 0]``; a ``/``
    divides by the one factor after it."""
    d = parse_string("nu [m^2 s^-1] 1e-06; rho [kg m^-3] 1000; g [m/s^2] (0 -9.81 0); "
                     "p [Pa] 1; mu [kg/m/s] 1; f [N] 2; d0 [m] 0.004; rate [1/s] 2;")
    assert d["nu"] == [Dimensions([0, 2, -1, 0, 0, 0, 0]), 1e-06]
    assert d["rho"][0] == (1, -3, 0, 0, 0, 0, 0)
    assert d["g"][0] == (0, 1, -2, 0, 0, 0, 0)
    assert d["p"][0] == (1, -1, -2, 0, 0, 0, 0)
    assert d["rate"][0] == (0, 0, -1, 0, 0, 0, 0)
    assert d["mu"][0] == (1, -1, -1, 0, 0, 0, 0)
    assert d["f"][0] == (1, 1, -2, 0, 0, 0, 0)
    assert d["d0"] == [Dimensions([0, 1, 0, 0, 0, 0, 0]), 0.004]


@pytest.mark.parametrize("text, fragment", [
    ("a [mm] 1;", "unknown unit 'mm' in dimension set; known units: kg m s K mol A cd N Pa J W"),
    ("a [m^1.5] 1;", "'m^1.5' is not a unit product"),
    ("a [m^] 1;", "'m^' is not a unit product"),
    ("a [2/s] 1;", "'2/s' is not a unit product"),
    ("a [m 2] 1;", "expected a unit in dimension set, got '2'"),
    ("a [0 m 0 0 0] 1;", "expected a number in dimension set, got 'm'"),
])
def test_bad_symbolic_dimension_sets(text, fragment):
    with pytest.raises(FoamSyntaxError, match=re.escape(fragment)):
        parse_string(text)


def test_lists():
    d = parse_string(
        "a (); b ((0 0) (1 0)); c 3(1 2 3); d 2\n(\n(1 2)\n(3 4)\n);"
        " e 3{0.5}; f ( { a 1; } { a 2; } ); g (a \"b c\" (1 (2)));")
    assert d["a"] == []
    assert d["b"] == [[0, 0], [1, 0]]
    assert d["c"] == [1, 2, 3]
    assert d["d"] == [[1, 2], [3, 4]]
    assert d["e"] == [0.5, 0.5, 0.5]
    assert d["f"] == [{"a": 1}, {"a": 2}]
    assert d["g"] == ["a", "b c", [1, [2]]]


def test_count_prefix_mismatch_is_an_error():
    with pytest.raises(FoamSyntaxError) as ei:
        parse_string("a 3(1 2);", "f")
    assert ei.value.line == 1 and "count" in str(ei.value)


def test_sub_dict_with_stray_semicolon_and_word_keys():
    d = parse_string("a { b 1; };\nc { };\ndiv(phi,U) Gauss linear;")
    assert d["a"] == {"b": 1}
    assert d["c"] == {}
    assert d["div(phi,U)"] == ["Gauss", "linear"]


def test_comments_are_ignored():
    d = parse_string("a 1; // b 2;\n/* c 3;\n d 4; */ e /* inline */ 5;\nf 6;// end")
    assert d == {"a": 1, "e": 5, "f": 6}


def test_macro_forward_reference_keeps_type():
    d = parse_string("endTime $tEnd;\ntEnd 2.5;\nn $count;\ncount 7;\nloc $pts;\npts ((0 1) (2 3));")
    assert d["endTime"] == 2.5 and type(d["endTime"]) is float
    assert d["n"] == 7 and type(d["n"]) is int
    assert d["loc"] == [[0, 1], [2, 3]]
    d["loc"][0][0] = 99  # a copy, not shared
    assert d["pts"][0][0] == 0


def test_macro_scoped_and_top_level():
    text = """
    x 1;
    a { b 2; c { d 3; } }
    s
    {
        x 10;
        t { y $x; z $:x; ab $a.b; acd $a.c.d; top $:a.c.d; }
    }
    """
    d = parse_string(text)
    t = d["s"]["t"]
    assert t["y"] == 10  # nearest enclosing scope wins
    assert t["z"] == 1  # ':' starts at the top level
    assert t["ab"] == 2 and t["acd"] == 3 and t["top"] == 3


def test_macro_dict_value_is_copy():
    d = parse_string("defaults { a 1; b { c 2; } }\nx $defaults;")
    assert d["x"] == {"a": 1, "b": {"c": 2}}
    d["x"]["b"]["c"] = 5
    assert d["defaults"]["b"]["c"] == 2


def test_macro_dict_merge():
    text = """
    defaults { type fixedValue; value 0; }
    wall
    {
        $defaults;
        value 1;
    }
    inlet
    {
        value 5;
        $defaults
    }
    """
    d = parse_string(text)
    assert d["wall"] == {"type": "fixedValue", "value": 1}  # later key wins
    assert d["inlet"] == {"value": 0, "type": "fixedValue"}  # merge comes later here
    assert d["defaults"] == {"type": "fixedValue", "value": 0}


def test_macro_in_list_and_braced():
    d = parse_string("a 1; b 2; l ($a ${b} 3);")
    assert d["l"] == [1, 2, 3]


def test_undefined_macro_error():
    with pytest.raises(FoamSyntaxError) as ei:
        parse_string("a 1;\nsub\n{\n    b $missing;\n}\n", "constant/transportProperties")
    e = ei.value
    assert e.filename == "constant/transportProperties"
    assert e.line == 4 and e.col == 7
    assert "$missing" in str(e)
    assert str(e).startswith("constant/transportProperties:4:7:")


def test_scoped_macro_does_not_find_key_elsewhere():
    with pytest.raises(FoamSyntaxError, match=r"\$a\.zz"):
        parse_string("a { b 1; }\nc $a.zz;")


def test_circular_macro_error():
    with pytest.raises(FoamSyntaxError, match="circular"):
        parse_string("a $b;\nb $a;", "f")


def test_duplicate_key_override_and_recursive_merge():
    text = """
    endTime 1;
    sub { a 1; b { c 1; d 2; } }
    endTime 2;
    sub { b { d 3; e 4; } f 5; }
    """
    d = parse_string(text)
    assert d["endTime"] == 2
    assert d["sub"] == {"a": 1, "b": {"c": 1, "d": 3, "e": 4}, "f": 5}
    assert list(d) == ["endTime", "sub"]


def test_macro_sees_merged_duplicates():
    d = parse_string("a { x 1; }\na { y 2; }\nb $a;\nc $a.x;")
    assert d["b"] == {"x": 1, "y": 2}
    assert d["c"] == 1


def test_include(tmp_path):
    (tmp_path / "system").mkdir()
    (tmp_path / "system" / "common").write_text(
        "FoamFile { object common; }\nnu 1e-6;\nsub { a 1; }\n")
    (tmp_path / "system" / "controlDict").write_text(
        "FoamFile { object controlDict; }\nendTime 3;\n#include \"common\"\n"
        "sub { b 2; }\nvisc $nu;\n")
    d = parse_file(tmp_path / "system" / "controlDict")
    assert d["FoamFile"] == {"object": "controlDict"}  # included header dropped
    assert d["endTime"] == 3
    assert d["nu"] == 1e-6
    assert d["sub"] == {"a": 1, "b": 2}
    assert d["visc"] == 1e-6
    # parse_string resolves relative to include_dir
    d2 = parse_string('#include "common"\nx $nu;', include_dir=tmp_path / "system")
    assert d2["x"] == 1e-6


def test_include_error_names_included_file(tmp_path):
    (tmp_path / "inc").write_text("a 1;\nb 2\n}\n")
    (tmp_path / "main").write_text('#include "inc"\n')
    with pytest.raises(FoamSyntaxError) as ei:
        parse_file(tmp_path / "main")
    assert ei.value.filename.endswith("inc") and ei.value.line == 2
    assert "expected ';'" in str(ei.value)


def test_include_missing_file(tmp_path):
    with pytest.raises(FoamSyntaxError) as ei:
        parse_string('a 1;\n#include "nope"\n', "system/controlDict", include_dir=tmp_path)
    assert ei.value.line == 2 and "nope" in str(ei.value)
    assert parse_string('#includeIfPresent "nope"\na 1;', include_dir=tmp_path) == {"a": 1}


def test_parse_file_filename_as_given(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "system").mkdir()
    (tmp_path / "system" / "controlDict").write_text("a 1;\nb\n")
    with pytest.raises(FoamSyntaxError) as ei:
        parse_file("system/controlDict")
    assert ei.value.filename == "system/controlDict"
    assert str(ei.value).startswith("system/controlDict:2:1:")


@pytest.mark.parametrize("directive", ["#includeEtc", "#includeFunc", "#inputMode"])
def test_unsupported_directives(directive):
    text = f'a 1;\n{directive} "something"\n'
    with pytest.raises(FoamSyntaxError) as ei:
        parse_string(text, "system/controlDict")
    msg = str(ei.value)
    assert directive in msg and "not supported by sphfoam" in msg
    assert ei.value.line == 2 and "system/controlDict" in msg


def _err(text):
    with pytest.raises(FoamSyntaxError) as ei:
        parse_string(text, "system/fvSolution")
    e = ei.value
    assert isinstance(e, ValueError)
    assert str(e).startswith(f"system/fvSolution:{e.line}:{e.col}: ")
    return e


@pytest.mark.parametrize("text, line, col, fragment", [
    ('a 1;\nb "abc;\nc 2;\n', 2, 3, "unterminated string"),
    ("a 1;\n/* never closed\nb 2;\n", 2, 1, "unterminated block comment"),
    ("a 1;\nsub\n{\n    b 2;\n", 3, 1, "unterminated dictionary"),
    ("a 1;\nl (1 2\n", 2, 3, "unterminated list"),
    ("a 1;\nl (1 2;\n", 2, 7, "expected ')'"),
    ("a 1;\nd [0 1 0\n", 2, 3, "unterminated dimension set"),
    ("endTime 10\nwriteControl timeStep;\n", 1, 11, "expected ';' after value of key 'endTime'"),
    ("sub\n{\n    b 1\n}\n", 3, 8, "expected ';' after value of key 'b'"),
    ("a 1;\nb 2\n", 2, 4, "expected ';' after value of key 'b'"),
    ("a 1;\n}\n", 2, 1, "unexpected '}'"),
    ("a 1;\n)\n", 2, 1, "unexpected ')'"),
    ("a (1 2));\n", 1, 8, "unexpected ')'"),
    ("a 1;\nendTime\n", 2, 1, "key 'endTime' has no value"),
    ("a 1;\nb;\n", 2, 1, "key 'b' has no value"),
    ("a [0 1 0];\n", 1, 3, "5 or 7"),
    ("a [0 m 0 0 0];\n", 1, 6, "expected a number"),
])
def test_syntax_errors(text, line, col, fragment):
    e = _err(text)
    assert (e.line, e.col) == (line, col), str(e)
    assert e.filename == "system/fvSolution"
    assert fragment in e.msg and fragment in str(e)
    assert f"system/fvSolution:{line}:" in str(e)


def test_macro_entry_must_be_dict():
    e = _err("x 1;\nsub { $x; }\n")
    assert e.line == 2 and "$x" in str(e)


def test_error_is_picklable():
    e = FoamSyntaxError("boom", "f", 3, 4)
    e2 = pickle.loads(pickle.dumps(e))
    assert (e2.msg, e2.filename, e2.line, e2.col) == ("boom", "f", 3, 4)
    assert str(e2) == "f:3:4: boom"
