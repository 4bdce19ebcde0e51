"""What else stands beside a road: trees, utility poles, buildings, billboards, business signs
and other look-alikes, and parked cars with their licence plates."""

from __future__ import annotations

import numpy as np

from signhunter.synth.roads import Road
from signhunter.synth.world import Building, Car, Panel, Pole, Post, Scenery, Tree

# --------------------------------------------------------------------------- scenery


def _distractor(kind: str, height_px: int, rng: np.random.Generator):
    from signhunter.synth import distractors

    return distractors.render_distractor(kind, height_px, rng)


def _distractor_kinds() -> tuple[str, ...]:
    from signhunter.synth import distractors

    return tuple(distractors.DISTRACTORS)


def place_scenery(road: Road, posts: list[Post], rng: np.random.Generator) -> Scenery:
    """Trees, utility poles, buildings, billboards and business signs (the static part)."""
    env = road.environment
    L = road.length
    kinds = _distractor_kinds()
    trees, poles, buildings, panels = [], [], [], []
    # trees: a band beside the road, plus some right in front of signs (occlusion)
    n = int(rng.poisson(env.trees_per_km * L / 1000.0))
    for s in rng.uniform(0.0, L, size=n):
        side = rng.choice([-1.0, 1.0])
        edge = env.right_edge if side < 0 else (env.left_edge if env.name != "highway" else 15.0)
        d = (
            edge + side * float(rng.uniform(2.5, 25.0))
            if side < 0
            else edge + float(rng.uniform(2.5, 25.0))
        )
        trees.append(_tree(road, float(s), float(d), rng))
    for p in posts:
        if p.serves == "travel" and rng.random() < 0.12:
            # a tree a little before the sign and nearer the road: hides it from some frames
            toward = 1.0 if p.d > 0 else -1.0
            trees.append(
                _tree(
                    road,
                    p.s - float(rng.uniform(4.0, 15.0)),
                    p.d - toward * float(rng.uniform(0.0, 1.0)),
                    rng,
                )
            )
    if env.poles_every_m > 0:
        d_pole = env.right_edge - 1.0 if env.name == "rural" else env.left_edge + 0.8
        for s in np.arange(float(rng.uniform(0, env.poles_every_m)), L, env.poles_every_m):
            xy = road.point(s + rng.normal(0.0, 1.0), d_pole + rng.normal(0.0, 0.2))
            poles.append(Pole((float(xy[0]), float(xy[1])), float(rng.uniform(9.0, 11.0)), 0.3))
    if env.buildings:
        for sign in (-1.0, 1.0):
            s = float(rng.uniform(0.0, 10.0))
            while s < L:
                w = float(rng.uniform(8.0, 22.0))
                if rng.random() < 0.8 and not _near_intersection(road, s, s + w):
                    d = (env.left_edge if sign > 0 else env.right_edge) + sign * float(
                        rng.uniform(5.0, 9.0)
                    )
                    a, b = road.point(s, d), road.point(s + w, d)
                    if sign > 0:
                        a, b = b, a  # facade normal toward the road
                    colour = tuple(int(v) for v in rng.integers(90, 220, size=3))
                    floors = int(rng.integers(1, 4))
                    buildings.append(
                        Building(
                            tuple(map(float, a)),
                            tuple(map(float, b)),
                            3.2 * floors + float(rng.uniform(0.5, 2.0)),
                            colour,
                            floors,
                        )
                    )
                    if "business_sign" in kinds and rng.random() < 0.5:
                        # a shop sign flat on the facade, seen at a slant
                        mid = road.point(s + w / 2, d - sign * 0.15)
                        tex, wm, hm = _distractor("business_sign", 96, rng)
                        facing = float(road.heading_at(s + w / 2)) + (90.0 if sign < 0 else -90.0)
                        panels.append(
                            Panel(
                                "business_sign",
                                (float(mid[0]), float(mid[1]), float(rng.uniform(3.0, 4.0))),
                                wm,
                                hm,
                                facing % 360.0,
                                tex,
                                0.0,
                            )
                        )
                s += w + float(rng.uniform(1.0, 8.0))
    # billboards and pylon business signs face the traffic, like signs do
    for kind, rate, off, bottom, h_px in (
        ("billboard", env.billboards_per_km, (8.0, 25.0), (3.0, 6.0), 160),
        (
            "business_sign",
            env.business_signs_per_km * (0.0 if env.buildings else 1.0)
            + (env.business_signs_per_km * 0.5 if env.buildings else 0.0),
            (1.0, 4.0),
            (2.2, 4.5),
            96,
        ),
    ):
        if kind not in kinds or rate <= 0:
            continue
        for s in rng.uniform(0.0, L, size=int(rng.poisson(rate * L / 1000.0))):
            tex, wm, hm = _distractor(kind, h_px, rng)
            right = rng.random() < 0.7
            d = (
                env.right_edge - float(rng.uniform(*off)) - wm / 2
                if right
                else (
                    (env.left_edge if env.name != "highway" else 15.0)
                    + float(rng.uniform(*off))
                    + wm / 2
                )
            )
            xy = road.point(float(s), d)
            b = float(rng.uniform(*bottom))
            facing = (float(road.heading_at(s)) + 180.0 + rng.normal(0.0, 15.0)) % 360.0
            panels.append(
                Panel(kind, (float(xy[0]), float(xy[1]), b + hm / 2), wm, hm, facing, tex, b)
            )
    # other look-alikes B may provide (yard-sale signs and the like): near the road, low
    for kind in kinds:
        if kind in ("billboard", "business_sign", "licence_plate"):
            continue
        for s in rng.uniform(0.0, L, size=int(rng.poisson(1.5 * L / 1000.0))):
            tex, wm, hm = _distractor(kind, 64, rng)
            d = env.right_edge - float(rng.uniform(0.5, 3.0))
            xy = road.point(float(s), d)
            b = float(rng.uniform(0.3, 1.5))
            facing = (float(road.heading_at(s)) + 180.0 + rng.normal(0.0, 20.0)) % 360.0
            panels.append(
                Panel(kind, (float(xy[0]), float(xy[1]), b + hm / 2), wm, hm, facing, tex, b)
            )
    return Scenery(tuple(trees), tuple(poles), tuple(buildings), tuple(panels), ())


