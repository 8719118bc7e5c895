"""LAS classification codes of a model's classes, so that ``pcss predict`` writes LAS codes."""

from __future__ import annotations

# ASPRS LAS classification codes by class name, for models whose dataset labels are not LAS
# codes (PLY, text): a three-class model still writes building 6 / vegetation 5 / ground 2.
ASPRS_CODES = {"unclassified": 1, "ground": 2, "low_vegetation": 3, "medium_vegetation": 4,
               "high_vegetation": 5, "vegetation": 5, "building": 6, "noise": 7, "low_point": 7,
               "water": 9, "rail": 10, "road": 11, "road_surface": 11, "wire": 14,
               "transmission_tower": 15, "bridge": 17}


def las_codes(dataset, class_map) -> list[int] | None:
    """LAS classification code per class index of ``class_map``, or None.

    - a dataset whose labels are LAS classifications (format ``las``): the smallest native
      code mapped to each class (Autzen: building 6, vegetation 5, ground 2);
    - otherwise the ASPRS code of each class name where every name has one (``ASPRS_CODES``);
    - otherwise None (``pcss predict`` then writes the class index).
    """
    codes: list[int] = []
    if getattr(dataset, "format", None) == "las":
        for index in range(len(class_map.names)):
            natives = [n for n, c in class_map.mapping.items() if c == index]
            if not natives or not 0 <= min(natives) <= 255:
                break
            codes.append(int(min(natives)))
        else:
            return codes
    names = [str(n).lower() for n in class_map.names]
    if all(n in ASPRS_CODES for n in names):
        return [ASPRS_CODES[n] for n in names]
    return None
