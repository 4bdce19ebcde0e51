"""Road centrelines and the three environments (town, rural road, highway; their parameters
are package data, ``synth/data/environments.json``).

A road is a centreline sampled every :data:`STEP_M` metres in a local east/north frame, built
from straights, curves and (in town) 90-degree turns at intersections. Everything beside the road
is placed by arc length ``s`` and lateral offset ``d`` (metres, positive to the LEFT of the
direction of travel, like the design notes' ``left_m``): :meth:`Road.point` maps ``(s, d)`` to
east/north.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import lru_cache
from importlib.resources import files

import numpy as np

from signhunter.errors import unknown_name

STEP_M = 0.5


@dataclass(frozen=True)
class Strip:
    """A surface band of the cross-section between lateral offsets ``d0 < d1`` (metres)."""

    d0: float
    d1: float
    colour: tuple[int, int, int]  # RGB


@dataclass(frozen=True)
class Marking:
    """A painted line at lateral offset ``d``; dashed lines are 3 m on, 9 m off (MUTCD 3A.06)."""

    d: float
    width: float
    colour: tuple[int, int, int]
    dashed: bool = False


@dataclass(frozen=True)
class Environment:
    """What a kind of road looks like and carries. Offsets in metres, speeds in km/h."""

    name: str
    strips: tuple[Strip, ...]
    markings: tuple[Marking, ...]
    car_d: tuple[float, ...]  # lateral offsets of the lanes the survey car may drive in
    right_edge: float  # outer edge of the travelled way on the right (d < 0)
    left_edge: float  # and on the left (d > 0): where left-side signs stand behind
    speed_kmh: tuple[float, float]
    turn_speed_kmh: float
    stop_probability: float  # chance an intersection approach is stop-controlled
    posts_per_km: float
    assembly_probability: float
    sign_offset_m: tuple[float, float]  # from the edge of the travelled way to the sign's near edge
    mount_height_m: tuple[float, float]  # ground to the bottom of the lowest sign
    left_facing_probability: float  # a left-side post serves our direction (else the other one)
    trees_per_km: float
    poles_every_m: float
    buildings: bool
    billboards_per_km: float
    business_signs_per_km: float
    parked_cars_per_km: float
    ground: tuple[int, int, int]
    verge: tuple[int, int, int]
    sky_top: tuple[int, int, int]
    sky_horizon: tuple[int, int, int]
    # prefix of MUTCD codes -> multiplier of the class weight in this environment
    class_bias: dict[str, float] = field(default_factory=dict)
    # traffic (signhunter.synth.drive): a new wanted speed every knot_m metres, and stretches
    # where the car must go slower (a queue, a work zone, a tractor), some ending in a stop
    knot_m: tuple[float, float] = (80.0, 300.0)
    slowdowns_per_km: float = 0.0
    slowdown_kmh: tuple[float, float] = (0.0, 0.0)
    slowdown_s: tuple[float, float] = (0.0, 0.0)  # how long the car crawls (seconds)
    slowdown_stop_probability: float = 0.0
    stop_s: tuple[float, float] = (2.0, 6.0)  # how long the car stands at a stop (seconds)


def _environment(doc: dict) -> Environment:
    """An :class:`Environment` from its JSON object (lists become tuples, as declared)."""
    doc = {k: v for k, v in doc.items() if k != "note"}
    strips = tuple(Strip(s["d0"], s["d1"], tuple(s["colour"])) for s in doc.pop("strips"))
    marks = tuple(
        Marking(m["d"], m["width"], tuple(m["colour"]), m["dashed"]) for m in doc.pop("markings")
    )
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in doc.items()}
    return Environment(strips=strips, markings=marks, **fields)


@lru_cache(maxsize=1)
def environments() -> dict[str, Environment]:
    """The three environments, read on first use from ``synth/data/environments.json`` (each
    with a note naming its sources: AASHTO cross-sections, MUTCD 2A.18 / 2A.19 placements)."""
    text = files("signhunter.synth").joinpath("data/environments.json").read_text("utf-8")
    return {e["name"]: _environment(e) for e in json.loads(text)["environments"]}


def get_environment(name: str) -> Environment:
    try:
        return environments()[name]
    except KeyError:
        raise unknown_name("environment", name, environments()) from None


@dataclass(frozen=True)
class Intersection:
    """Where a cross street meets the road: its centre (east, north) and the arms to draw."""

    s: float  # arc length of the approach point (the stop line) on the road
    centre: tuple[float, float]
    arms: tuple[tuple[float, float], ...]  # unit vectors of cross-street stubs from the centre
    turn: int  # -1 left, +1 right, 0 straight on
    stop: bool  # stop-controlled for the survey car


@dataclass(frozen=True)
class Road:
    """A centreline sampled every STEP_M metres: ``xy`` (N, 2) east/north, ``heading`` (N,)
    degrees clockwise from north, arc length ``s = i * STEP_M``."""

    environment: Environment
    xy: np.ndarray
    heading: np.ndarray
    intersections: tuple[Intersection, ...]
    curvature: np.ndarray  # 1/m, signed, per sample (positive turning left)

    @property
    def length(self) -> float:
        return (len(self.xy) - 1) * STEP_M

    def _index(self, s):
        return np.clip(np.asarray(s, dtype=np.float64) / STEP_M, 0, len(self.xy) - 1)

    def tangent(self, s) -> np.ndarray:
        """Unit direction of travel at ``s`` as (..., 2) east/north."""
        h = np.radians(self.heading_at(s))
        return np.stack([np.sin(h), np.cos(h)], axis=-1)

    def heading_at(self, s) -> np.ndarray:
        i = self._index(s)
        unwrapped = np.degrees(np.unwrap(np.radians(self.heading)))
        return np.interp(i, np.arange(len(self.xy)), unwrapped) % 360.0

    def point(self, s, d=0.0) -> np.ndarray:
        """East/north (..., 2) of the point at arc length ``s``, ``d`` metres left of centre."""
        s, d = np.broadcast_arrays(np.asarray(s, dtype=np.float64), np.asarray(d, np.float64))
        i = self._index(s)
        idx = np.arange(len(self.xy))
        x = np.interp(i, idx, self.xy[:, 0])
        y = np.interp(i, idx, self.xy[:, 1])
        t = self.tangent(s)
        left = np.stack([-t[..., 1], t[..., 0]], axis=-1)  # rotate the tangent 90 deg anticlockwise
        return np.stack([x, y], axis=-1) + d[..., None] * left

    def curvature_at(self, s) -> np.ndarray:
        return np.interp(self._index(s), np.arange(len(self.xy)), self.curvature)


def _pieces(env: Environment, length: float, rng: np.random.Generator):
    """Yield ('straight', L) / ('arc', radius, angle_deg) / ('turn', radius, +-90, stop)."""
    total = 0.0
    yield ("straight", 40.0)  # run-up behind the first frame, so there is road to see behind
    total += 40.0
    turns = 0
    while total < length:
        if env.name == "town":
            block = float(rng.uniform(70.0, 140.0))
            yield ("straight", block)
            total += block
            # a turn at most intersections of a town drive, and always at the first one
            turning = turns == 0 or rng.random() < 0.4
            if turning:
                turns += 1
                yield (
                    "turn",
                    float(rng.uniform(9.0, 13.0)),
                    float(rng.choice([-90.0, 90.0])),
                    bool(rng.random() < env.stop_probability or turns == 1),
                )
            else:
                yield ("cross", bool(rng.random() < env.stop_probability))
            total += 20.0
        elif env.name == "rural":
            total += yield from _straight_then_arc(rng, (60.0, 250.0), (90.0, 400.0), (15.0, 70.0))
            if rng.random() < 0.3:  # a minor junction, often stop-controlled for us
                yield ("cross", bool(rng.random() < env.stop_probability))
        else:
            total += yield from _straight_then_arc(
                rng, (300.0, 900.0), (900.0, 2500.0), (4.0, 15.0)
            )


def _straight_then_arc(rng: np.random.Generator, straight_m, radius_m, angle_deg):
    """Yield a straight and an arc (bending either way) drawn from the ``(low, high)`` ranges;
    return their length in metres."""
    straight = float(rng.uniform(*straight_m))
    yield ("straight", straight)
    radius = float(rng.uniform(*radius_m))
    angle = float(rng.uniform(*angle_deg)) * float(rng.choice([-1.0, 1.0]))
    yield ("arc", radius, angle)
    return straight + radius * np.radians(abs(angle))


def build_road(env: Environment, length: float, rng: np.random.Generator) -> Road:
    """A road at least ``length`` metres long, starting at the origin heading ``rng``-chosen."""
    heading = float(rng.uniform(0.0, 360.0))
    pos = np.zeros(2)
    xy, hd, kappa = [pos.copy()], [heading], [0.0]
    inters: list[Intersection] = []
    half_w = max(abs(env.right_edge), abs(env.left_edge))

    def step(curv: float, n: int):
        nonlocal heading, pos
        for _ in range(n):
            # heading clockwise from north; positive curvature turns left (anticlockwise)
            heading = (heading - np.degrees(curv * STEP_M)) % 360.0
            h = np.radians(heading)
            pos = pos + STEP_M * np.array([np.sin(h), np.cos(h)])
            xy.append(pos.copy())
            hd.append(heading)
            kappa.append(curv)

    def unit(h_deg: float) -> tuple[float, float]:
        h = np.radians(h_deg)
        return (float(np.sin(h)), float(np.cos(h)))

    for piece in _pieces(env, length, rng):
        kind = piece[0]
        s_now = (len(xy) - 1) * STEP_M
        if kind == "straight":
            step(0.0, max(1, round(piece[1] / STEP_M)))
        elif kind == "arc":
            radius, angle = piece[1], piece[2]
            n = max(1, round(radius * np.radians(abs(angle)) / STEP_M))
            step(float(np.sign(-angle)) / radius, n)  # angle > 0 turns right: curvature < 0
        elif kind == "turn":
            radius, angle, stop = piece[1], piece[2], piece[3]
            # the two tangents of the corner arc meet at the intersection centre, R beyond its start
            t_in = np.array(unit(heading))
            centre = pos + radius * t_in
            h_out = (heading + angle) % 360.0
            t_out = np.array(unit(h_out))
            arms = (tuple(t_in), tuple(-t_out))
            inters.append(Intersection(s_now, tuple(centre), arms, 1 if angle > 0 else -1, stop))
            n = max(1, round(radius * np.radians(90.0) / STEP_M))
            step((-1.0 if angle > 0 else 1.0) / radius, n)
            step(0.0, round(12.0 / STEP_M))
        elif kind == "cross":
            stop = piece[1]
            t_in = np.array(unit(heading))
            centre = pos + (half_w + 2.0) * t_in
            perp = np.array([-t_in[1], t_in[0]])
            inters.append(Intersection(s_now, tuple(centre), (tuple(perp), tuple(-perp)), 0, stop))
            step(0.0, round((2 * half_w + 6.0) / STEP_M))
    xy_arr = np.asarray(xy)
    return Road(env, xy_arr, np.asarray(hd), tuple(inters), np.asarray(kappa))
