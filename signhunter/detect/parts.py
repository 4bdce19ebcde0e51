"""The resumable parts of a detect pass: a work folder of finished chunks.

With a work folder, ``detect`` cuts the frames into chunks; each finished chunk is written there
as a part (Parquet, then a small JSON that marks it complete and records the signature of the
images it was made from; both atomic). :func:`run_key` is what the parts depend on (the frames
in order, the model, the settings): a later call with the same key reuses the finished parts
whose images are unchanged and detects only the rest; a folder of another key starts over.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import pandas as pd

from signhunter import tables
from signhunter.detect.config import DetectConfig

MANIFEST = "manifest.json"
# the part files' format (2: sign_score, offsets from the range model; 3: file signatures;
# 4: the frames' time; 5: the crop classifier on fixed chunks, scores a few 1e-6 apart)
PARTS_VERSION = 5


def run_key(
    frames: pd.DataFrame, model_id: str, config: DetectConfig, classes, cameras=None
) -> str:
    """What a work folder's parts depend on: the frames (in order), the model, the settings
    (and the cameras, unless all are the trained one)."""
    h = hashlib.sha256()
    if cameras is not None and not cameras.all_trained():
        h.update(json.dumps(cameras.key()).encode())
    h.update(f"parts {PARTS_VERSION}".encode())  # parts of another signhunter are not reused
    h.update(model_id.encode())
    h.update(
        json.dumps(
            [config.score_threshold, config.chunk_frames, list(classes), config.offsets]
            + ([config.runtime] if config.runtime != "torch" else [])  # its numerics differ
            + ([config.precision] if config.precision != "fp32" else [])  # so do these
        ).encode()
    )
    for row in frames[
        ["segment", "image", "frame", "camera_lat", "camera_lon", "camera_heading"]
    ].itertuples(index=False):
        h.update(repr(tuple(row)).encode())
    return h.hexdigest()


def prepare_work_dir(work_dir: Path, key: str) -> None:
    work_dir.mkdir(parents=True, exist_ok=True)
    manifest = work_dir / MANIFEST
    try:
        same = json.loads(manifest.read_text()).get("key") == key
    except (OSError, ValueError, AttributeError):
        same = False
    if not same:  # parts of another run (other frames, model or settings): start over
        for p in work_dir.glob("part-*"):
            p.unlink()
        tables.atomic_write_text(manifest, json.dumps({"key": key}) + "\n")


def part_paths(work_dir: Path, chunk: int) -> tuple[Path, Path]:
    return work_dir / f"part-{chunk:06d}.parquet", work_dir / f"part-{chunk:06d}.json"


def file_signature(paths) -> list:
    """``[size, mtime_ns]`` of each file (None for one that is gone): what a part of an
    interrupted run was made from. A repaired, replaced or touched image changes it."""
    out = []
    for p in paths:
        try:
            st = os.stat(p)
            out.append([st.st_size, st.st_mtime_ns])
        except OSError:
            out.append(None)
    return out


def load_part(work_dir: Path, chunk: int, files=None):
    """A finished part, or None: missing, unreadable, or made from other files than
    ``files``' signature (an image repaired since: its frames are detected again)."""
    data, done = part_paths(work_dir, chunk)
    if not (data.is_file() and done.is_file()):
        return None
    try:
        info = json.loads(done.read_text())
        if files is not None and info.get("files") != file_signature(files):
            return None
        df = pd.read_parquet(data)
    except (OSError, ValueError, AttributeError):
        return None
    for c in ("segment", "image", "label"):
        df[c] = df[c].astype(object)
    return df, [tuple(s) for s in info.get("skipped", [])]


def save_part(work_dir: Path, chunk: int, df: pd.DataFrame, skipped, files=()) -> None:
    data, done = part_paths(work_dir, chunk)
    tables.atomic_write(data, lambda f: df.to_parquet(f, index=False))
    doc = {"skipped": [list(s) for s in skipped], "files": file_signature(files)}
    tables.atomic_write_text(done, json.dumps(doc) + "\n")


def remove_work_dir(work_dir: Path) -> None:
    """Drop a work folder once the merged table is safely written."""
    shutil.rmtree(work_dir, ignore_errors=True)


def run_key_id(model_id: str, export: str) -> str:
    """What the run key holds of the model: its fingerprint and, for a runtime, its export."""
    return model_id + (f" export {export}" if export else "")
