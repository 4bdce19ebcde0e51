"""The roads and surveys of a synthetic world, no pixels: each segment's road, its posts and
scenery, and each survey year's inventory, drive and recorded poses.

Per road (segment index ``i``) and survey year ``k`` the random streams are independent
``SeedSequence([seed, i, stream, k])`` generators (``stream`` one of the keys below), so the
road and its first inventory do not depend on how a year was driven.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from pyproj import Transformer

from signhunter.synth.camera import Camera
from signhunter.synth.config import ENVIRONMENTS, SynthConfig
from signhunter.synth.drive import MAX_SPEED, simulate_drive
from signhunter.synth.noise import recorded_offsets
from signhunter.synth.posts import evolve_posts, place_posts
from signhunter.synth.roads import Road, build_road, get_environment
from signhunter.synth.scene import SignArrays, sign_arrays
from signhunter.synth.scenery import place_cars, place_scenery
from signhunter.synth.world import Post, Scenery

ROAD, YEAR, DRIVE, RENDER, BACKDROP, LAYOUT = 0, 1, 2, 3, 4, 99


def rng_for(seed: int, *key: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, *key]))


def environments_for(cfg: SynthConfig) -> list[str]:
    """The environment of each segment, drawn from ``cfg.mix`` (town/rural/highway weights) with
    the seed; a mixed world of 3+ segments has each environment of positive weight at least once
    (in a random order), the rest drawn by weight."""
    if cfg.environment != "mixed":
        return [cfg.environment] * cfg.segments
    rng = rng_for(cfg.seed, LAYOUT)
    names = list(ENVIRONMENTS)
    p = np.asarray(cfg.mix, dtype=np.float64)
    p = p / p.sum()
    sure = [n for n, w in zip(names, p, strict=True) if w > 0] if cfg.segments >= 3 else []
    extra = [names[int(i)] for i in rng.choice(len(names), size=cfg.segments - len(sure), p=p)]
    envs = sure + extra
    return [envs[int(i)] for i in rng.permutation(len(envs))]


@dataclass
class RoadWorld:
    index: int
    name: str
    road: Road
    origin: tuple[float, float]  # lat, lon of the local tangent plane's origin
    to_wgs84: Transformer
    posts: list[Post]
    scenery: Scenery


def build_road_world(cfg: SynthConfig, index: int, env_name: str) -> RoadWorld:
    rng = rng_for(cfg.seed, index, ROAD)
    env = get_environment(env_name)
    lat0 = float(rng.uniform(43.0, 45.0))  # Vermont-like latitudes
    lon0 = float(rng.uniform(-73.4, -71.5))
    length = 45.0 + cfg.frames * min(env.speed_kmh[1] / 3.6 * 1.1, MAX_SPEED) + 180.0
    road = build_road(env, length, rng)
    posts = place_posts(road, rng)
    scenery = place_scenery(road, posts, rng)
    tr = Transformer.from_crs(
        f"+proj=aeqd +lat_0={lat0!r} +lon_0={lon0!r} +ellps=WGS84 +units=m",
        "EPSG:4326",
        always_xy=True,
    )
    return RoadWorld(index, f"seg_{index:03d}", road, (lat0, lon0), tr, posts, scenery)


@dataclass
class Survey:
    """One survey (year) of one road: what stands there and how it was driven."""

    world: RoadWorld
    year: int
    k: int
    segment: str  # the segment's name as the reader sees it (relative to OUT)
    posts: list[Post]
    removed: list[Post]
    ids: dict[tuple[int, int], str]
    signs: SignArrays
    cars: tuple
    plates: tuple
    drive: object
    cameras: list[Camera]
    poses: pd.DataFrame
    weather: object
    sign_rows: list[dict] = field(default_factory=list)


def to_latlon(world: RoadWorld, xy) -> tuple[float, float]:
    lon, lat = world.to_wgs84.transform(float(xy[0]), float(xy[1]))
    return float(lat), float(lon)


def _ids_for(world: RoadWorld, posts: list[Post]):
    ids, latlon = {}, {}
    for p in posts:
        lat, lon = to_latlon(world, world.road.point(p.s, p.d))
        latlon[p.post_id] = (lat, lon)
        for sp in p.signs:
            prefix = f"{sp.slot}_" if len(p.signs) > 1 else ""
            ids[(p.post_id, sp.slot)] = f"{prefix}{sp.code}_{lat:.5f}_{lon:.5f}"
    return ids, latlon


def surveys(cfg: SynthConfig, world: RoadWorld) -> Iterator[Survey]:
    """The road's surveys, year after year, each with its inventory changes and its drive."""
    from signhunter.synth.render import pick_weather

    posts, removed = world.posts, []
    ids, latlon = _ids_for(world, posts)
    for k in range(cfg.years):
        year = cfg.first_year + k
        if k > 0:
            rng_y = rng_for(cfg.seed, world.index, YEAR, k)
            posts, removed = evolve_posts(
                posts,
                world.road,
                rng_y,
                cfg.p_removed,
                cfg.p_moved,
                cfg.p_replaced,
                cfg.p_added,
                cfg.moved_m,
                ids,
            )
            prev_ids = ids
            ids, latlon = _ids_for(world, posts)
            for p in removed:
                for sp in p.signs:
                    ids[(p.post_id, sp.slot)] = prev_ids[(p.post_id, sp.slot)]
        rng = rng_for(cfg.seed, world.index, DRIVE, k)
        env = world.road.environment
        lane = float(env.car_d[min(k, len(env.car_d) - 1)]) if k else float(env.car_d[0])
        drive = simulate_drive(
            world.road,
            cfg.frames,
            rng,
            start_s=float(rng.uniform(40.0, 50.0)),
            speed_scale=float(rng.uniform(0.9, 1.08)) if k else 1.0,
            lane_d=lane,
        )
        cars, plates = place_cars(world.road, rng)
        weather = pick_weather(rng)
        segment = world.name if cfg.years == 1 else f"{year}/{world.name}"
        cams, poses = _poses(cfg, world, drive, rng, segment, year)
        signs = sign_arrays(posts, world.road, ids, latlon)
        yield Survey(
            world,
            year,
            k,
            segment,
            posts,
            removed,
            ids,
            signs,
            cars,
            plates,
            drive,
            cams,
            poses,
            weather,
        )


