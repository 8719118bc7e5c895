"""Length units of coordinates and their size in metres (the features' radii are metres)."""

from __future__ import annotations

import math

from pcss.errors import ConfigError

# The international foot (0.3048 m; Autzen's EPSG:2994) and the US survey foot differ by 2 ppm.
UNITS_TO_METRES = {"m": 1.0, "metre": 1.0, "meter": 1.0, "foot": 0.3048, "ft": 0.3048,
                   "us_survey_foot": 1200 / 3937}


def unit_factor(unit: str | None = None, to_metres: float | None = None) -> float:
    """Metres per coordinate unit from an explicit factor or a unit name (default: metres)."""
    if to_metres is not None:
        if not 0 < to_metres < math.inf:
            raise ConfigError(f"--to-metres must be a positive finite number, got {to_metres}")
        return float(to_metres)
    if unit is None:
        return 1.0
    key = unit.strip().lower()
    if key not in UNITS_TO_METRES:
        raise ConfigError(f"unknown unit {unit!r}; known: {sorted(UNITS_TO_METRES)} "
                          "(or give --to-metres)")
    return UNITS_TO_METRES[key]


def unstated_unit_note(stated: str | None, factor: float, *, unit: str | None, to_metres: float | None,
                       source, prog: str = "pcss predict") -> str | None:
    """The note for a cloud whose metadata states a unit (``stated``) that the command line
    neither gave nor matches, so its coordinates are being taken as ``factor`` metres; else None."""
    if unit is None and to_metres is None and stated in UNITS_TO_METRES and UNITS_TO_METRES[stated] != factor:
        return (f"{prog}: note: {source} says its unit is {stated!r}; coordinates are "
                f"taken as metres (pass --unit {stated} to convert)")
    return None
