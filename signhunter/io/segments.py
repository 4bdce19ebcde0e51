"""Finding segments under the paths a user gives, and reading them all into one :class:`Survey`.

A segment is one of:

- ``arts``: a folder with ``Annotations/`` and/or ``JPEGImages/`` (:mod:`.arts`);
- ``exif``: a folder with ``*.jpg``/``*.jpeg`` files directly inside (:mod:`.exif`);
- ``frames``: a frames table (``image, lat, lon, heading[, time]``): a ``*.csv`` or
  ``*.parquet`` file given as a path, or a folder holding ``frames.parquet`` / ``frames.csv``
  (:mod:`.frames_table`; ``signhunter frames`` writes one from a video and its GPS track);
- box-only sets, photographs with boxes and no GPS (:mod:`.boxsets`): ``gtsdb`` (a ``gt.txt``
  beside the images, :mod:`.gtsdb`), ``yolo`` (a ``data.yaml``, :mod:`.yolo`), ``coco`` (a COCO
  JSON, or the ``.json`` file itself given as a path, :mod:`.coco`) and ``voc`` (Pascal VOC:
  ``Annotations/`` without camera positions, :mod:`.voc`).

Each given path is a segment itself or a root holding segment folders at any depth (an ARTS
segment is not searched further; hidden folders are skipped). Segment names are the path
relative to the given root, or the folder name when the path is itself a segment, lengthened by
parent folders where two would otherwise be equal.
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from signhunter.errors import InputError
from signhunter.io.arts import ANNOTATIONS_DIR, IMAGES_DIR, read_arts_segment
from signhunter.io.coco import coco_file, read_coco_segment
from signhunter.io.exif import read_exif_segment
from signhunter.io.frames_table import is_table_file, read_frames_table_segment, table_file
from signhunter.io.gtsdb import is_gtsdb, read_gtsdb_segment
from signhunter.io.images import JPEG_SUFFIXES, is_image_name
from signhunter.io.naming import natural_key
from signhunter.io.problems import Problem
from signhunter.io.rows import ANNOTATIONS_READ, FRAMES_READ, concat
from signhunter.io.voc import is_voc, read_voc_segment
from signhunter.io.yolo import is_yolo, read_yolo_segment

BOX_ONLY_KINDS = ("gtsdb", "yolo", "coco", "voc")  # photographs with boxes and no GPS
KINDS = ("arts", "exif", "frames", *BOX_ONLY_KINDS)
EXPECTED = (
    "expected ARTS segment folders (Annotations/ and JPEGImages/), folders of geotagged "
    ".jpg photos, a frames table (frames.csv / frames.parquet), or a box-only set (GTSDB "
    "gt.txt, YOLO data.yaml, COCO JSON, Pascal VOC)"
)
VIDEO_SUFFIXES = (".mp4", ".mov", ".m4v", ".mkv", ".avi")
SIDECAR_SUFFIX = ".frames"  # a video's frames folder, drive.frames/: segment ``drive``


@dataclass(frozen=True)
class SegmentSource:
    """One segment: its unique ``name`` (the ``segment`` column), folder and kind."""

    name: str
    path: Path
    kind: str  # one of KINDS

    @property
    def box_only(self) -> bool:
        return self.kind in BOX_ONLY_KINDS

    @property
    def root(self) -> Path:
        """The folder the segment's image paths are relative to (a file's folder)."""
        return self.path.parent if self.path.is_file() else self.path


def segment_kind(folder: Path) -> str | None:
    """One of :data:`KINDS`, or None for a folder that is not a segment."""
    if table_file(folder) is not None:
        return "frames"
    if is_gtsdb(folder):
        return "gtsdb"
    if is_yolo(folder):
        return "yolo"
    if coco_file(folder) is not None:
        return "coco"
    if is_voc(folder):
        return "voc"
    if (folder / ANNOTATIONS_DIR).is_dir() or (folder / IMAGES_DIR).is_dir():
        return "arts"
    try:
        for entry in os.scandir(folder):
            if entry.is_file() and is_image_name(entry.name, JPEG_SUFFIXES):
                return "exif"
    except OSError:
        return None
    return None


def _walk(root: Path) -> list[tuple[tuple[str, ...], str]]:
    """(relative parts, kind) of every segment under ``root``, the root itself included."""
    found = []
    for dirpath, dirnames, _ in os.walk(root):
        folder = Path(dirpath)
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]
        kind = segment_kind(folder)
        if kind is not None:
            found.append((folder.relative_to(root).parts, kind))
        if kind is not None and kind != "exif":
            dirnames[:] = []  # its image folders are not other segments
    found.sort(key=lambda pk: tuple(natural_key(p) for p in pk[0]))
    return found


def find_segments(paths: Iterable[str | Path]) -> list[SegmentSource]:
    """The segments under ``paths``, in the given order, each root's in natural order.

    Raises InputError naming a path that does not exist, is not a folder, or holds no
    segment. The same folder reached twice is listed once.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise InputError(f"no input path given ({EXPECTED})")
    found: list[tuple[Path, tuple[str, ...], str]] = []  # folder, name parts, kind
    seen: set[Path] = set()
    for given in paths:
        if not given.exists():
            raise InputError("no such file or folder", given)
        if given.is_file() and given.suffix.lower() == ".json":  # a COCO file given directly
            key = given.resolve()
            if key not in seen:
                seen.add(key)
                found.append((given, (given.stem,), "coco"))
            continue
        if is_table_file(given):  # a frames table given directly
            key = given.resolve()
            if key not in seen:
                seen.add(key)
                found.append((given, (given.stem,), "frames"))
            continue
        if given.is_file() and given.suffix.lower() in VIDEO_SUFFIXES:
            raise InputError(
                "a video: give its GPS track (--track, or a .gpx/.nmea/.csv of the same name "
                "beside it) to a command that samples videos (detect, inspect, run), or sample "
                "it first with signhunter frames VIDEO --track TRACK",
                given,
            )
        if not given.is_dir():
            raise InputError(f"is a file; {EXPECTED}", given)
        segs = _walk(given)
        if not segs:
            raise InputError(f"no segments found ({EXPECTED})", given)
        for rel, kind in segs:
            folder = given.joinpath(*rel)
            key = folder.resolve()
            if key in seen:
                continue
            seen.add(key)
            parts = rel if rel else (Path(os.path.abspath(given)).name or str(given),)
            if kind == "frames" and len(parts[-1]) > len(SIDECAR_SUFFIX):
                parts = (*parts[:-1], parts[-1].removesuffix(SIDECAR_SUFFIX))
            found.append((folder, parts, kind))
    names = _unique_names([(folder, parts) for folder, parts, _ in found])
    return [
        SegmentSource(n, folder, kind) for n, (folder, _, kind) in zip(names, found, strict=False)
    ]


