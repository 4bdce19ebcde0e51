"""A tiny seeded road scene for the tracker's tests: annotations and in-memory images.

A camera drives along a gently curving road, one frame every ``spacing_m``; signs stand on both
sides (some as assemblies of two on one post); a sign is annotated in a frame when it is 5-100 m
ahead and inside a 70 degree field of view. Boxes come from a pinhole camera; images are flat
grey with one coloured rectangle per visible sign (colour by class), so crops carry class cues.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from arts_builders import sign

from signhunter.geo import local_en_inverse

LAT0, LON0 = 44.0, -73.0
CLASSES = ("R1-1", "W1-1", "D3-1", "R2-1")
COLOURS = {
    "R1-1": (200, 30, 30),
    "W1-1": (230, 200, 20),
    "D3-1": (30, 140, 40),
    "R2-1": (240, 240, 240),
}


def make_scene(
    segment="seg0",
    frames=12,
    n_signs=8,
    seed=0,
    width=480,
    height=270,
    spacing_m=8.0,
    lat0=LAT0,
    lon0=LON0,
):
    """``(annotations DataFrame, images dict {(segment, image): array})``."""
    rng = np.random.default_rng(seed)
    focal = width / (2 * np.tan(np.radians(35)))
    # camera path: heading drifts slowly, positions in local metres
    heading = 30.0 + np.cumsum(rng.normal(0, 1.5, frames))
    step = spacing_m * rng.uniform(0.8, 1.2, frames)
    th = np.radians(heading)
    east = np.cumsum(step * np.sin(th))
    north = np.cumsum(step * np.cos(th))
    # signs: along the path, on both sides, some in assemblies
    path_len = float(step.sum())
    signs = []
    s = 0
    while len(signs) < n_signs:
        along = rng.uniform(15, path_len + 60)
        k = min(int(np.searchsorted(np.cumsum(step), min(along, path_len - 1e-6))), frames - 1)
        side = rng.choice([-1, 1])
        lateral = side * rng.uniform(3, 9)
        extra = max(along - float(np.cumsum(step)[k]), 0.0)
        e = east[k] + extra * np.sin(th[k]) - lateral * np.cos(th[k])
        n = north[k] + extra * np.cos(th[k]) + lateral * np.sin(th[k])
        label = CLASSES[int(rng.integers(len(CLASSES)))]
        members = 2 if rng.random() < 0.25 else 1
        for mbr in range(members):
            signs.append(
                dict(
                    sign_id=f"{segment}-s{s}-{mbr}",
                    label=label if mbr == 0 else CLASSES[int(rng.integers(len(CLASSES)))],
                    e=e,
                    n=n,
                    z=2.0 + 0.8 * mbr,
                    side="left" if side < 0 else "right",
                    assembly=members > 1,
                )
            )
        s += 1
    rows, images = [], {}
    for f in range(frames):
        img = np.full((height, width, 3), 110, np.uint8)
        cam_lat, cam_lon = local_en_inverse(lat0, lon0, east[f], north[f])
        for sg in signs:
            de, dn = sg["e"] - east[f], sg["n"] - north[f]
            fwd = de * np.sin(th[f]) + dn * np.cos(th[f])
            left = -de * np.cos(th[f]) + dn * np.sin(th[f])
            if not 5.0 <= fwd <= 100.0 or abs(np.degrees(np.arctan2(left, fwd))) > 35:
                continue
            cx = width / 2 - focal * left / fwd
            cy = height / 2 - focal * (sg["z"] - 1.5) / fwd
            half = max(focal * 0.4 / fwd, 1.5)
            x1, x2 = np.clip([cx - half, cx + half], 0, width)
            y1, y2 = np.clip([cy - half, cy + half], 0, height)
            if x2 - x1 < 2 or y2 - y1 < 2:
                continue
            img[int(y1) : int(np.ceil(y2)), int(x1) : int(np.ceil(x2))] = COLOURS[sg["label"]]
            lat, lon = local_en_inverse(lat0, lon0, sg["e"], sg["n"])
            rows.append(
                dict(
                    segment=segment,
                    image=f"JPEGImages/{f:06d}.jpg",
                    frame=f,
                    camera_lat=float(cam_lat),
                    camera_lon=float(cam_lon),
                    camera_heading=float(heading[f] % 360),
                    width=width,
                    height=height,
                    **sign(
                        sg["sign_id"],
                        sg["label"],
                        (x1, y1, x2, y2),
                        float(lat),
                        float(lon),
                        sg["side"],
                        sg["assembly"],
                    ),
                )
            )
        images[(segment, f"JPEGImages/{f:06d}.jpg")] = img
    ann = pd.DataFrame(rows)
    for c in ("x1", "y1", "x2", "y2", "camera_heading"):
        ann[c] = ann[c].astype(np.float32)
    ann["frame"] = ann["frame"].astype(np.int32)
    return ann, images


def make_world(n_segments=3, frames=12, n_signs=8, seed=0, **kw):
    """Several scenes, far apart; ``(annotations, images)``."""
    anns, images = [], {}
    for i in range(n_segments):
        a, im = make_scene(f"seg{i}", frames, n_signs, seed + 1000 * i, lat0=LAT0 + 0.05 * i, **kw)
        anns.append(a)
        images.update(im)
    return pd.concat(anns, ignore_index=True), images


def loader(images):
    """``load_image(segment, image)`` over an in-memory dict (InputError when absent)."""
    from signhunter.errors import InputError

    def load(segment, image):
        try:
            return images[(segment, image)]
        except KeyError:
            raise InputError("no such image", f"{segment}/{image}") from None

    return load
