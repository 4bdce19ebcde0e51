"""The German Traffic Sign Detection Benchmark layout: ``gt.txt`` beside the images.

``gt.txt`` holds one line per sign, ``NNNNN.ppm;left;top;right;bottom;class``: pixel columns and
rows from 0 at the top-left, the box *including* its right/bottom pixel (its width is
``right - left + 1``), so in the project's edges ``x1 = left, x2 = right + 1``. The name may say
``.ppm`` where the images were re-encoded: the reader takes the file of that stem that exists
(``.ppm``, ``.png``, ``.jpg``, ``.jpeg``), in the folder itself or in ``images/``. Every image
of the folder is a frame, boxed or not (an image without a line is a valid negative). Labels are
``gtsdb-NN`` (names in ``data/gtsdb_classes.json``).

GTSDB boxes 43 classes only: blue squares, direction and town signs and supplementary plates
stand unboxed in its pictures, so its frames are not a complete truth of "no sign here"
(``train detector --unboxed`` says how that is handled).
"""

from __future__ import annotations

import json
from functools import cache
from importlib import resources
from pathlib import Path

from signhunter.io.boxsets import (
    annotation_row,
    checked_box,
    finish,
    frame_row,
    image_or_problem,
)
from signhunter.io.images import is_image_name
from signhunter.io.naming import natural_key
from signhunter.io.problems import SKIPS_OBJECT, Problem

GT_FILE = "gt.txt"
IMAGE_SUFFIXES = (".ppm", ".png", ".jpg", ".jpeg")
LABEL_PREFIX = "gtsdb-"


@cache
def class_names() -> dict[str, str]:
    """``gtsdb-NN`` -> the benchmark's name of class NN."""
    doc = json.loads(
        resources.files("signhunter.io").joinpath("data/gtsdb_classes.json").read_text()
    )
    return {LABEL_PREFIX + k: v for k, v in doc["classes"].items()}


def is_gtsdb(folder: Path) -> bool:
    return (folder / GT_FILE).is_file()


def _image_folder(folder: Path) -> Path:
    sub = folder / "images"
    return sub if sub.is_dir() else folder


def read_gtsdb_segment(folder: Path, name: str, verify_images: bool = False):
    """``(frames, annotations, problems)`` of a GTSDB folder (see the module docstring)."""
    folder = Path(folder)
    images_dir = _image_folder(folder)
    rel = "" if images_dir == folder else images_dir.name + "/"
    files = sorted(
        (
            p.name
            for p in images_dir.iterdir()
            if p.is_file() and is_image_name(p.name, IMAGE_SUFFIXES)
        ),
        key=natural_key,
    )
    by_stem = {}
    for f in files:
        by_stem.setdefault(Path(f).stem, f)
    problems: list[Problem] = []
    boxes: dict[str, list[tuple[int, list[str]]]] = {}
    gt = folder / GT_FILE
    for lineno, line in enumerate(gt.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
        if not line.strip():
            continue
        fields = line.strip().split(";")
        if len(fields) != 6:
            problems.append(
                Problem(
                    str(gt),
                    f"line {lineno}: {len(fields)} fields, expected 6 "
                    "(image;left;top;right;bottom;class); left out",
                    "bad-labels",
                    SKIPS_OBJECT,
                )
            )
            continue
        stem = Path(fields[0]).stem
        if stem not in by_stem:
            problems.append(
                Problem(
                    str(gt),
                    f"line {lineno}: no image {fields[0]!r} (any of "
                    f"{', '.join(IMAGE_SUFFIXES)}) in {images_dir}; left out",
                    "missing-image",
                    SKIPS_OBJECT,
                )
            )
            continue
        boxes.setdefault(stem, []).append((lineno, fields[1:]))
    frames, anns = [], []
    for index, fname in enumerate(files):
        stem = Path(fname).stem
        if by_stem[stem] != fname:
            problems.append(
                Problem(
                    str(images_dir / fname),
                    "another image has the same stem; left out",
                    "duplicate-stem",
                    "frame",
                )
            )
            continue
        size = image_or_problem(images_dir / fname, problems)
        if size is None:
            continue
        row = frame_row(name, rel + fname, index, *size)
        frames.append(row)
        for k, (lineno, values) in enumerate(boxes.get(stem, [])):
            what = f"line {lineno}"
            try:
                left, top, right, bottom = (float(v) for v in values[:4])
                cls = int(values[4])
            except ValueError:
                problems.append(
                    Problem(
                        str(gt),
                        f"{what}: {values} is not four numbers and a class id; left out",
                        "bad-labels",
                        SKIPS_OBJECT,
                    )
                )
                continue
            box = checked_box((left, top, right + 1, bottom + 1), size, str(gt), what, problems)
            if box is not None:
                anns.append(annotation_row(row, k, f"{LABEL_PREFIX}{cls:02d}", box))
    return finish(frames, anns, folder, problems, verify_images)