def refuse_box_only(sources: Iterable[SegmentSource], then: str) -> None:
    """An InputError naming the first box-only set among ``sources`` (it has no camera
    positions), its message going on with ``then``; nothing when there is none."""
    first = next((s for s in sources if s.box_only), None)
    if first is not None:
        raise InputError(f"a {first.kind} set has no camera positions{then}", first.path)


def _unique_names(items: list[tuple[Path, tuple[str, ...]]]) -> list[str]:
    """Names from the parts, lengthened with parent folders of the absolute path where equal."""
    candidates = []
    for folder, parts in items:
        absolute = Path(os.path.abspath(folder)).parts[1:]  # without the filesystem root
        longer = ["/".join(absolute[-k:]) for k in range(len(parts) + 1, len(absolute) + 1)]
        candidates.append(["/".join(parts), *longer])
    level = [0] * len(items)
    while True:
        names = [c[lv] for c, lv in zip(candidates, level, strict=False)]
        count = Counter(names)
        grow = [
            i for i, n in enumerate(names) if count[n] > 1 and level[i] < len(candidates[i]) - 1
        ]
        if not grow:
            return names
        for i in grow:
            level[i] += 1


@dataclass
class Survey:
    """Every segment read: the ``frames`` and ``annotations`` tables and what went wrong.

    ``roots[segment]`` is the segment folder, so an image is ``roots[segment] / image``.
    ``problems`` lists every bad item (skipped frames and objects, notes); nothing is raised
    for bad content, only for unusable paths (:func:`find_segments`).
    """

    segments: list[SegmentSource]
    roots: dict[str, Path]
    frames: pd.DataFrame
    annotations: pd.DataFrame
    problems: list[Problem] = field(default_factory=list)