def _poses(cfg: SynthConfig, world: RoadWorld, drive, rng, segment: str, year: int):
    road = world.road
    n = len(drive.s)
    xy = road.point(drive.s, drive.d)
    heading = road.heading_at(drive.s)
    yaw = rng.normal(0.0, 0.3, size=n)  # the car is never perfectly aligned with its lane
    pitch = np.convolve(
        rng.normal(0.0, cfg.pitch_sd_deg * 1.7, size=n + 2), np.ones(3) / 3, "valid"
    )
    true_heading = (heading + yaw) % 360.0
    err_xy, err_h = recorded_offsets(
        drive.time,
        rng,
        cfg.gps_bias_m,
        cfg.gps_bias_tau_s,
        cfg.gps_jitter_m,
        cfg.heading_bias_deg,
        cfg.heading_bias_tau_s,
        cfg.heading_jitter_deg,
    )
    lon_t, lat_t = world.to_wgs84.transform(xy[:, 0], xy[:, 1])
    rec = xy + err_xy
    lon_r, lat_r = world.to_wgs84.transform(rec[:, 0], rec[:, 1])
    cams = [
        Camera(
            cfg.width,
            cfg.height,
            cfg.hfov_deg,
            (float(xy[i, 0]), float(xy[i, 1]), cfg.camera_height_m + float(rng.normal(0, 0.01))),
            float(true_heading[i]),
            float(pitch[i]),
        )
        for i in range(n)
    ]
    spacing = np.concatenate([[np.nan], np.hypot(*np.diff(xy, axis=0).T)])
    poses = pd.DataFrame(
        {
            "segment": segment,
            "road": world.name,
            "year": np.int32(year),
            "frame": np.arange(n, dtype=np.int32),
            "image": [f"JPEGImages/{i:06d}.jpg" for i in range(n)],
            "environment": road.environment.name,
            "time_s": drive.time,
            "s_m": drive.s,
            "speed_mps": drive.speed,
            "spacing_m": spacing,
            "stopped": drive.stopped,
            "east_m": xy[:, 0],
            "north_m": xy[:, 1],
            "true_lat": np.asarray(lat_t, dtype=np.float64),
            "true_lon": np.asarray(lon_t, dtype=np.float64),
            "true_heading": true_heading,
            "camera_lat": np.asarray(lat_r, dtype=np.float64),
            "camera_lon": np.asarray(lon_r, dtype=np.float64),
            "camera_heading": (true_heading + err_h) % 360.0,
            "pitch_deg": pitch,
        }
    )
    return cams, poses
