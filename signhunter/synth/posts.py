"""Sign posts along a road: which classes, how many on a post, how high, facing whom, and
how the inventory changes from one survey year to the next.

Sign classes come from the catalogue (``signhunter.synth.catalogue``), drawn by their ARTS
frequency times an environment bias (street names in town, mile markers on highways, ...).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from signhunter.synth.roads import Environment, Road
from signhunter.synth.world import Post, SignSpec

# --------------------------------------------------------------------------- classes


def _catalogue():
    from signhunter.synth import catalogue as cat

    return cat


def class_weights(env: Environment, classes) -> np.ndarray:
    """Catalogue weights (ARTS counts) for this environment, normalised to sum to one.

    A class whose ``placement`` names environments but not this one keeps 15 % of its weight;
    then the environment's bias for the longest matching code prefix multiplies it.
    """
    envs = {"town", "rural", "highway"}
    w = np.array([max(float(c.weight), 0.0) for c in classes])
    for i, c in enumerate(classes):
        places = set(getattr(c, "placement", ()) or ())
        if places & envs and env.name not in places:
            w[i] *= 0.15
        best, mult = -1, 1.0
        for prefix, m in env.class_bias.items():
            if c.code.startswith(prefix) and len(prefix) > best:
                best, mult = len(prefix), m
        w[i] *= mult
    return w / w.sum()


# --------------------------------------------------------------------------- posts


def _stack(classes_on_post, mount_bottom: float, rng: np.random.Generator) -> tuple[SignSpec, ...]:
    """Stack signs top to bottom (0.05-0.1 m apart); two small ones sometimes side by side."""
    if (
        len(classes_on_post) == 2
        and all(c.width_m < 0.8 for c in classes_on_post)
        and rng.random() < 0.3
    ):
        a, b = classes_on_post
        h = max(a.height_m, b.height_m)
        gap = 0.04
        return (
            SignSpec(
                a.code, a.width_m, a.height_m, mount_bottom + h / 2, -(a.width_m / 2 + gap), 0
            ),
            SignSpec(b.code, b.width_m, b.height_m, mount_bottom + h / 2, b.width_m / 2 + gap, 1),
        )
    specs = []
    z = mount_bottom
    for slot, c in reversed(list(enumerate(classes_on_post))):  # bottom sign first
        specs.append(SignSpec(c.code, c.width_m, c.height_m, z + c.height_m / 2, 0.0, slot))
        z += c.height_m + float(rng.uniform(0.05, 0.1))
    return tuple(sorted(specs, key=lambda sp: sp.slot))


def _assembly_classes(first, n: int, classes, weights, rng: np.random.Generator) -> list:
    """``n`` classes for one post: often the same class again, its catalogue partners (a route
    shield with its direction plaque) or its family: the near-identical assemblies of ARTS."""
    by_code = {c.code: i for i, c in enumerate(classes)}
    out = [first]
    partners = [by_code[p] for p in getattr(first, "partners", ()) if p in by_code]
    same_family = [i for i, c in enumerate(classes) if c.family == first.family]
    for _ in range(n - 1):
        r = rng.random()
        if r < 0.3:
            out.append(first)  # near-identical: the same class twice on one post
        elif r < 0.8 and (partners or same_family):
            pool = partners or same_family
            w = weights[pool] / weights[pool].sum()
            out.append(classes[pool[int(rng.choice(len(pool), p=w))]])
        else:
            out.append(classes[int(rng.choice(len(classes), p=weights))])
    # big guide panels go on top, small plaques below (like real assemblies)
    return sorted(out, key=lambda c: -c.width_m * c.height_m)


def _mount(env: Environment, chosen, rng: np.random.Generator) -> float:
    """Bottom of the lowest sign: the class's typical height, at least the environment's."""
    typical = float(getattr(chosen[-1], "post_height_m", 0.0) or 0.0)
    if typical <= 0:
        return float(rng.uniform(*env.mount_height_m))
    bottom = typical * float(rng.uniform(0.95, 1.1))
    # MUTCD 2A.18: 7 ft where pedestrians walk (town), whatever the class's usual height
    return max(bottom, env.mount_height_m[0]) if env.name == "town" else bottom


def _facing(road: Road, s: float, serves: str, rng: np.random.Generator) -> float:
    h = float(road.heading_at(s))
    if serves == "travel":
        return (h + 180.0 + rng.normal(0.0, 4.0)) % 360.0
    if serves == "opposite":
        return (h + rng.normal(0.0, 4.0)) % 360.0
    return (h + 180.0 + rng.choice([-1.0, 1.0]) * rng.uniform(75.0, 105.0)) % 360.0


def place_posts(road: Road, rng: np.random.Generator) -> list[Post]:
    """The first survey's sign posts along the whole road."""
    cat = _catalogue()
    env = road.environment
    classes = [c for c in cat.catalogue()]
    weights = class_weights(env, classes)
    codes = {c.code: c for c in classes}
    posts: list[Post] = []
    taken: dict[str, list[float]] = {"left": [], "right": []}

    def free(side: str, s: float, gap: float = 4.0) -> bool:
        return all(abs(s - t) >= gap for t in taken[side])

    def add(s, side, serves, chosen, mount=None, d_extra=0.0):
        if not free(side, s):
            return
        offset = float(rng.uniform(*env.sign_offset_m)) + d_extra
        half = max(c.width_m for c in chosen) / 2
        if side == "right":
            d = env.right_edge - offset - half
        else:
            d = (
                env.left_edge + offset + half
                if env.name != "highway"
                else float(rng.uniform(-1.0, 1.0))
            )
        bottom = _mount(env, chosen, rng) if mount is None else mount
        specs = _stack(chosen, bottom, rng)
        posts.append(
            Post(len(posts), float(s), float(d), side, _facing(road, s, serves, rng), serves, specs)
        )
        taken[side].append(s)

    # fixed furniture first: stop signs and street names at intersections, mile markers, curves
    for it in road.intersections:
        if it.s < 10.0:
            continue
        if it.stop and "R1-1" in codes:
            chosen = [codes["R1-1"]]
            if "D3-1" in codes and rng.random() < 0.6:
                chosen = [codes["D3-1"], codes["R1-1"]]
            add(it.s - 2.0, "right", "travel", chosen, mount=float(rng.uniform(2.1, 2.4)))
        elif "D3-1" in codes:
            add(it.s - 1.0, "right", "travel", [codes["D3-1"]], mount=float(rng.uniform(2.6, 3.0)))
        if env.name == "town" and "R1-1" in codes and rng.random() < 0.7:
            # the cross street's stop sign: seen edge-on, not annotated (facing rule)
            add(it.s + 3.0, "right", "cross", [codes["R1-1"]])
    if env.name in ("highway", "rural"):
        markers = [c for c in ("D10-1", "D10-2", "D10-3") if c in codes]
        if markers:
            step = 161.0 if env.name == "highway" else 322.0  # every 0.1 / 0.2 mile
            for s in np.arange(float(rng.uniform(20.0, step)), road.length - 5.0, step):
                code = markers[1 if len(markers) > 1 and rng.random() < 0.8 else 0]
                add(s, "right", "travel", [codes[code]], mount=float(rng.uniform(1.2, 1.6)))
    if env.name == "rural":
        warn = [c for c in ("W1-1", "W1-2", "W1-6", "W1-8") if c in codes]
        k = np.abs(road.curvature) > 1e-4
        starts = np.flatnonzero(k[1:] & ~k[:-1])
        for i in starts:
            if warn:
                add(max(5.0, i * 0.5 - 110.0), "right", "travel", [codes[str(rng.choice(warn))]])

    # then the rest: a Poisson process along the road, both sides
    n = int(rng.poisson(env.posts_per_km * road.length / 1000.0))
    for s in np.sort(rng.uniform(5.0, road.length - 5.0, size=n)):
        side = "right" if rng.random() < 0.62 else "left"
        if side == "right":
            serves = "travel" if rng.random() < 0.92 else "cross"
        else:
            serves = "travel" if rng.random() < env.left_facing_probability else "opposite"
        first = classes[int(rng.choice(len(classes), p=weights))]
        size = 1
        if rng.random() < env.assembly_probability:
            size = int(rng.choice([2, 2, 2, 3, 3, 4]))
        add(float(s), side, serves, _assembly_classes(first, size, classes, weights, rng))
    posts.sort(key=lambda p: (p.s, p.side))
    return [replace(p, post_id=i) for i, p in enumerate(posts)]


