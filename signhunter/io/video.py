"""Frames sampled from a video and placed on its GPS track: a frames-table segment.

The video is decoded once, in order, with PyAV, one frame held at a time. A frame is sampled
every ``every_s`` seconds of video (the paper's one frame a second) or every ``every_m``
metres of travel; its position and heading are the track's at the frame's time (linear in
time; the heading on the circle, from the track's own where it has one, else the bearing of
travel). Video time becomes track time by the video's clock:

- a track in UTC (GPX, NMEA with dates, CSV with ISO times or Unix seconds): the video's
  ``creation_time`` is its first frame (without one, the track's first point is);
- NMEA without a date (seconds of the day): the creation time's time of day, else the start;
- a CSV track in plain seconds: the video's own seconds.

``time_offset_s`` is then added (a camera clock that disagrees with the GPS). A sample outside
the track's time span is skipped ("no GPS fix at that time"); one less than ``min_move_m`` from
the last frame kept is skipped as stationary (a car waiting at a light gives one frame). Both
are counted, as are corrupt packets (skipped) and a file cut off mid-way (its frames up to the
cut are kept, the cut reported). Each kept frame is a JPEG in ``images/`` and a row of
``frames.parquet`` (:func:`~signhunter.io.frames_table.write_frames_table`).
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from signhunter.errors import ConfigError, InputError
from signhunter.geo import haversine_m
from signhunter.io.gps_tracks import GpsTrack

IMAGES_DIR = "images"
IMAGE_FORMATS = {"jpeg": ".jpg", "png": ".png"}  # format -> file suffix
TABLE_NAME = "frames.parquet"


@dataclass(frozen=True)
class Sampling:
    """How frames are taken from a video: every ``every_s`` seconds, or (when given) every
    ``every_m`` metres of travel instead."""

    every_s: float = 1.0
    every_m: float | None = None
    time_offset_s: float = 0.0
    min_move_m: float = 1.0
    jpeg_quality: int = 95
    image_format: str = "jpeg"  # or "png": the decoded pixels kept exactly (larger files)

    def __post_init__(self) -> None:
        checks = (
            ("--every-s", self.every_s),
            ("--every-m", 1.0 if self.every_m is None else self.every_m),
        )
        for flag, v in checks:
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ConfigError(f"{flag} {v}: expected a positive number")
        if not math.isfinite(self.time_offset_s):
            raise ConfigError(f"--time-offset {self.time_offset_s}: expected finite seconds")
        if not (math.isfinite(self.min_move_m) and self.min_move_m >= 0):
            raise ConfigError(f"min_move_m {self.min_move_m}: expected metres >= 0")
        if not 1 <= int(self.jpeg_quality) <= 100:
            raise ConfigError(f"jpeg_quality {self.jpeg_quality}: expected 1 to 100")
        if self.image_format not in IMAGE_FORMATS:
            from signhunter.errors import unknown_name

            raise unknown_name("frame image format", self.image_format, IMAGE_FORMATS)

    def describe(self) -> str:
        every = f"every {self.every_m:g} m" if self.every_m else f"every {self.every_s:g} s"
        return every + (f", time offset {self.time_offset_s:+g} s" if self.time_offset_s else "")


@dataclass
class VideoSampled:
    """What sampling one video did. ``sampled``: the frames due by the sampling rule; of those,
    ``written`` were kept, ``no_fix`` fell outside the track's span (with ``every_m``: decoded
    frames), ``stationary`` were within ``min_move_m`` of the last kept frame. ``cut``: why the
    video ended early (None when it was read to its end)."""

    video: str
    track: str
    out: str
    decoded: int = 0
    sampled: int = 0
    written: int = 0
    no_fix: int = 0
    stationary: int = 0
    corrupt_packets: int = 0
    cut: str | None = None
    alignment: str = ""
    track_skipped: tuple[tuple[str, int], ...] = ()
    reused: bool = False
    rows: list[dict] = field(default_factory=list, repr=False)


def _open(video: Path):
    import av

    try:
        container = av.open(str(video))
    except (av.FFmpegError, OSError) as err:
        raise InputError(f"cannot open the video ({_why(err)})", video) from None
    if not container.streams.video:
        container.close()
        raise InputError("holds no video stream", video)
    return container


def _why(err) -> str:
    text = getattr(err, "strerror", None) or str(err)
    return str(text).splitlines()[0] if text else type(err).__name__


def _creation_time(container) -> float | None:
    from signhunter.io.frames_table import parse_time

    stream = container.streams.video[0]
    for meta in (container.metadata, stream.metadata):
        raw = meta.get("creation_time")
        if raw:
            try:
                t = parse_time(raw)
            except (TypeError, ValueError, OverflowError):
                continue
            if t > 0:  # 1970-01-01 is what a camera without a clock writes
                return t
    return None


def _alignment(container, track: GpsTrack) -> tuple[float, str]:
    """``(track time of the video's first frame, how it was found)``."""
    created = _creation_time(container)
    if track.clock == "video":
        return 0.0, "the track's seconds are the video's"
    if created is None:
        return track.start_s, "the video has no creation_time: its start is the track's start"
    if track.clock == "day":
        return created % 86400.0, "the video's creation_time (time of day)"
    return created, "the video's creation_time"


def _duration(container) -> float | None:
    stream = container.streams.video[0]
    if stream.duration is not None and stream.time_base is not None:
        return float(stream.duration * stream.time_base)
    if container.duration is not None:
        return container.duration / 1_000_000
    return None


def _span(start: float, end: float, clock: str) -> str:
    if clock != "utc":
        return f"{start:.1f} .. {end:.1f} s"
    from datetime import datetime, timezone

    a, b = (datetime.fromtimestamp(t, timezone.utc) for t in (start, end))
    return f"{a:%Y-%m-%d %H:%M:%S} .. {b:%H:%M:%S} UTC"


def _no_overlap(video: Path, track: GpsTrack, start: float, duration: float, how: str):
    return InputError(
        f"the GPS track {track.path} ({_span(track.start_s, track.end_s, track.clock)}) does not "
        f"overlap the video in time ({_span(start, start + duration, track.clock)}, by {how}); "
        "give --time-offset SECONDS to shift the camera clock",
        video,
    )


def _encode(frame, sampling: Sampling) -> bytes:
    """The frame as the sampling's image file: JPEG at its quality, or PNG (lossless)."""
    from PIL import Image

    buf = io.BytesIO()
    image = Image.fromarray(frame.to_ndarray(format="rgb24"))
    if sampling.image_format == "png":
        image.save(buf, "PNG")
    else:
        image.save(buf, "JPEG", quality=sampling.jpeg_quality)
    return buf.getvalue()


def _packets(container, stream, result: VideoSampled):
    """The video's packets in order; a read error ends them, as a cut (``result.cut``)."""
    import av

    it = container.demux(stream)
    while True:
        try:
            packet = next(it)
        except StopIteration:
            return
        except av.FFmpegError as err:
            result.cut = f"read error ({_why(err)})"
            return
        yield packet


def sample_video(
    video: str | Path,
    track: GpsTrack,
    out_dir: str | Path,
    sampling: Sampling,
    progress: Callable[[int, int, str], None] | None = None,
    prepare: Callable[[], None] | None = None,
) -> VideoSampled:
    """Decode ``video`` once and write its sampled frames into ``out_dir/images/``; returns the
    counts and the ``rows`` of ``frames.parquet`` (not written here). ``progress(decoded,
    total, info)`` is called as frames are decoded; ``prepare()`` once the video is open and
    known to overlap the track, before anything is written. Raises InputError for a video that
    cannot be opened or decoded, or does not overlap the track in time."""
    import av

    from signhunter.tables import atomic_write

    video, out_dir = Path(video), Path(out_dir)
    result = VideoSampled(str(video), track.path, str(out_dir), track_skipped=track.skipped)
    container = _open(video)
    try:
        stream = container.streams.video[0]
        stream.thread_type = "AUTO"
        start, how = _alignment(container, track)
        result.alignment = how
        start += sampling.time_offset_s
        duration = _duration(container)
        if duration is not None and (start + duration < track.start_s or start > track.end_s):
            raise _no_overlap(video, track, start, duration, how)
        rate = float(stream.average_rate or 0)
        total = int(stream.frames or 0) or round((duration or 0) * rate)
        if prepare is not None:
            prepare()
        (out_dir / IMAGES_DIR).mkdir(parents=True, exist_ok=True)
        video_name = str(video.resolve())
        first_time = None
        next_s = 0.0
        travelled = 0.0
        previous = None  # (lat, lon) of the last decoded frame with a fix (every_m)
        kept = None  # (lat, lon) of the last frame written
        had_fix = False
        last_t = 0.0
        for packet in _packets(container, stream, result):
            if packet.is_corrupt and packet.size:
                result.corrupt_packets += 1
                continue
            try:
                frames = packet.decode()
            except av.FFmpegError:
                result.corrupt_packets += 1
                continue
            for frame in frames:
                index = result.decoded
                result.decoded += 1
                t = frame.time if frame.time is not None else index / (rate or 1.0)
                if first_time is None:
                    first_time = t
                t_video = t - first_time
                last_t = t_video
                if progress is not None and (result.decoded % 10 == 0 or result.decoded == total):
                    progress(result.decoded, max(total, result.decoded), f"{result.written} kept")
                if sampling.every_m is None:
                    if t_video + 1e-6 < next_s:
                        continue
                    next_s = (math.floor((t_video + 1e-6) / sampling.every_s) + 1) * (
                        sampling.every_s
                    )
                    result.sampled += 1
                t_track = start + t_video
                lat, lon = (float(v[0]) for v in track.position_at(t_track))
                if not math.isfinite(lat):
                    result.no_fix += 1
                    continue
                had_fix = True
                if sampling.every_m is not None:
                    if previous is not None:
                        travelled += float(haversine_m(previous[0], previous[1], lat, lon))
                    previous = (lat, lon)
                    if kept is not None and travelled < sampling.every_m:
                        continue
                    result.sampled += 1
                    travelled = 0.0
                elif kept is not None and (
                    float(haversine_m(kept[0], kept[1], lat, lon)) < sampling.min_move_m
                ):
                    result.stationary += 1
                    continue
                heading = float(track.heading_at(t_track)[0])
                if not math.isfinite(heading):  # the track never moved to give a bearing
                    result.stationary += 1
                    continue
                image = f"{IMAGES_DIR}/{index:06d}{IMAGE_FORMATS[sampling.image_format]}"
                data = _encode(frame, sampling)
                atomic_write(out_dir / image, lambda f, data=data: f.write(data))
                kept = (lat, lon)
                result.written += 1
                result.rows.append(
                    {
                        "image": image,
                        "lat": lat,
                        "lon": lon,
                        "heading": heading,
                        "time": t_track,
                        "video": video_name,
                        "video_time_s": t_video,
                    }
                )
        if result.cut is None and stream.frames and result.decoded < stream.frames:
            result.cut = "the file ends early"
        if result.cut is not None:
            of = f" of {duration:.1f} s" if duration else ""
            result.cut = (
                f"video cut off at {last_t:.1f} s{of} ({result.cut}: {result.decoded} frames "
                f"decoded{f' of {stream.frames}' if stream.frames else ''}); the frames up to "
                "the cut are kept"
            )
        if progress is not None:
            progress(result.decoded, max(total, result.decoded), f"{result.written} kept")
    finally:
        container.close()
    if result.decoded == 0:
        raise InputError("no frame of the video could be decoded", video)
    if not had_fix:
        raise _no_overlap(video, track, start, last_t, how)
    return result


def file_signature(path: Path) -> dict:
    st = os.stat(path)
    return {"path": str(path.resolve()), "size": st.st_size, "mtime_ns": st.st_mtime_ns}
