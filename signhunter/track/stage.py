"""The ``track`` stage: detections in, tracks out (paper, Methods, Multi-Object Tracker).

For each segment the frames are visited in order. The detections of the current frame are
matched against the *tail* (last detection) of every live track; a track is live while its
tail is at most ``max_gap + 1`` frames back (``max_gap`` missed frames; frame numbers, so
frames without any detection count as missed). The cost of a pair is the tracker's cost between
the tail and the detection (for the learned tracker: the network's output on that pair of
detections, the network having been trained on pairs up to ``max_gap + 1`` frames apart) plus
``gap_penalty`` per missed frame, so a track seen in the previous frame wins a tie.
:func:`signhunter.assignment.assign` pairs them one-to-one; pairs over the cutoff (0.7) are
never joined: they split. Unpaired detections start new tracks. With ``max_gap = 0`` this is
exactly the paper's consecutive-frame tracker.

Beyond the paper, four steps resolve what a pairwise cost cannot (docs/tracker.md): before
each frame's pairing a pair's cost is lowered where the tail's box, moved by the image's own
motion since its frame, lands on the detection (:mod:`signhunter.track.motion`), and a pair
whose change of direction a sign standing still cannot show from the two camera positions is
refused (:mod:`signhunter.track.parallax`); after the
pairing the members of one assembly are re-dealt so that the plates of a post keep the order
they stood in (:mod:`signhunter.track.assembly`); and after a segment's frames its pieces of
one sign are stitched (:mod:`signhunter.track.stitch`). Opt-in (``TrackConfig.high_score``),
detections under the high score only continue tracks: after each frame's pairing, the live
tracks it left unpaired are paired with the frame's low detections, and at the end each
track's start is carried back through the low detections before it (ByteTrack's two
pairings, Zhang et al., ECCV 2022); the table marks them ``low`` and drops those no track
took (counted).

``load_image(segment, image) -> array`` is the only I/O, passed in; an image that cannot be
read (InputError) is a counted skip: the learned tracker then sees zero crops for that frame's
detections (it was trained with a share of zero crops, so it decides on geometry, class and
snapshot) and the summary names the file.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from signhunter.assignment import assign
from signhunter.errors import ConfigError, InputError, SchemaError
from signhunter.metadata import track_metadata
from signhunter.stages import Progress, StageResult
from signhunter.tables import DETECTIONS, empty_frame, require_positions, to_arrow, to_pandas
from signhunter.track.assembly import LayoutMemory, frame_assemblies, repair
from signhunter.track.config import TrackConfig
from signhunter.track.features import det_arrays, stack_ranks
from signhunter.track.images import image_loader, with_image_sizes
from signhunter.track.motion import with_motion
from signhunter.track.parallax import with_parallax
from signhunter.track.stitch import stitch_pieces
from signhunter.track.trackers import SegmentContext, Tracker, get_tracker


@dataclass
class TrackSummary:
    method: str
    detections: int = 0
    tracks: int = 0
    segments: int = 0
    frames: int = 0
    single_frame_segments: int = 0
    stitched: int = 0
    low_unpaired: int = 0  # low detections (TrackConfig.high_score) no track took: dropped
    skipped_images: list = field(default_factory=list)
    seconds: float = 0.0

    @property
    def detections_per_second(self) -> float:
        return self.detections / self.seconds if self.seconds > 0 else float("inf")

    def as_dict(self) -> dict:
        return {
            "method": self.method,
            "detections": self.detections,
            "tracks": self.tracks,
            "segments": self.segments,
            "frames": self.frames,
            "single_frame_segments": self.single_frame_segments,
            "stitched": self.stitched,
            "low_unpaired": self.low_unpaired,
            "skipped_images": len(self.skipped_images),
            "seconds": round(self.seconds, 3),
        }


def check_detections(df: pd.DataFrame, source: str = "<detections>") -> pd.DataFrame:
    """The detections checked against the declared schema (SchemaError naming what is off)."""
    if "track_id" in df.columns:
        raise SchemaError(
            "has a track_id column: this is a 'tracks' table (already tracked); "
            "track reads a 'detections' table",
            source,
        )
    missing = [c for c in DETECTIONS.names if c not in df.columns]
    if missing:
        raise SchemaError(
            f"missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} of the "
            "'detections' table (is this the output of another stage?)",
            source,
        )
    out = to_pandas(to_arrow(df, DETECTIONS, source))
    require_positions(out, "track", source)
    out.attrs = dict(df.attrs)
    if out["detection_id"].duplicated().any():
        first = int(out.loc[out["detection_id"].duplicated(), "detection_id"].iloc[0])
        raise SchemaError(
            f"detection_id values repeat (first: {first}); expected unique ids", source
        )
    missing_segment = int(out["segment"].isna().sum())
    if missing_segment:  # a row of no segment could never join a track
        raise SchemaError(
            f"segment is null in {missing_segment} row(s); every detection needs its segment",
            source,
        )
    return out


def track(
    detections: pd.DataFrame,
    config: TrackConfig = TrackConfig(),
    load_image: Callable[[str, str], np.ndarray] | None = None,
    progress: Progress | None = None,
    tracker: Tracker | None = None,
    source: str = "<detections>",
    upstream: dict | None = None,
    data: Path | None = None,
) -> StageResult[TrackSummary]:
    """The ``track`` stage: the tracks of ``detections`` (a DETECTIONS DataFrame), every
    column plus ``track_id``, with the summary and the table's metadata.

    Rows come back sorted by segment, frame, detection_id; ``track_id`` is unique in the
    table, numbered from 0 in the order tracks start. ``tracker`` overrides ``config.method``
    (e.g. a learned tracker holding an already loaded network). ``upstream``: the detections'
    metadata (default: ``detections.attrs``, as :func:`~signhunter.tables.read_table` leaves
    it), kept in the tracks' and naming the segments' folders; a tracker that looks at crops
    reads them from there (or from ``data``, :class:`~signhunter.io.segments.SegmentFolders`)
    unless ``load_image`` is given. ``progress(done, total)`` counts detections.
    """
    if upstream is None:
        upstream = dict(detections.attrs.get("signhunter") or {})
    if upstream.get("table") not in (None, "detections"):
        raise SchemaError(
            f"this is a {upstream['table']!r} table; track reads a 'detections' table", source
        )
    tracker = tracker or get_tracker(config.method, config)
    if tracker.needs_images and load_image is None and len(detections):
        detections, load_image = _images_of(detections, upstream, data, source)
    tracks, summary = _assign(detections, config, load_image, progress, tracker, source)
    return StageResult("track", tracks, summary, track_metadata(upstream, config))


def _images_of(detections: pd.DataFrame, upstream: dict, data: Path | None, source: str):
    """``(detections with image sizes, load_image)`` from the segment folders the metadata
    names (or ``data``); a ConfigError when no folder is known."""
    roots = upstream.get("segments") or {}
    roots = roots if isinstance(roots, dict) else {}
    load, known = image_loader(roots, data)
    if not known:
        raise ConfigError(
            f"{source}: the detections do not say where their images are; give --data DIR "
            "(or --method geometric, which needs no images)"
        )
    if "width" not in detections.columns:
        detections = with_image_sizes(detections, roots, data)
    return detections, load


def _assign(detections, config, load_image, progress, tracker, source):
    """``(tracks, summary)``: the tracker over every segment's frames, in order."""
    start = time.perf_counter()
    df = check_detections(detections, source)
    summary = TrackSummary(method=tracker.name)
    if len(df) == 0:
        out = empty_frame("tracks")
        for c in df.columns:
            if c not in out.columns:
                out[c] = df[c]
        summary.seconds = time.perf_counter() - start
        return out, summary
    df = df.sort_values(["segment", "frame", "detection_id"], kind="stable").reset_index(drop=True)
    track_ids = np.full(len(df), -1, np.int64)
    low = _low_rows(df, config.high_score)
    done, offset = 0, 0
    for segment, seg_rows in df.groupby("segment", sort=True).indices.items():

        def frame_done(n, tracks, _before=done, _offset=offset):
            if progress:
                progress(_before + n, len(df), f"{_offset + tracks} tracks")

        local = _segment_tracks(
            df.iloc[seg_rows],
            low[seg_rows],
            str(segment),
            config,
            load_image,
            tracker,
            summary,
            frame_done,
        )
        track_ids[seg_rows] = np.where(local >= 0, local + offset, -1)
        offset += int(local.max()) + 1
        done += len(seg_rows)
    kept = track_ids >= 0  # a low detection no track took is dropped (counted in the summary)
    out = df[kept].reset_index(drop=True)
    out["track_id"] = pd.factorize(track_ids[kept])[0].astype(np.int64)  # 0.. in order of start
    if config.high_score > 0:  # which rows are low: condense places a sign by its high ones
        out["low"] = low[kept]
    summary.detections = len(out)
    summary.tracks = int(out["track_id"].nunique())
    summary.seconds = time.perf_counter() - start
    return out, summary


