"""The synthetic world, end to end: ``generate(config, out_dir, progress) -> SynthSummary``.

Per road (segment index ``i``) and survey year ``k`` the random streams are independent
``SeedSequence([seed, i, stream, k])`` generators, so the road and its first inventory do not
depend on how a year was driven (the roads and surveys: :mod:`.surveys`), and the annotations
do not depend on whether pixels are drawn:
:func:`simulate` yields the same geometry and annotations with ``render=False`` (tests use it
for long worlds).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import pandas as pd

from signhunter.synth.annotate import sign_views
from signhunter.synth.config import SynthConfig
from signhunter.synth.scene import build_scene
from signhunter.synth.surveys import (
    BACKDROP,
    RENDER,
    Survey,
    build_road_world,
    environments_for,
    rng_for,
    surveys,
    to_latlon,
)
from signhunter.synth.world import Scenery

NO_SCENERY = Scenery((), (), (), (), ())  # a backdrop world: the photograph is the world


@dataclass
class FrameResult:
    frame: int
    objects: list[dict]
    views: list
    image: np.ndarray | None


def frames(cfg: SynthConfig, sv: Survey, render: bool) -> Iterator[FrameResult]:
    """The survey's frames: annotated objects, every candidate's view, and the picture."""
    renderer = None
    rng_r = rng_for(cfg.seed, sv.world.index, RENDER, sv.k)
    scenery, cars, photos = sv.world.scenery, sv.cars, None
    if cfg.backgrounds:
        from signhunter.synth.backgrounds import load_backgrounds

        scenery, cars = NO_SCENERY, ()
        photos = load_backgrounds(cfg.backgrounds) if render else None
        rng_b = rng_for(cfg.seed, sv.world.index, BACKDROP, sv.k)
    if render:
        from signhunter.synth.render import Renderer

        renderer = Renderer(
            sv.world.road,
            sv.signs,
            scenery,
            sv.plates,
            cfg.width,
            cfg.height,
            cfg.hfov_deg,
            sv.weather,
            int(rng_r.integers(0, 2**31 - 1)),
        )
    for i, cam in enumerate(sv.cameras):
        scene = build_scene(cam, sv.signs, sv.posts, scenery, cars, sv.plates, sv.world.road)
        views = sign_views(scene, sv.signs, cfg)
        objects = []
        for v in views:
            if not v.annotated:
                continue
            j = v.sign
            x1, y1, x2, y2 = v.box
            objects.append(
                {
                    "sign_id": sv.signs.sign_id[j],
                    "label": sv.signs.code[j],
                    "x1": x1,
                    "y1": y1,
                    "x2": x2,
                    "y2": y2,
                    "lat": float(sv.signs.lat[j]),
                    "lon": float(sv.signs.lon[j]),
                    "side": sv.signs.side[j],
                    "assembly": bool(sv.signs.assembly[j]),
                    "distance_m": v.distance_m,
                }
            )
        image = None
        if renderer is not None and photos is not None:
            image, more = _into_photo(renderer, scene, photos, cfg, float(sv.drive.speed[i]), rng_b)
            objects += more
        elif renderer is not None:
            image = renderer.render(scene, float(sv.drive.s[i]), float(sv.drive.speed[i]), rng_r)
        yield FrameResult(i, objects, views, image)


def _into_photo(renderer, scene, photos, cfg: SynthConfig, speed: float, rng):
    """A frame drawn into a photograph of ``photos`` drawn by ``rng``: ``(image, the
    photograph's own signs as box-only objects)``."""
    from signhunter.io.images import read_image
    from signhunter.synth.backgrounds import cover, photo_objects

    k = int(rng.integers(len(photos)))
    photo, boxes, keep = cover(
        read_image(photos.paths[k]), photos.boxes[k], cfg.width, cfg.height, rng
    )
    image, alpha = renderer.render_into(scene, photo, speed, rng)
    name = photos.paths[k].name
    return image, photo_objects(boxes, photos.labels[k], photos.ignore[k], keep, alpha, name)


def _view_rows(sv: Survey, fr: FrameResult) -> list[dict]:
    return [
        {
            "segment": sv.segment,
            "year": sv.year,
            "frame": fr.frame,
            "sign_id": sv.signs.sign_id[v.sign],
            "label": sv.signs.code[v.sign],
            "distance_m": v.distance_m,
            "bearing_deg": v.bearing_deg,
            "facing_angle_deg": v.facing_angle_deg,
            "x1": v.box[0],
            "y1": v.box[1],
            "x2": v.box[2],
            "y2": v.box[3],
            "visible_fraction": v.visible_fraction,
            "occluded_fraction": v.occluded_fraction,
            "reason": v.reason,
            "annotated": v.annotated,
        }
        for v in fr.views
    ]


def _sign_rows(sv: Survey, views: pd.DataFrame) -> list[dict]:
    """Every physical sign of the survey (and those removed since last year), with its change."""
    stats = {}
    if len(views):
        for sid, g in views.groupby("sign_id", sort=True):
            ann = g[g["annotated"]]
            stats[sid] = (
                len(ann),
                int(ann["frame"].min()) if len(ann) else -1,
                int(ann["frame"].max()) if len(ann) else -1,
                Counter(g["reason"]).most_common(1)[0][0],
            )
    rows = []
    road = sv.world.road
    for present, group in ((True, sv.posts), (False, sv.removed)):
        for p in group:
            lat, lon = to_latlon(sv.world, road.point(p.s, p.d))
            for n, sp in enumerate(p.signs):
                sid = sv.ids[(p.post_id, sp.slot)]
                prev = p.previous[n] if p.previous else None
                if p.change == "replaced":
                    change = "replaced" if prev != sid else "unchanged"
                else:
                    change = p.change
                n_ann, first, last, reason = stats.get(sid, (0, -1, -1, "never_in_range"))
                rows.append(
                    {
                        "sign_id": sid,
                        "segment": sv.segment,
                        "road": sv.world.name,
                        "year": sv.year,
                        "label": sp.code,
                        "lat": lat,
                        "lon": lon,
                        "side": p.side,
                        "assembly": len(p.signs) > 1,
                        "post_id": p.post_id,
                        "slot": sp.slot,
                        "facing_deg": p.facing_deg,
                        "serves": p.serves,
                        "s_m": p.s,
                        "offset_m": p.d,
                        "bottom_m": sp.dz - sp.height_m / 2,
                        "width_m": sp.width_m,
                        "height_m": sp.height_m,
                        "change": change,
                        "previous_sign_id": prev if prev != sid or change != "unchanged" else sid,
                        "present": present,
                        "n_annotations": n_ann if present else 0,
                        "annotated": bool(present and n_ann > 0),
                        "first_frame": first,
                        "last_frame": last,
                        "not_annotated_reason": ""
                        if (present and n_ann)
                        else (reason if present else "removed"),
                    }
                )
    return rows


@dataclass(frozen=True)
class SynthSummary:
    out_dir: str
    segments: int
    surveys: int
    frames: int
    annotations: int
    distinct_signs: int
    classes: int
    environments: dict
    seconds: float

    @property
    def frames_per_second(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else float("inf")


Progress = Callable[[int, int, str], None]


def simulate(
    cfg: SynthConfig, render: bool = False, progress: Progress | None = None
) -> Iterator[tuple[Survey, FrameResult]]:
    """Every frame of every survey of the world, in order (segment, year, frame)."""
    total = cfg.segments * cfg.years * cfg.frames
    done = 0
    for index, env in enumerate(environments_for(cfg)):
        world = build_road_world(cfg, index, env)
        for sv in surveys(cfg, world):
            for fr in frames(cfg, sv, render):
                yield sv, fr
                done += 1
                if progress:
                    progress(done, total, sv.segment)


def world_tables(cfg: SynthConfig) -> dict[str, pd.DataFrame]:
    """The truth of a world, nothing drawn or written: annotations, signs, poses, views."""
    return _collect(cfg, None, None)


def _collect(cfg: SynthConfig, out: Path | None, progress: Progress | None) -> dict:
    from signhunter.synth.writer import SegmentWriter

    ann_rows, all_views, sign_rows, pose_frames = [], [], [], []
    writer, current = None, None
    cur_views: list[dict] = []
    render = out is not None and cfg.render
    params = [int(cv2.IMWRITE_JPEG_QUALITY), int(cfg.jpeg_quality)]

    def finish(sv):
        vdf = pd.DataFrame(cur_views)
        sign_rows.extend(_sign_rows(sv, vdf))
        all_views.extend(cur_views)
        pose_frames.append(sv.poses)
        if writer is not None:
            writer.commit()

    try:
        for sv, fr in simulate(cfg, render=render, progress=progress):
            if current is not sv:
                if current is not None:
                    finish(current)
                current, cur_views = sv, []
                writer = SegmentWriter(out / sv.segment) if out is not None else None
            pose = sv.poses.iloc[fr.frame]
            stem = f"{fr.frame:06d}"
            for o in fr.objects:
                ann_rows.append(
                    {
                        "segment": sv.segment,
                        "image": f"JPEGImages/{stem}.jpg",
                        "frame": fr.frame,
                        "camera_lat": pose["camera_lat"],
                        "camera_lon": pose["camera_lon"],
                        "camera_heading": pose["camera_heading"],
                        "width": cfg.width,
                        "height": cfg.height,
                        **o,
                        "year": sv.year,
                    }
                )
            cur_views.extend(_view_rows(sv, fr))
            if writer is not None:
                from signhunter.io.arts_xml import annotation_xml

                xml = annotation_xml(
                    f"{stem}.jpg",
                    cfg.width,
                    cfg.height,
                    float(pose["camera_lat"]),
                    float(pose["camera_lon"]),
                    float(pose["camera_heading"]),
                    fr.objects,
                )
                if fr.image is not None:
                    ok, buf = cv2.imencode(
                        ".jpg", cv2.cvtColor(fr.image, cv2.COLOR_RGB2BGR), params
                    )
                    jpeg = buf.tobytes()
                else:
                    jpeg = _blank_jpeg(cfg)
                writer.write_frame(stem, jpeg, xml)
        if current is not None:
            finish(current)
            writer = None
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    return {
        "annotations": pd.DataFrame(ann_rows),
        "signs": pd.DataFrame(sign_rows),
        "poses": pd.concat(pose_frames, ignore_index=True) if pose_frames else pd.DataFrame(),
        "views": pd.DataFrame(all_views),
    }


def _blank_jpeg(cfg: SynthConfig) -> bytes:
    ok, buf = cv2.imencode(".jpg", np.zeros((cfg.height, cfg.width, 3), np.uint8))
    return buf.tobytes()


def generate(
    cfg: SynthConfig, out_dir: str | Path, progress: Progress | None = None, overwrite: bool = False
) -> SynthSummary:
    """Write the world of ``cfg`` under ``out_dir`` (ARTS segments + ``truth/`` + ``synth.json``).

    Same config, same bytes. ``progress(done, total, segment)`` is called after every frame.
    """
    from signhunter.synth.writer import prepare_out, write_json
    from signhunter.tables import empty_frame, write_table

    out = Path(out_dir)
    prepare_out(out, overwrite)
    t0 = time.perf_counter()
    tables = _collect(cfg, out, progress)
    seconds = time.perf_counter() - t0
    meta = {"synth": cfg.to_dict()}
    (out / "truth").mkdir(parents=True, exist_ok=True)
    for name in ("signs", "poses", "views", "annotations"):
        kind, df = f"truth_{name}", tables[name]
        if df.empty and not len(df.columns):  # nothing of that kind in the world
            df = empty_frame(kind)
        write_table(df, out / "truth" / f"{name}.parquet", kind, meta)
    write_json(
        out / "synth.json",
        {
            "config": cfg.to_dict(),
            "environments": environments_for(cfg),
            "layout": "ARTS v2 (Annotations/*.xml + JPEGImages/*.jpg)",
        },
    )
    ann = tables["annotations"]
    envs = Counter(environments_for(cfg))
    return SynthSummary(
        out_dir=str(out),
        segments=cfg.segments,
        surveys=cfg.segments * cfg.years,
        frames=cfg.segments * cfg.years * cfg.frames,
        annotations=len(ann),
        distinct_signs=int(ann["sign_id"].nunique()) if len(ann) else 0,
        classes=int(ann["label"].nunique()) if len(ann) else 0,
        environments=dict(sorted(envs.items())),
        seconds=seconds,
    )
