"""What stands beside a road, as records: sign posts and assemblies, look-alikes, occluders.

Placed by :mod:`.posts` (the signs and their yearly changes) and :mod:`.scenery` (trees,
poles, buildings, panels, parked cars).

Everything is placed by arc length ``s`` and lateral offset ``d`` along a :class:`Road` (``d``
positive to the left). A post's signs face the traffic they serve: ``facing_deg`` is the compass
bearing of the face's outward normal, so a sign serving the survey car faces about
``heading + 180``. A post on the left of a two-way road mostly serves the other direction and
shows the survey camera its back (rendered, never annotated).

Sign classes come from the catalogue (``signhunter.synth.catalogue``), drawn by their ARTS
frequency times an environment bias (street names in town, mile markers on highways, ...).
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass

import numpy as np

CHANGES = ("initial", "unchanged", "added", "removed", "moved", "replaced")


@dataclass(frozen=True)
class SignSpec:
    """One sign on a post: class, size, where its face centre sits relative to the post."""

    code: str
    width_m: float
    height_m: float
    dz: float  # face centre above the ground (m)
    dx: float  # along the face, to the viewer's right (m), for side-by-side signs
    slot: int  # position in the assembly, 0 = top (the ARTS id prefix)


@dataclass(frozen=True)
class Post:
    post_id: int
    s: float
    d: float
    side: str  # "left" / "right" of the road, seen in the direction of travel
    facing_deg: float
    serves: str  # "travel" (faces the survey car), "opposite", "cross"
    signs: tuple[SignSpec, ...]
    change: str = "initial"
    previous: tuple[str, ...] = ()  # last year's sign ids, per sign (moved/replaced)


@dataclass(frozen=True)
class Tree:
    xy: tuple[float, float]
    trunk_h: float
    trunk_r: float
    canopy_z: float
    canopy_r: float
    colour: tuple[int, int, int]


@dataclass(frozen=True)
class Pole:
    xy: tuple[float, float]
    height: float
    width: float


@dataclass(frozen=True)
class Building:
    a: tuple[float, float]  # facade end points (east, north) on the ground
    b: tuple[float, float]
    height: float
    colour: tuple[int, int, int]
    floors: int


@dataclass(frozen=True)
class Panel:
    """A flat textured look-alike (billboard, business sign, licence plate): never annotated."""

    kind: str
    centre: tuple[float, float, float]
    width: float
    height: float
    facing_deg: float
    texture: np.ndarray  # RGBA
    post_h: float  # 0 for none; else legs/pole from the ground to the panel's bottom


@dataclass(frozen=True)
class Car:
    xy: tuple[float, float]
    heading: float
    length: float
    width: float
    height: float
    colour: tuple[int, int, int]


@dataclass(frozen=True)
class Scenery:
    trees: tuple[Tree, ...]
    poles: tuple[Pole, ...]
    buildings: tuple[Building, ...]
    panels: tuple[Panel, ...]
    cars: tuple[Car, ...]


def stable_hash(*parts) -> int:
    """A hash that does not change between runs (Python's ``hash`` of a str does)."""
    return zlib.crc32("|".join(str(p) for p in parts).encode())
