"""A YOLO folder: ``data.yaml`` (class ``names``), ``images/`` and ``labels/*.txt``.

Each image ``.../images/<part>/<stem>.<ext>`` has its labels at ``.../labels/<part>/<stem>.txt``
(the last ``images`` folder of the path replaced by ``labels``), one line per box:
``class cx cy w h``, the centre and size as fractions of the image's width and height. So in the
project's edges ``x1 = (cx - w / 2) * W, x2 = (cx + w / 2) * W`` (likewise y). An empty label
file is an image without signs (a valid negative); an image without a label file is one too, as
YOLO reads it, and is counted as a ``no-labels`` note. A class id beyond ``names`` is a problem
that leaves out that box. Labels are the ``names`` of ``data.yaml`` (a list or an id -> name
mapping); the file is read with ``yaml.safe_load``.
"""

from __future__ import annotations

import os
from pathlib import Path

from signhunter.io.boxsets import annotation_row, checked_box, finish, frame_row, image_or_problem
from signhunter.io.images import IMAGE_SUFFIXES, is_image_name
from signhunter.io.naming import natural_key
from signhunter.io.problems import SKIPS_FRAME, SKIPS_NOTHING, SKIPS_OBJECT, Problem

DATA_FILE = "data.yaml"


def is_yolo(folder: Path) -> bool:
    return (folder / DATA_FILE).is_file()


def class_names(path: Path) -> list[str]:
    """The ``names`` of a ``data.yaml``, by class id; ValueError saying what is wrong."""
    import yaml

    try:
        doc = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as err:
        raise ValueError(f"not valid YAML ({str(err).splitlines()[0]})") from None
    names = doc.get("names") if isinstance(doc, dict) else None
    if isinstance(names, dict):
        try:
            ids = sorted(int(k) for k in names)
        except (TypeError, ValueError):
            raise ValueError("names: expected integer class ids as keys") from None
        if ids != list(range(len(ids))):
            raise ValueError(f"names: class ids {ids} are not 0..{len(ids) - 1}")
        return [str(names[k] if k in names else names[str(k)]) for k in ids]
    if isinstance(names, list) and names:
        return [str(n) for n in names]
    raise ValueError("no 'names' list or mapping of the classes")


def label_path(image: Path) -> Path:
    """``.../images/x/y.jpg`` -> ``.../labels/x/y.txt`` (the last ``images`` part replaced)."""
    parts = list(image.parts)
    for i in range(len(parts) - 2, -1, -1):
        if parts[i] == "images":
            parts[i] = "labels"
            break
    return Path(*parts).with_suffix(".txt")


def _images(folder: Path) -> list[Path]:
    found = []
    for dirpath, dirnames, filenames in os.walk(folder):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith(".") and d != "labels")
        for f in filenames:
            if is_image_name(f, IMAGE_SUFFIXES):
                found.append(Path(dirpath) / f)
    return sorted(found, key=lambda p: natural_key(str(p.relative_to(folder))))


def read_yolo_segment(folder: Path, name: str, verify_images: bool = False):
    """``(frames, annotations, problems)`` of a YOLO folder (see the module docstring)."""
    folder = Path(folder)
    problems: list[Problem] = []
    try:
        names = class_names(folder / DATA_FILE)
    except ValueError as err:
        problems.append(Problem(str(folder / DATA_FILE), str(err), "bad-labels", SKIPS_FRAME))
        return finish([], [], folder, problems, False)
    frames, anns = [], []
    for index, image in enumerate(_images(folder)):
        size = image_or_problem(image, problems)
        if size is None:
            continue
        row = frame_row(name, str(image.relative_to(folder)), index, *size)
        labels = label_path(image)
        if not labels.is_file():
            problems.append(
                Problem(
                    str(image),
                    "no label file: read as an image without signs",
                    "no-labels",
                    SKIPS_NOTHING,
                )
            )
            frames.append(row)
            continue
        try:
            lines = labels.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError) as err:
            problems.append(
                Problem(
                    str(labels),
                    f"cannot read labels ({err}); image left out",
                    "bad-labels",
                    SKIPS_FRAME,
                )
            )
            continue
        frames.append(row)
        W, H = size
        for lineno, line in enumerate(lines, 1):
            fields = line.split()
            if not fields:
                continue
            what = f"line {lineno}"
            try:
                cls = int(fields[0])
                cx, cy, w, h = (float(v) for v in fields[1:5])
                if len(fields) != 5:
                    raise ValueError
            except ValueError:
                problems.append(
                    Problem(
                        str(labels),
                        f"{what}: {line.strip()!r} is not 'class cx cy w h'; left out",
                        "bad-labels",
                        SKIPS_OBJECT,
                    )
                )
                continue
            if not 0 <= cls < len(names):
                problems.append(
                    Problem(
                        str(labels),
                        f"{what}: class id {cls} is beyond the "
                        f"{len(names)} names of {DATA_FILE}; left out",
                        "bad-labels",
                        SKIPS_OBJECT,
                    )
                )
                continue
            box = ((cx - w / 2) * W, (cy - h / 2) * H, (cx + w / 2) * W, (cy + h / 2) * H)
            box = checked_box(box, size, str(labels), what, problems)
            if box is not None:
                anns.append(annotation_row(row, lineno - 1, names[cls], box))
    return finish(frames, anns, folder, problems, verify_images)