READERS: dict[str, Callable] = {
    "arts": read_arts_segment,
    "exif": read_exif_segment,
    "frames": read_frames_table_segment,
    "gtsdb": read_gtsdb_segment,
    "yolo": read_yolo_segment,
    "coco": read_coco_segment,
    "voc": read_voc_segment,
}


def read_segment(source: SegmentSource, verify_images: bool = False, keep_unplaced: bool = False):
    """``(frames, annotations, problems)`` of one segment, by its kind. ``keep_unplaced``:
    photos without GPS are kept with a null pose (``detect --boxes-only``)."""
    if source.kind == "exif":
        return read_exif_segment(source.path, source.name, verify_images, keep_unplaced)
    return READERS[source.kind](source.path, source.name, verify_images=verify_images)


def read_survey(
    paths: Iterable[str | Path] | list[SegmentSource],
    verify_images: bool = False,
    progress: Callable[[SegmentSource, int, int], None] | None = None,
    keep_unplaced: bool = False,
) -> Survey:
    """Find and read every segment under ``paths`` (or read the given SegmentSources).

    ``verify_images``: decode every image fully and report the corrupt ones (slow); without
    it only each image's existence and header are checked. ``progress(source, i, n)`` is called
    after each segment. A segment with no usable frame is kept in ``segments`` with an
    "empty-segment" problem. Raises InputError only for paths (see :func:`find_segments`).
    """
    paths = list(paths)
    if paths and all(isinstance(p, SegmentSource) for p in paths):
        sources = paths
    else:
        sources = find_segments(paths)
    frames, annotations, problems = [], [], []
    for i, source in enumerate(sources):
        f, a, p = read_segment(source, verify_images, keep_unplaced)
        problems.extend(p)
        if not len(f):
            problems.append(
                Problem(str(source.path), "no usable frame in this segment", "empty-segment")
            )
        frames.append(f)
        annotations.append(a)
        if progress is not None:
            progress(source, i + 1, len(sources))
    return Survey(
        segments=sources,
        # a COCO file or frames table given directly: its images are relative to its folder
        roots={s.name: s.root for s in sources},
        frames=concat(frames, FRAMES_READ),
        annotations=concat(annotations, ANNOTATIONS_READ),
        problems=problems,
    )


class SegmentFolders:
    """Where each segment's folder is, the one rule of every stage that goes back to images.

    ``data`` (a folder given with ``--data``: a root holding segment folders, or one segment
    folder) overrides ``known`` (the ``segments`` metadata of a table: name -> folder, a
    relative folder taken from ``base``). Under ``data`` a segment is found by its name among
    :func:`find_segments`' names, else by its last name part where only one segment there has
    it, else as ``DATA/<name>``. :meth:`get` answers None for a segment nowhere to be found.
    """

    def __init__(self, known=None, data: str | Path | None = None, base: Path | None = None):
        self.data = None if data is None else Path(data)
        self.known: dict[str, Path] = {}
        for name, folder in (known if isinstance(known, dict) else {}).items():
            if isinstance(folder, (str, Path)) and str(folder):
                path = Path(folder)
                if base is not None and not path.is_absolute():
                    path = base / path
                self.known[str(name)] = path
        self._found: dict[str, Path] | None = None

    def _under_data(self) -> dict[str, Path]:
        if self._found is None:
            try:
                self._found = {s.name: s.root for s in find_segments([self.data])}
            except InputError:
                self._found = {}
        return self._found

    def __bool__(self) -> bool:
        """Whether any folder can be known at all."""
        return self.data is not None or bool(self.known)

    def get(self, name: str) -> Path | None:
        name = str(name)
        if self.data is None:
            return self.known.get(name)
        found = self._under_data()
        if name in found:
            return found[name]
        leaf = [p for n, p in found.items() if n.split("/")[-1] == Path(name).name]
        if len(leaf) == 1:
            return leaf[0]
        return self.data / name