def evolve_posts(
    posts: list[Post],
    road: Road,
    rng: np.random.Generator,
    p_removed: float,
    p_moved: float,
    p_replaced: float,
    p_added: float,
    moved_m: tuple[float, float],
    ids: dict[tuple[int, int], str],
) -> tuple[list[Post], list[Post]]:
    """Next year's posts from last year's: returns ``(present, removed)``.

    Per post: removed, moved a few metres along the road, or kept; per sign of a kept post:
    replaced by another class with ``p_replaced``; plus new posts (``p_added`` per old post).
    ``ids[(post_id, slot)]`` is last year's sign id, kept in ``previous`` for moved/replaced.
    """
    cat = _catalogue()
    env = road.environment
    classes = list(cat.catalogue())
    weights = class_weights(env, classes)
    present, removed = [], []
    next_id = max((p.post_id for p in posts), default=-1) + 1
    for p in posts:
        prev = tuple(ids[(p.post_id, sp.slot)] for sp in p.signs)
        r = rng.random()
        if r < p_removed:
            removed.append(replace(p, change="removed", previous=prev))
            continue
        if r < p_removed + p_moved:
            ds = float(rng.uniform(*moved_m)) * float(rng.choice([-1.0, 1.0]))
            s = float(np.clip(p.s + ds, 2.0, road.length - 2.0))
            present.append(replace(p, s=s, change="moved", previous=prev))
            continue
        specs = list(p.signs)
        changed = False
        for i, sp in enumerate(specs):
            if rng.random() < p_replaced:
                same = [
                    c
                    for c in classes
                    if c.code != sp.code
                    and abs(c.height_m - sp.height_m) < 0.35
                    and abs(c.width_m - sp.width_m) < 0.5
                ]
                if not same:
                    continue
                new = same[int(rng.integers(len(same)))]
                specs[i] = replace(sp, code=new.code, width_m=new.width_m, height_m=new.height_m)
                changed = True
        present.append(
            replace(
                p, signs=tuple(specs), change="replaced" if changed else "unchanged", previous=prev
            )
        )
    n_new = int(rng.poisson(p_added * max(len(posts), 1)))
    for s in rng.uniform(5.0, road.length - 5.0, size=n_new):
        side = "right" if rng.random() < 0.62 else "left"
        if any(q.side == side and abs(q.s - s) < 4.0 for q in present + removed):
            continue
        serves = (
            "travel"
            if side == "right" or rng.random() < env.left_facing_probability
            else "opposite"
        )
        first = classes[int(rng.choice(len(classes), p=weights))]
        size = int(rng.choice([2, 3])) if rng.random() < env.assembly_probability else 1
        chosen = _assembly_classes(first, size, classes, weights, rng)
        offset = float(rng.uniform(*env.sign_offset_m)) + max(c.width_m for c in chosen) / 2
        d = env.right_edge - offset if side == "right" else env.left_edge + offset
        if env.name == "highway" and side == "left":
            d = float(rng.uniform(-1.0, 1.0))
        specs = _stack(chosen, _mount(env, chosen, rng), rng)
        present.append(
            Post(
                next_id,
                float(s),
                float(d),
                side,
                _facing(road, float(s), serves, rng),
                serves,
                specs,
                change="added",
            )
        )
        next_id += 1
    present.sort(key=lambda p: (p.s, p.side))
    return present, removed