def place_cars(road: Road, rng: np.random.Generator) -> tuple[tuple[Car, ...], tuple[Panel, ...]]:
    """Parked cars along the curb (this year's), with their licence plates as panels."""
    env = road.environment
    cars, plates = [], []
    if env.parked_cars_per_km <= 0:
        return (), ()
    has_plate = "licence_plate" in _distractor_kinds()
    for side in (-1.0, 1.0):
        for s in np.sort(
            rng.uniform(
                0.0,
                road.length,
                size=int(rng.poisson(env.parked_cars_per_km * road.length / 2000.0)),
            )
        ):
            if _near_intersection(road, s - 3, s + 3):
                continue
            d = side * 4.5
            xy = road.point(float(s), d)
            heading = float(road.heading_at(s))
            colour = tuple(int(v) for v in rng.integers(20, 230, size=3))
            car = Car((float(xy[0]), float(xy[1])), heading, 4.5, 1.8, 1.45, colour)
            cars.append(car)
            if has_plate:
                h = np.radians(heading)
                t = np.array([np.sin(h), np.cos(h)])
                for end, facing in ((-1.0, heading + 180.0), (1.0, heading)):
                    tex, wm, hm = _distractor("licence_plate", 32, rng)
                    c = np.array(car.xy) + end * (car.length / 2 + 0.02) * t
                    plates.append(
                        Panel(
                            "licence_plate",
                            (float(c[0]), float(c[1]), 0.55),
                            wm,
                            hm,
                            facing % 360.0,
                            tex,
                            0.0,
                        )
                    )
    return tuple(cars), tuple(plates)


def _near_intersection(road: Road, s0: float, s1: float, margin: float = 12.0) -> bool:
    return any(s0 - margin < it.s + 10.0 and it.s - margin < s1 for it in road.intersections)


def _tree(road: Road, s: float, d: float, rng: np.random.Generator) -> Tree:
    xy = road.point(s, d)
    trunk_h = float(rng.uniform(1.5, 3.5))
    canopy_r = float(rng.uniform(1.5, 3.8))
    g = int(rng.integers(70, 130))
    colour = (int(g * rng.uniform(0.4, 0.7)), g, int(g * rng.uniform(0.2, 0.45)))
    return Tree(
        (float(xy[0]), float(xy[1])),
        trunk_h,
        float(rng.uniform(0.12, 0.3)),
        trunk_h + canopy_r * 0.8,
        canopy_r,
        colour,
    )