def _segment_tracks(seg, low, segment, config, load_image, tracker, summary, frame_done):
    """Track ids (0.., a chain of stitched pieces under its first piece's id; -1 for a low
    detection left unpaired, which the table drops) of one segment's detections ``seg``
    (sorted by frame; ``low``: which of them are low): the frame-to-frame pass, assembly
    order kept, the low detections' second pairing, then stitching. ``frame_done(detections
    done, tracks so far)`` after each frame."""
    frames = seg["frame"].to_numpy(np.int64)
    uniq = np.unique(frames)
    key = np.searchsorted(uniq, frames)
    dets = det_arrays(seg, tracker.classes, config.image_width, config.image_height, key)
    if low.any():  # a high box's place in a stack is among the high boxes of its frame alone
        rank, size = stack_ranks(dets.box, np.where(low, key + len(uniq), key))
        dets.stack_rank = np.where(low, dets.stack_rank, rank)
        dets.stack_size = np.where(low, dets.stack_size, size)
    bounds = np.searchsorted(key, np.arange(len(uniq) + 1))  # frame k: rows bounds[k]:bounds[k+1]
    spans = [np.arange(bounds[k], bounds[k + 1]) for k in range(len(uniq))]
    # a frame's high detections: what is paired first, and what snapshots and motion read
    frame_rows = {k: rows[~low[rows]] for k, rows in enumerate(spans)}
    low_rows = {k: rows[low[rows]] for k, rows in enumerate(spans)}
    images = seg["image"].to_numpy(object)

    def load_frame(k):
        if load_image is None:
            return None
        try:
            return load_image(segment, str(images[bounds[k]]))
        except InputError as err:
            summary.skipped_images.append(str(err))
            return None

    ctx = SegmentContext(dets, frame_rows, load_frame if tracker.needs_images else None)
    summary.segments += 1
    summary.frames += len(uniq)
    summary.single_frame_segments += int(len(uniq) == 1)

    def pair_cost(tails, tail_frames, f, cur):
        """The cost of continuing each tail with each of the rows ``cur`` at frame ``f``."""
        cost = np.asarray(tracker.cost(tails, cur, ctx), np.float64)
        cost = with_motion(
            cost,
            dets.box[tails],
            tail_frames,
            dets.box[cur],
            lambda lf: dets.box[frame_rows[int(np.searchsorted(uniq, lf))]],
            config.motion_weight,
            config.motion_support,
        )
        cost = cost + config.gap_penalty * (f - tail_frames - 1)[:, None]
        return _gated(cost, dets.take(tails), dets.take(cur), config)

    # live tracks: parallel lists of track id, tail row, tail frame number
    live_id: list[int] = []
    live_tail: list[int] = []
    live_frame: list[int] = []
    local = np.full(len(seg), -1, np.int64)
    layout = LayoutMemory()
    next_id = 0
    for k, f in enumerate(uniq):
        cur = frame_rows[k]
        keep = [i for i, lf in enumerate(live_frame) if f - lf <= config.max_gap + 1]
        live_id = [live_id[i] for i in keep]
        live_tail = [live_tail[i] for i in keep]
        live_frame = [live_frame[i] for i in keep]
        groups = frame_assemblies(dets.box[cur]) if config.assemblies and len(cur) else None
        rows, cols = np.zeros(0, np.int64), np.zeros(0, np.int64)
        if live_tail and len(cur):
            cost = pair_cost(np.asarray(live_tail), np.asarray(live_frame), f, cur)
            rows, cols = assign(cost, config.cutoff)
            if groups is not None:
                tails = live_id.__getitem__
                cols = repair(rows, cols, cost, config.cutoff, tails, dets.box[cur], groups, layout)
        matched = set()
        for r, c in zip(rows, cols, strict=True):
            local[cur[c]] = live_id[r]
            live_tail[r] = int(cur[c])
            live_frame[r] = int(f)
            matched.add(int(c))
        waiting = [i for i, lf in enumerate(live_frame) if lf < f]  # live, left unpaired
        for c in range(len(cur)):
            if c not in matched:
                local[cur[c]] = next_id
                live_id.append(next_id)
                live_tail.append(int(cur[c]))
                live_frame.append(int(f))
                next_id += 1
        if groups is not None:
            layout.record(local[cur], dets.box[cur], groups)
        if waiting and len(low_rows[k]):
            tails = np.asarray([live_tail[i] for i in waiting])
            both = np.concatenate([cur, low_rows[k]])  # the frame's motion votes on all boxes
            cost = pair_cost(tails, np.asarray([live_frame[i] for i in waiting]), f, both)
            rows, cols = assign(cost[:, len(cur) :], config.low_cutoff)
            for r, c in zip(rows, cols, strict=True):
                i = waiting[r]
                local[low_rows[k][c]] = live_id[i]
                live_tail[i] = int(low_rows[k][c])
                live_frame[i] = int(f)
        frame_done(int(bounds[k + 1]), next_id)
    if config.low_backward and low.any():
        _extend_back(local, frames, low_rows, uniq, dets, ctx, tracker, config)
    summary.low_unpaired += int((local[low] < 0).sum())
    kept = np.flatnonzero(~low)  # pieces are stitched by their high detections
    if config.stitch_radius_m > 0 and len(kept):
        before = local.copy()
        local[kept], joins = stitch_pieces(
            local[kept],
            frames[kept],
            dets.lat[kept],
            dets.lon[kept],
            seg["forward_m"].to_numpy(np.float64)[kept],
            dets.label[kept],
            seg["score"].to_numpy(np.float64)[kept],
            layout,
            config.stitch_radius_m,
            config.stitch_gap,
        )
        summary.stitched += joins
        piece = dict(zip(before[kept].tolist(), local[kept].tolist(), strict=False))
        taken = np.flatnonzero(low & (before >= 0))
        local[taken] = [piece[int(t)] for t in before[taken]]
    return local


