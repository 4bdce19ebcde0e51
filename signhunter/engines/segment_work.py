"""The work of a segment, with no engine in it: what the ray engine's actors and tasks run.

Detection: :func:`plan_jobs` cuts the frames into jobs, one per segment (a run of consecutive
frames of one segment), each with the batches the local engine would form (``chunk_frames``
chunks, ``batch_size`` frames within a chunk), so every frame goes through the network in the
batch it has locally and comes out with the same numbers: a batch that straddles two segments
is run whole by both jobs, each keeping its own frames. :func:`run_job` runs one job with a
loaded model and returns its part (the rows :func:`~signhunter.detect.stage.finish` takes, in
frame order) and its skipped images. The parts of all jobs, in job order, are the local
engine's parts, so ``finish`` gives the local table.

Tracking and condensing: :func:`split_segments` slices a table by segment (sorted by name, as
the stages visit them); :func:`merge_tracks` and :func:`merge_signs` concatenate the per-segment
results and renumber what the stages number across the table (``track_id`` from 0 in the order
tracks start; ``post_id`` in the order of the posts' first sign), giving the local tables.
"""

from __future__ import annotations

import io
import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

# the frames table's columns a job carries (with the image path and its place in the plan)
JOB_COLUMNS = [
    "segment",
    "image",
    "frame",
    "camera_lat",
    "camera_lon",
    "camera_heading",
    "width",
    "height",
]


@dataclass(frozen=True)
class Job:
    """One segment's detection: its frames ``start:stop`` (rows of the frames table) and the
    batches (row numbers) that hold them, some reaching into a neighbouring segment."""

    index: int
    segment: str
    start: int
    stop: int
    batches: tuple[tuple[int, ...], ...]

    @property
    def frames(self) -> int:
        return self.stop - self.start


def local_batches(n: int, chunk_frames: int, batch_size: int) -> list[list[int]]:
    """The batches of the local engine (:func:`signhunter.detect.stage.detect`) over ``n``
    frames: chunks of ``chunk_frames``, each cut into ``batch_size`` frames."""
    out = []
    for s in range(0, n, chunk_frames):
        idx = list(range(s, min(s + chunk_frames, n)))
        out += [idx[b : b + batch_size] for b in range(0, len(idx), batch_size)]
    return out


def plan_jobs(frames: pd.DataFrame, config) -> list[Job]:
    """One job per run of consecutive frames of one segment, in frame order."""
    segments = frames["segment"].astype(str).to_numpy()
    n = len(segments)
    starts = [0] + [i for i in range(1, n) if segments[i] != segments[i - 1]] if n else []
    stops = starts[1:] + [n]
    batches = local_batches(n, config.chunk_frames, config.batch_size)
    jobs, b = [], 0
    for j, (start, stop) in enumerate(zip(starts, stops, strict=True)):
        while b < len(batches) and batches[b][-1] < start:
            b += 1
        mine, k = [], b
        while k < len(batches) and batches[k][0] < stop:
            mine.append(tuple(batches[k]))
            k += 1
        jobs.append(Job(j, str(segments[start]), start, stop, tuple(mine)))
    return jobs


def job_rows(frames: pd.DataFrame, paths: list[str], job: Job) -> pd.DataFrame:
    """What a job's actor is sent: a row per frame of its batches (``JOB_COLUMNS``, ``path``,
    ``row``: the frame's row in the frames table, ``batch``, ``own``: the job's own frame, and
    ``job``)."""
    rows = [i for batch in job.batches for i in batch]
    batch = [k for k, b in enumerate(job.batches) for _ in b]
    out = frames.iloc[rows][JOB_COLUMNS].reset_index(drop=True)
    out["path"] = [paths[i] for i in rows]
    out["row"] = np.asarray(rows, np.int64)
    out["batch"] = np.asarray(batch, np.int64)
    out["own"] = (out["row"] >= job.start) & (out["row"] < job.stop)
    out["job"] = job.index
    return out


