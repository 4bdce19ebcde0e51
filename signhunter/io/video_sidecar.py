"""A video's frames folder: sampled once, reused while the video, track and settings stay.

``signhunter frames VIDEO -o DIR`` and a video given to ``detect`` / ``inspect`` / ``run``
write the same folder: ``images/NNNNNN.jpg`` (or ``.png``; NNNNNN: the frame's index in the video),
``frames.parquet`` (a frames table, so the folder is a segment every command reads) and
``signature.json`` last, recording the video's and track's path, size and modification time
and the sampling settings. A command given the video again finds the signature equal and
reads the folder as it is; anything changed and the folder is sampled anew (its earlier
images removed first). The default folder is ``VIDEO.frames/`` beside the video (segment name:
the video's stem).
"""

from __future__ import annotations

import json
import re
from dataclasses import asdict
from pathlib import Path

from signhunter.errors import InputError, OutputError
from signhunter.io.gps_tracks import read_track, track_beside
from signhunter.io.video import IMAGES_DIR, TABLE_NAME, Sampling, VideoSampled, file_signature

SIGNATURE_NAME = "signature.json"
SIGNATURE_VERSION = 1
_IMAGE_NAME = re.compile(r"\d{6}\.(jpg|png)")


def default_folder(video: Path) -> Path:
    return video.with_name(video.name.rsplit(".", 1)[0] + ".frames")


def resolve_track(video: Path, track: Path | None) -> Path:
    """The track given, else the one of the same stem beside the video; InputError if none
    (or if the video itself is not there)."""
    if not Path(video).is_file():
        raise InputError("no such video file", video)
    if track is not None:
        if not Path(track).is_file():
            raise InputError("--track: no such GPS track file", track)
        return Path(track)
    found = track_beside(video)
    if found is None:
        raise InputError(
            "no GPS track for this video: give --track TRACK (GPX, NMEA or CSV), or put "
            f"{video.stem}.gpx / .nmea / .csv beside it",
            video,
        )
    return found


def signature(video: Path, track: Path, sampling: Sampling) -> dict:
    return {
        "version": SIGNATURE_VERSION,
        "video": file_signature(video),
        "track": file_signature(track),
        "sampling": asdict(sampling),
    }


def read_signature(folder: Path) -> dict | None:
    try:
        doc = json.loads((folder / SIGNATURE_NAME).read_text())
    except (OSError, ValueError):
        return None
    return doc if isinstance(doc, dict) else None


def _clear(folder: Path) -> None:
    """Empty a frames folder of what sampling wrote there, refusing a folder of other files."""
    if folder.exists() and not folder.is_dir():
        raise OutputError("is a file; give a folder for the frames", folder)
    if not folder.exists():
        try:
            folder.mkdir(parents=True)
        except OSError as err:
            from signhunter.errors import output_error

            raise output_error(err, folder) from None
        return
    ours = (
        (folder / SIGNATURE_NAME).is_file()
        or (folder / TABLE_NAME).is_file()
        or _only_sampled_images(folder)  # an interrupted sampling: its images, nothing else
    )
    if not ours and any(folder.iterdir()):
        raise OutputError(
            "holds other files and no frames written by signhunter frames: give a new or "
            "empty folder",
            folder,
        )
    for name in (SIGNATURE_NAME, TABLE_NAME):
        (folder / name).unlink(missing_ok=True)
    images = folder / IMAGES_DIR
    if images.is_dir():
        for p in images.iterdir():
            if p.is_file() and _IMAGE_NAME.fullmatch(p.name):
                p.unlink()


def _only_sampled_images(folder: Path) -> bool:
    """Whether ``folder`` holds nothing but ``images/`` of sampled frames (and the temporary
    files of an atomic write cut short): what an interrupted sampling leaves."""
    entries = list(folder.iterdir())
    if [p.name for p in entries] != [IMAGES_DIR] or not entries[0].is_dir():
        return False
    return all(
        p.is_file() and (_IMAGE_NAME.fullmatch(p.name) or p.name.startswith("."))
        for p in entries[0].iterdir()
    )


def sample_to_folder(
    video: Path,
    track_path: Path,
    folder: Path,
    sampling: Sampling,
    progress=None,
) -> VideoSampled:
    """Sample ``video`` on ``track_path`` into ``folder`` (images, frames.parquet, then the
    signature). Raises InputError for a bad video or track before the folder is touched where
    it can tell (an unreadable track, no overlap in time)."""
    from signhunter.io.frames_table import write_frames_table
    from signhunter.io.video import sample_video
    from signhunter.tables import atomic_write_text, check_output

    video, folder = Path(video), Path(folder)
    if not video.is_file():
        raise InputError("no such video file", video)
    track = read_track(track_path)
    sig = signature(video, Path(track_path), sampling)
    if folder.is_dir():
        check_output(folder / TABLE_NAME)
    result = sample_video(video, track, folder, sampling, progress, lambda: _clear(folder))
    meta = {
        "stage": "frames",
        "video": {
            "path": str(video.resolve()),
            "cut": result.cut,
            "alignment": result.alignment,
            "time_offset_s": sampling.time_offset_s,
        },
        "track": {"path": str(Path(track_path).resolve()), "clock": track.clock},
        "sampling": asdict(sampling),
        "counts": {
            k: getattr(result, k)
            for k in ("decoded", "sampled", "written", "no_fix", "stationary", "corrupt_packets")
        },
    }
    write_frames_table(result.rows, folder / TABLE_NAME, meta)
    atomic_write_text(folder / SIGNATURE_NAME, json.dumps(sig, indent=1, sort_keys=True) + "\n")
    return result


def video_frames(
    video: Path,
    track: Path | None,
    folder: Path | None,
    sampling: Sampling,
    progress=None,
) -> tuple[Path, VideoSampled]:
    """``(frames folder, what was done)`` for a video given to a command: the folder reused
    when its signature matches (``reused``), else sampled anew."""
    video = Path(video)
    track_path = resolve_track(video, track)
    folder = default_folder(video) if folder is None else Path(folder)
    if (folder / TABLE_NAME).is_file() and read_signature(folder) == signature(
        video, track_path, sampling
    ):
        return folder, _reused(video, track_path, folder)
    return folder, sample_to_folder(video, track_path, folder, sampling, progress)


def _reused(video: Path, track: Path, folder: Path) -> VideoSampled:
    import pyarrow.parquet as pq

    from signhunter.tables import read_metadata_from_schema

    result = VideoSampled(str(video), str(track), str(folder), reused=True)
    try:
        meta = read_metadata_from_schema(pq.read_schema(folder / TABLE_NAME))
    except (OSError, ValueError):
        meta = {}
    for k, v in (meta.get("counts") or {}).items():
        if hasattr(result, k) and isinstance(v, int):
            setattr(result, k, v)
    result.cut = (meta.get("video") or {}).get("cut")
    return result