def _gated(cost, a, b, config: TrackConfig) -> np.ndarray:
    """``cost`` (a x b, a the earlier detections) with the parallax gate's refusals, when on."""
    if not config.parallax_gate:
        return cost
    return with_parallax(
        cost,
        a,
        b,
        config.parallax_slack_m,
        config.parallax_range_factor,
        config.parallax_tolerance_deg,
        config.parallax_heading_jump_deg,
    )


def _low_rows(df: pd.DataFrame, high_score: float) -> np.ndarray:
    """Which rows of ``df`` are low: their "a sign is here" score under ``high_score``."""
    if high_score <= 0:
        return np.zeros(len(df), bool)
    from signhunter.detect.stage import sign_here_score

    return sign_here_score(df).to_numpy(np.float64) < high_score


def _extend_back(local, frames, low_rows, uniq, dets, ctx, tracker, config):
    """Each track's start carried back through the low detections before it, in place: frame
    by frame from the last, the unpaired low detections of a frame paired with the first
    detections of the tracks that start at most ``max_gap + 1`` frames later (the tracker's
    cost with the earlier detection first, the gap penalty and the parallax gate; no motion
    term, which reads forward), at ``low_cutoff``. A far sign scores low until it is near, so
    its first sightings come before the first high one."""
    kept = np.flatnonzero(local >= 0)
    heads: dict[int, int] = {}  # track id -> its first row
    for r in kept[::-1]:
        heads[int(local[r])] = int(r)
    for k in range(len(uniq) - 1, -1, -1):
        f = uniq[k]
        cand = low_rows[k][local[low_rows[k]] < 0]
        ids = [t for t, r in heads.items() if 0 < frames[r] - f <= config.max_gap + 1]
        if not len(cand) or not ids:
            continue
        head_rows = np.asarray([heads[t] for t in ids])
        cost = np.asarray(tracker.cost(cand, head_rows, ctx), np.float64)
        cost = cost + config.gap_penalty * (frames[head_rows] - f - 1)[None, :]
        cost = _gated(cost, dets.take(cand), dets.take(head_rows), config)
        rows, cols = assign(cost, config.low_cutoff)
        for r, c in zip(rows, cols, strict=True):
            local[cand[r]] = ids[c]
            heads[ids[c]] = int(cand[r])