def run_job(model, dense, rows: pd.DataFrame, config, offsets_of, device: str = "cpu"):
    """``(part, skipped)`` of one job's rows (:func:`job_rows`): every batch decoded and run
    whole (each dense part beside the previous batch's rest, as ``detect`` runs them:
    :mod:`signhunter.detect.overlap`), the detections of the job's own frames kept, in frame
    order. ``model`` is a loaded SignDetector in eval mode whose candidate threshold is
    ``config.score_threshold``."""
    from signhunter.detect.overlap import overlapped
    from signhunter.detect.stage import FrameImages, _rows

    rows = rows.sort_values(["batch", "row"], kind="stable").reset_index(drop=True)
    classes, two_stage = model.classes, model.two_stage
    sizes = list(zip(rows["width"].astype(int), rows["height"].astype(int), strict=True))
    images = FrameImages(rows["path"].tolist(), sizes)
    own = rows["own"].to_numpy(bool)
    parts, skipped = [], []

    def decoded():  # (good rows, their images on the device) of each batch, in order
        for _, idx in rows.groupby("batch", sort=True).indices.items():
            got = [images[int(i)] for i in idx]
            skipped.extend((images.paths[i], e) for i, img, e in got if img is None and own[i])
            good = [(i, img) for i, img, _ in got if img is not None]
            yield [i for i, _ in good], [img.to(device) for _, img in good]

    for good, outputs in overlapped(model, dense, decoded()):
        kept = [(i, out) for i, out in zip(good, outputs, strict=True) if own[i]]
        if kept:
            frame_rows = rows.iloc[[i for i, _ in kept]]
            outs = [out for _, out in kept]
            parts.append(
                _rows(frame_rows, outs, classes, config.score_threshold, two_stage, offsets_of)
            )
    if not parts:
        return _rows(rows.iloc[[]], [], classes, 0.0, two_stage), skipped
    return pd.concat(parts, ignore_index=True), skipped


def to_bytes(part: pd.DataFrame) -> bytes:
    buf = io.BytesIO()
    part.to_parquet(buf, index=False)
    return buf.getvalue()


def from_bytes(data: bytes) -> pd.DataFrame:
    df = pd.read_parquet(io.BytesIO(data))
    for c in ("segment", "image", "label"):
        if c in df.columns:
            df[c] = df[c].astype(object)
    return df


def result_row(
    job: int, frames: int, part: pd.DataFrame, skipped, pid: int, seconds: float = 0.0
) -> pd.DataFrame:
    """An actor's answer for one job: a single row (the part as Parquet bytes; ``seconds``: the
    job's time in the actor, decoding included)."""
    return pd.DataFrame(
        {
            "job": [int(job)],
            "frames": [int(frames)],
            "seconds": [float(seconds)],
            "part": [to_bytes(part)],
            "skipped": [json.dumps([list(s) for s in skipped])],
            "pid": [int(pid)],
        }
    )


def own_paths(paths: list[str], job: Job) -> list[str]:
    return paths[job.start : job.stop]


# ----------------------------------------------------------------- track and condense


def split_segments(table: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """``(segment, its rows)`` for each segment, sorted by name (as track and condense go)."""
    return [
        (str(seg), table.iloc[idx])
        for seg, idx in table.groupby("segment", sort=True).indices.items()
    ]


def merge_tracks(results: list, method: str, seconds: float):
    """``(tracks, TrackSummary)`` of per-segment ``(tracks, summary)`` in segment order, the
    track ids renumbered as one pass over the whole table numbers them."""
    from signhunter.track.stage import TrackSummary

    tables, offset = [], 0
    summary = TrackSummary(method=method)
    for table, s in results:
        table = table.copy()
        table["track_id"] = table["track_id"].to_numpy(np.int64) + offset
        offset += int(s.tracks)
        tables.append(table)
        summary.detections += s.detections
        summary.tracks += s.tracks
        summary.segments += s.segments
        summary.frames += s.frames
        summary.single_frame_segments += s.single_frame_segments
        summary.skipped_images += list(s.skipped_images)
    summary.seconds = seconds
    return pd.concat(tables, ignore_index=True), summary


def merge_signs(results: list, config):
    """``(signs, CondenseSummary)`` of per-segment condense results (StageResults) in segment
    order, the post ids renumbered across the table (sign ids are the global track ids)."""
    from signhunter.condense.stage import CondenseSummary, fallback_counts

    tables, offset = [], 0
    for r in results:
        table = r.table
        if "post_id" in table.columns and len(table):
            table = table.copy()
            table["post_id"] = table["post_id"].to_numpy(np.int64) + offset
            offset = int(table["post_id"].max()) + 1
        tables.append(table)
    nonempty = [t for t in tables if len(t)] or tables[:1]
    signs = pd.concat(nonempty, ignore_index=True)
    summary = CondenseSummary(
        method=config.method,
        detections=sum(r.summary.detections for r in results),
        tracks=sum(r.summary.tracks for r in results),
        signs=sum(r.summary.signs for r in results),
        dropped=sum(r.summary.dropped for r in results),
        sign_filter=config.sign_filter,
        fallbacks=fallback_counts(signs),
        unread_cues=dict(sum((Counter(r.summary.unread_cues) for r in results), Counter())),
        low=sum(r.summary.low for r in results),
    )
    return signs, summary


def model_dir_arg(model_dir) -> str | None:
    """A model folder as actors are sent it: a path (never the model), None for the shipped."""
    return None if model_dir is None else str(Path(model_dir))
