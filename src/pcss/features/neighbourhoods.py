"""Neighbourhood specifications: spheres, k nearest within a distance, a minimum count.

One dataclass describes the three kinds the thesis uses, and a short string names it in
paths and metadata (``str(spec)`` is the canonical form, ``Neighbourhood.parse`` reads it):

``r0.5`` / ``r0.5-1-1.5-2-3``  (kind ``radius``; Chapter 2)
    Every point within distance r of the query point (``d <= r``), for each radius; one
    neighbour search at the largest radius serves all of them.
``k100-d0.5``  (kind ``knn``; Chapter 4)
    The k nearest points, searched only within distance d: k points where at least k lie
    within d, otherwise every point within d. Exactly k are kept: ties at the k-th distance
    are broken by the engine's internal spatial order (not by the input order).
``m30-d0.5``  (kind ``min``; Chapter 3's "segment size")
    At least m points: the sphere of radius d, grown to the distance of the m-th nearest
    point where d holds fewer than m. The neighbourhood is the ball of radius
    ``max(d, distance to the m-th nearest)``, so every point at that distance is in it and
    the count can exceed m by ties; it is smaller than m only when the cloud has fewer than
    m points. The growth has no upper bound.

Why ``m`` means "grow to at least m" (thesis section 3.5.1.2, "Effect of segment size"): the
support is "points within a specified Euclidean distance" of 0.5 m, and "the minimum number
of points" (30/50/70) is the parameter tested; "clusters consisting of 30 points remain small
to define an object, whereas more than one object can remain in a cluster at 70 points" says
the support itself gets bigger with the minimum, which a mere validity threshold on the 0.5 m
sphere would not do. The thesis's wording also reads as a Euclidean clustering of the frame
(cluster tolerance 0.5 m, minimum cluster size m); that whole-segment variant is not a
per-point neighbourhood and is not what this module computes.

In all three kinds the query point itself belongs to its neighbourhood (distance 0), and it
counts towards k and m. Column suffixes: ``r{radius}`` for each radius, ``k{k}``, ``m{m}``;
the distance d is in the spec string (and so in the path and metadata), not in column names.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

KINDS = ("radius", "knn", "min")
# Bounds of a spec (radii in metres): below a micrometre, the finest column of the search grid
# (pcss.features.compute), a sphere holds the point alone and the density estimate's cells
# underflow; a count beyond int32 can never be reached by a neighbours_* column (int32) and
# overflows the kernels' integers.
MIN_RADIUS = 1e-6
MAX_COUNT = 2 ** 31 - 1

_NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)"
_RADIUS_RE = re.compile(rf"^r({_NUMBER}(?:-{_NUMBER})*)$")
_COUNT_RE = re.compile(rf"^([km])(\d+)-d({_NUMBER})$")


def format_number(value: float) -> str:
    """Shortest positional form: 0.5 -> '0.5', 1.0 -> '1', 1.5 -> '1.5' (no exponent)."""
    return np.format_float_positional(float(value), trim="-")


@dataclass(frozen=True)
class Neighbourhood:
    """A neighbourhood definition; build with ``radius``, ``knn``, ``min_count`` or ``parse``."""

    kind: str
    radii: tuple[float, ...]
    count: int | None = None

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"neighbourhood kind must be one of {KINDS}, got {self.kind!r}")
        radii = tuple(sorted(float(r) for r in self.radii))
        if not radii or any(not math.isfinite(r) or r <= 0 for r in radii):
            raise ValueError(f"neighbourhood radii must be positive and finite, got {self.radii}")
        if radii[0] < MIN_RADIUS:
            raise ValueError(f"neighbourhood radii must be at least {MIN_RADIUS} m, got {self.radii}")
        if len(set(radii)) != len(radii):
            raise ValueError(f"neighbourhood radii must be distinct, got {self.radii}")
        if self.kind == "radius" and self.count is not None:
            raise ValueError("a radius neighbourhood takes no count")
        if self.kind != "radius":
            if len(radii) != 1:
                raise ValueError(f"a {self.kind} neighbourhood takes one distance, got {radii}")
            if self.count is None or not 1 <= self.count <= MAX_COUNT or int(self.count) != self.count:
                raise ValueError(
                    f"a {self.kind} neighbourhood needs a count >= 1 and <= {MAX_COUNT}, got {self.count}")
            object.__setattr__(self, "count", int(self.count))
        object.__setattr__(self, "radii", radii)

    @classmethod
    def radius(cls, *radii: float) -> "Neighbourhood":
        """Spheres: ``Neighbourhood.radius(0.5, 1, 1.5, 2, 3)``."""
        flat = radii[0] if len(radii) == 1 and not np.isscalar(radii[0]) else radii
        return cls("radius", tuple(flat))

    @classmethod
    def knn(cls, k: int, distance: float) -> "Neighbourhood":
        """The k nearest within ``distance``: ``Neighbourhood.knn(100, 0.5)``."""
        return cls("knn", (distance,), k)

    @classmethod
    def min_count(cls, m: int, distance: float) -> "Neighbourhood":
        """At least m points, starting from the sphere of ``distance``: ``min_count(30, 0.5)``."""
        return cls("min", (distance,), m)

    @classmethod
    def parse(cls, text: "str | Neighbourhood") -> "Neighbourhood":
        """Read ``r0.5``, ``r0.5-1-1.5-2-3``, ``k100-d0.5`` or ``m30-d0.5``."""
        if isinstance(text, Neighbourhood):
            return text
        s = str(text).strip()
        if m := _RADIUS_RE.match(s):
            return cls.radius(*(float(v) for v in m.group(1).split("-")))
        if m := _COUNT_RE.match(s):
            kind = "knn" if m.group(1) == "k" else "min"
            return cls(kind, (float(m.group(3)),), int(m.group(2)))
        raise ValueError(
            f"cannot read neighbourhood {text!r}: expected r<radius>[-<radius>...] "
            "(e.g. r0.5-1-1.5-2-3), k<k>-d<distance> (e.g. k100-d0.5) or m<m>-d<distance> "
            "(e.g. m30-d0.5)")

    def __str__(self) -> str:
        if self.kind == "radius":
            return "r" + "-".join(format_number(r) for r in self.radii)
        letter = "k" if self.kind == "knn" else "m"
        return f"{letter}{self.count}-d{format_number(self.radii[0])}"

    @property
    def distance(self) -> float:
        """The search distance: the largest radius, or d."""
        return self.radii[-1]

    @property
    def scales(self) -> tuple[str, ...]:
        """Column suffixes, one per scale: ('r0.5', 'r1') or ('k100',) or ('m30',)."""
        if self.kind == "radius":
            return tuple("r" + format_number(r) for r in self.radii)
        return (("k" if self.kind == "knn" else "m") + str(self.count),)

    def to_dict(self) -> dict:
        """Plain form for metadata."""
        return {"spec": str(self), "kind": self.kind, "radii": list(self.radii),
                "count": self.count}
