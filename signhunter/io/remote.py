"""Surveys on object storage (S3, GCS, Azure Blob, HDFS) through pyarrow's file systems.

A survey path given as a URI (``s3://bucket/survey-2025/``, ``gs://...``, ``abfs://...``,
``hdfs://...``, ``file:///...``; whatever :meth:`pyarrow.fs.FileSystem.from_uri` opens, with its
query parameters such as ``?endpoint_override=HOST:PORT&scheme=http`` for an S3-compatible
store, and its credentials from the usual environment) is **staged**: every file under it is
copied, as it is, into a local folder, and the readers then read that folder as any other
survey. Staging is incremental: a file already staged with the remote size and modification
time is kept, so a second run (or a resumed one) copies only what changed; each file is written
atomically (a partial copy is never taken for a whole one).

The staged folder is ``STAGE_DIR/<sha256 of the URI>/<its last name>``, so the segment names are
those of a local copy of the same folder. ``STAGE_DIR`` defaults to the cache
(``$SIGNHUNTER_CACHE/stage``, else ``~/.cache/signhunter/stage``); on a Ray cluster of several
nodes it must be a folder every node mounts at the same path (docs/scale.md).

Loaders produce, algorithms consume: this module only copies bytes; nothing here parses a
survey.
"""

from __future__ import annotations

import hashlib
import os
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit, urlunsplit

from signhunter.errors import InputError

_URI = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*://")
CHUNK = 8 << 20  # bytes per read while copying


def is_uri(path: str | os.PathLike) -> bool:
    """Whether ``path`` is a URI (``scheme://...``) rather than a local path."""
    return bool(_URI.match(str(path)))


def shown(uri: str) -> str:
    """``uri`` without its query (which may hold keys or tokens): for messages and metadata."""
    parts = urlsplit(uri)
    return urlunsplit((parts.scheme, parts.netloc, parts.path, "", ""))


def default_stage_dir() -> Path:
    """``$SIGNHUNTER_CACHE/stage``, else ``$XDG_CACHE_HOME/signhunter/stage``, else
    ``~/.cache/signhunter/stage``."""
    from signhunter.detect.export_dense import cache_root

    return cache_root() / "stage"


def staged_path(uri: str, stage_dir: Path | None = None) -> Path:
    """Where ``uri`` is staged: ``STAGE_DIR/<sha256 of the URI without its query>/<last name>``."""
    base = shown(uri).rstrip("/")
    key = hashlib.sha256(base.encode()).hexdigest()[:20]
    name = base.rsplit("/", 1)[-1] or "survey"
    return Path(stage_dir if stage_dir is not None else default_stage_dir()) / key / name


@dataclass(frozen=True)
class StageSummary:
    """What staging one URI did."""

    uri: str  # without its query
    folder: Path  # the local copy
    files: int
    copied: int  # files copied this time
    kept: int  # files already staged, unchanged
    bytes_copied: int


def open_uri(uri: str):
    """``(filesystem, path)`` of ``uri``, or a one-line InputError naming it."""
    import pyarrow.fs as pafs

    try:
        return pafs.FileSystem.from_uri(uri)
    except (ValueError, OSError) as err:  # pyarrow's ArrowInvalid is a ValueError
        raise InputError(f"cannot open it ({_first_line(err)})", shown(uri)) from None


def stage(
    uri: str,
    stage_dir: Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> StageSummary:
    """Copy every file under the folder ``uri`` into :func:`staged_path` (kept where the local
    copy has the remote size and modification time); ``progress(done, total)`` per file. A URI
    that does not open, is not a folder or holds no file is a one-line InputError."""
    import pyarrow.fs as pafs

    fs, root = open_uri(uri)
    root = root.rstrip("/")
    name = shown(uri)
    try:
        kind = fs.get_file_info(root).type
        if kind == pafs.FileType.NotFound:
            raise InputError("no such folder", name)
        if kind != pafs.FileType.Directory:
            raise InputError("is a file, not a survey folder", name)
        infos = fs.get_file_info(pafs.FileSelector(root, recursive=True))
    except OSError as err:
        raise InputError(f"cannot list it ({_first_line(err)})", name) from None
    files = sorted((i for i in infos if i.type == pafs.FileType.File), key=lambda i: i.path)
    if not files:
        raise InputError("holds no file", name)
    target = staged_path(uri, stage_dir)
    copied = kept = nbytes = 0
    for k, info in enumerate(files):
        rel = info.path[len(root) :].lstrip("/")
        local = target / rel
        if _unchanged(local, info):
            kept += 1
        else:
            nbytes += _copy(fs, info, local, name)
            copied += 1
        if progress is not None:
            progress(k + 1, len(files))
    return StageSummary(name, target, len(files), copied, kept, nbytes)


def _unchanged(local: Path, info) -> bool:
    try:
        st = local.stat()
    except OSError:
        return False
    return st.st_size == info.size and (info.mtime_ns is None or st.st_mtime_ns == info.mtime_ns)


def _copy(fs, info, local: Path, name: str) -> int:
    """One remote file into ``local`` (a temporary beside it, then renamed), its modification
    time set to the remote one; returns the bytes copied."""
    local.parent.mkdir(parents=True, exist_ok=True)
    tmp = local.with_name(f".{local.name}.{os.getpid()}.part")
    size = 0
    try:
        with fs.open_input_stream(info.path) as src, open(tmp, "wb") as dst:
            while chunk := src.read(CHUNK):
                dst.write(chunk)
                size += len(chunk)
        if info.mtime_ns is not None:
            os.utime(tmp, ns=(info.mtime_ns, info.mtime_ns))
        os.replace(tmp, local)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise InputError(f"cannot copy {info.path} ({_first_line(err)})", name) from None
    return size


def _first_line(err: Exception) -> str:
    text = str(err).strip()
    return text.splitlines()[0] if text else type(err).__name__
