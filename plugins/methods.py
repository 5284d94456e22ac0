"""The paper's methods (Table 1) as named bundles of plugin choices.

A case selects one with ``method CISPH-HS-ASA;`` in ``system/sphSchemes``; any
part can still be overridden there (``sourceTerm { type densityInvariant; }``).
"""
from sphfoam import hookimpl
from sphfoam.interfaces import MethodPreset

_PLAIN = {"type": "none"}
_CORRECTED = {"type": "bonetLok"}
_EQ8 = {"type": "densityInvariant"}
_EQ16 = {"type": "higherOrder"}
_EQ9 = {"type": "densityThreshold", "beta": 0.99}
_ASA = {"type": "asa", "beta": 0.99, "lowerBound": 0.9, "alphaByD0": 1.0}


def _preset(name, summary, correction, source, surface):
    return type(name.replace("-", "_"), (MethodPreset,), {
        "type_name": name,
        "summary": summary,
        "choices": {"gradientCorrection": correction, "sourceTerm": source, "freeSurface": surface},
    })


ISPH = _preset("ISPH", "Shao & Lo (2003): plain gradients, Eq. 8, Eq. 9", _PLAIN, _EQ8, _EQ9)
CISPH = _preset("CISPH", "corrected viscous gradient (Eqs. 10-11), Eq. 8, Eq. 9", _CORRECTED, _EQ8, _EQ9)
ISPH_HS = _preset("ISPH-HS", "higher-order source (Eq. 16), Eq. 9", _PLAIN, _EQ16, _EQ9)
CISPH_HS = _preset("CISPH-HS", "Eqs. 10-11 and 16, Eq. 9", _CORRECTED, _EQ16, _EQ9)
CISPH_HS_ASA = _preset("CISPH-HS-ASA", "Eqs. 10-11, 16 and 19 (ASA free surface)", _CORRECTED, _EQ16, _ASA)

ALL = (ISPH, CISPH, ISPH_HS, CISPH_HS, CISPH_HS_ASA)


@hookimpl
def sphfoam_register(registry):
    for preset in ALL:
        registry.add(preset)
