"""COCO detection JSON (read with pycocotools): ``images``, ``annotations``, ``categories``.

A COCO box is ``[x, y, width, height]`` in continuous pixel coordinates from the image's
top-left corner, so in the project's edges ``x1 = x, x2 = x + width``. ``iscrowd`` boxes become
``ignore`` boxes (neither sign nor background). Labels are the category names. Every image of
the file is a frame, annotated or not.

A COCO set is a folder holding ``annotations.json``, ``_annotations.coco.json`` or
``annotations/*.json`` (one file: a folder with several is ambiguous and named as such), or a
``.json`` file given directly. An image's ``file_name`` is looked up beside the JSON file, in
``images/`` there, and the same one level up; the first that holds the first image is the
set's image folder.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
from pathlib import Path

from signhunter.io.boxsets import (
    annotation_row,
    checked_box,
    finish,
    frame_row,
    image_or_problem,
)
from signhunter.io.problems import SKIPS_FRAME, SKIPS_OBJECT, Problem

FILE_NAMES = ("annotations.json", "_annotations.coco.json")


def coco_file(folder: Path) -> Path | None:
    """The COCO JSON of a folder (see the module docstring), or None."""
    for name in FILE_NAMES:
        if (folder / name).is_file():
            return folder / name
    sub = folder / "annotations"
    if sub.is_dir():
        found = sorted(p for p in sub.glob("*.json") if p.is_file())
        if len(found) == 1:
            return found[0]
    return None


def _image_root(json_path: Path, first: str | None) -> Path:
    base = json_path.parent
    candidates = [base, base / "images", base.parent, base.parent / "images"]
    if first is not None:
        for c in candidates:
            if (c / first).is_file():
                return c
    return base


def read_coco_segment(path: Path, name: str, verify_images: bool = False):
    """``(frames, annotations, problems)`` of a COCO set: a folder or the JSON file itself.

    Frames' ``image`` is relative to the segment's folder (the given folder, or the JSON
    file's)."""
    from pycocotools.coco import COCO

    path = Path(path)
    json_path = path if path.is_file() else coco_file(path)
    problems: list[Problem] = []
    if json_path is None:
        problems.append(
            Problem(
                str(path),
                "no COCO annotations file (annotations.json, "
                "_annotations.coco.json or one annotations/*.json)",
                "bad-labels",
                SKIPS_FRAME,
            )
        )
        return finish([], [], path, problems, False)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # pycocotools prints as it loads
            coco = COCO(str(json_path))
    except (OSError, ValueError, KeyError, TypeError, AssertionError) as err:
        why = (
            "not valid JSON"
            if isinstance(err, json.JSONDecodeError)
            else f"not a COCO file ({err})"
        )
        problems.append(Problem(str(json_path), why, "bad-labels", SKIPS_FRAME))
        return finish([], [], path, problems, False)
    folder = path if path.is_dir() else path.parent  # the segment's folder
    images = sorted(coco.imgs.values(), key=lambda im: int(im.get("id", 0)))
    root = _image_root(json_path, images[0].get("file_name") if images else None)
    cats = {c["id"]: str(c.get("name", c["id"])) for c in coco.cats.values()}
    frames, anns = [], []
    for index, im in enumerate(images):
        file_name = str(im.get("file_name", ""))
        size = image_or_problem(root / file_name, problems) if file_name else None
        if size is None:
            if not file_name:
                problems.append(
                    Problem(
                        str(json_path),
                        f"image id {im.get('id')} has no file_name; left out",
                        "bad-labels",
                        SKIPS_FRAME,
                    )
                )
            continue
        row = frame_row(name, os.path.relpath(root / file_name, folder), index, *size)
        frames.append(row)
        for k, a in enumerate(coco.imgToAnns.get(im["id"], [])):
            what = f"annotation {a.get('id', k)} of {file_name}"
            bbox = a.get("bbox")
            if not isinstance(bbox, list | tuple) or len(bbox) != 4:
                problems.append(
                    Problem(
                        str(json_path),
                        f"{what}: bbox {bbox!r} is not [x, y, w, h]; left out",
                        "bad-box",
                        SKIPS_OBJECT,
                    )
                )
                continue
            if a.get("category_id") not in cats:
                problems.append(
                    Problem(
                        str(json_path),
                        f"{what}: category_id "
                        f"{a.get('category_id')!r} is not in categories; left out",
                        "bad-labels",
                        SKIPS_OBJECT,
                    )
                )
                continue
            try:
                x, y, w, h = (float(v) for v in bbox)
            except (TypeError, ValueError):
                problems.append(
                    Problem(
                        str(json_path),
                        f"{what}: bbox {bbox!r} is not numeric; left out",
                        "bad-box",
                        SKIPS_OBJECT,
                    )
                )
                continue
            box = checked_box((x, y, x + w, y + h), size, str(json_path), what, problems)
            if box is not None:
                anns.append(
                    annotation_row(
                        row, k, cats[a["category_id"]], box, ignore=bool(a.get("iscrowd", 0))
                    )
                )
    return finish(frames, anns, folder, problems, verify_images)
