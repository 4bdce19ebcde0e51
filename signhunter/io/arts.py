"""ARTS v2 segments: ``Annotations/*.xml`` beside ``JPEGImages/*.jpg`` (``ImageSets/`` ignored).

One XML per image, paired by file stem. The camera pose is ``annotation/Location`` with
``Latitude``, ``Longitude`` and ``Cam_DOM`` (heading); each ``annotation/object`` is one sign
in that image with ``id``, ``name`` (class), ``bndbox`` (VOC), ``location/latitude`` and
``location/longitude`` (the sign), and ``attributes/side`` and ``attributes/assembly``.

Quirks the reader handles (docs/inputs.md):

- The camera's ``<Latitude>`` and the sign's ``<latitude>`` differ only in case, so every tag is
  looked up case-sensitively at its own level (``Location/Latitude`` under the root,
  ``location/latitude`` under an object), never by a flat search of the document.
- Boxes are VOC style, 1-based inclusive pixel indices. Converted once, here:
  ``x1 = xmin - 1``, ``y1 = ymin - 1``, ``x2 = xmax``, ``y2 = ymax`` (the inclusive 1-based last
  index is the exclusive 0-based edge), so a box with ``xmin == xmax`` is one pixel wide.
- Ids that repeat with a numeric prefix (``0_D1-1_...``, ``1_D1-1_...``) are different signs of
  one assembly: ``sign_id`` is kept exactly as written.
- ``side`` holds values beyond Left/Right: Left/Right in any case become ``left``/``right``,
  anything else ``unknown``; the raw text is kept in the extra ``side_raw`` column.
- ``assembly`` is text: True/False/1/0/yes/no in any case; anything else is False and a problem.

XML is parsed with defusedxml (no entity expansion, no external references).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pandas as pd

from signhunter.errors import InputError
from signhunter.io.arts_xml import ArtsObject, FrameRejected, parse_annotation_xml
from signhunter.io.images import IMAGE_SUFFIXES, checked_image, image_size, is_image_name
from signhunter.io.naming import natural_key
from signhunter.io.problems import SKIPS_FRAME, Problem, corrupt_frame
from signhunter.io.rows import annotations_frame, frames_frame
from signhunter.io.trajectory import fill_headings
from signhunter.schema import FRAMES

ANNOTATIONS_DIR = "Annotations"
IMAGES_DIR = "JPEGImages"


# --------------------------------------------------------------------------- one segment


def _stem_files(folder: Path, accept) -> dict[str, list[Path]]:
    out: dict[str, list[Path]] = {}
    if not folder.is_dir():
        return out
    for p in folder.iterdir():
        if p.is_file() and accept(p.name):
            out.setdefault(p.stem, []).append(p)
    return out


def read_arts_segment(
    root: str | Path, name: str, verify_images: bool = False
) -> tuple[pd.DataFrame, pd.DataFrame, list[Problem]]:
    """Read one ARTS v2 segment folder into ``(frames, annotations, problems)``.

    ``frame`` is the index of the file stem in the natural sort of every stem found (XMLs and
    images together), so a bad frame leaves a gap and its neighbours keep their numbers.
    A frame is skipped, with a Problem, for: an XML without image, an image without XML, an
    image whose header cannot be read (or, with ``verify_images``, that does not decode), an
    XML that does not parse or has no usable camera pose. Every other frame is kept.
    """
    root = Path(root)
    xmls = _stem_files(
        root / ANNOTATIONS_DIR, lambda n: n.lower().endswith(".xml") and not n.startswith(".")
    )
    images = _stem_files(root / IMAGES_DIR, lambda n: is_image_name(n, IMAGE_SUFFIXES))
    problems: list[Problem] = []
    stems = sorted(set(xmls) | set(images), key=natural_key)

    frame_rows: list[dict] = []
    objects: list[tuple[int, list[ArtsObject]]] = []
    for frame, stem in enumerate(stems):
        xml_paths = sorted(xmls.get(stem, []), key=lambda p: natural_key(p.name))
        img_paths = sorted(images.get(stem, []), key=lambda p: natural_key(p.name))
        if len(img_paths) > 1:
            problems.append(
                Problem(
                    str(img_paths[1]),
                    f"another image has the stem {stem!r} ({img_paths[0].name}); using that one",
                    "duplicate-stem",
                )
            )
        if not xml_paths:
            problems.append(
                Problem(
                    str(img_paths[0]),
                    "image without annotation XML (no camera pose); frame skipped",
                    "missing-xml",
                    SKIPS_FRAME,
                )
            )
            continue
        if len(xml_paths) > 1 and len({p.read_bytes() for p in xml_paths}) > 1:
            names = ", ".join(p.name for p in xml_paths)
            problems.append(  # which one holds this frame's pose? neither is guessed
                Problem(
                    str(xml_paths[1]),
                    f"{len(xml_paths)} different annotation files for one frame ({names}); "
                    "frame skipped",
                    "duplicate-xml",
                    SKIPS_FRAME,
                )
            )
            continue
        xml_path = xml_paths[0]
        if not img_paths:
            problems.append(
                Problem(
                    str(xml_path),
                    f"annotation without image (no {IMAGES_DIR}/{stem}.jpg); frame skipped",
                    "missing-image",
                    SKIPS_FRAME,
                )
            )
            continue
        img_path = img_paths[0]
        try:
            wh = checked_image(image_size, img_path, verify_images)
        except InputError as err:
            problems.append(corrupt_frame(img_path, err))
            continue
        try:
            ann = parse_annotation_xml(xml_path.read_bytes(), xml_path, wh)
        except FrameRejected as rej:
            problems.append(replace(rej.problem, message=f"{rej.problem.message}; frame skipped"))
            continue
        except OSError as err:
            problems.append(
                Problem(
                    str(xml_path),
                    f"cannot read ({err.strerror or err}); frame skipped",
                    "bad-xml",
                    SKIPS_FRAME,
                )
            )
            continue
        if ann.width and ann.height and (ann.width, ann.height) != wh:
            problems.append(
                Problem(
                    str(xml_path),
                    f"<size> says {ann.width}x{ann.height}, the "
                    f"image is {wh[0]}x{wh[1]}; using the image's size",
                    "size-mismatch",
                )
            )
        problems.extend(ann.problems)
        frame_rows.append(
            {
                "segment": name,
                "image": f"{IMAGES_DIR}/{img_path.name}",
                "frame": frame,
                "camera_lat": ann.camera_lat,
                "camera_lon": ann.camera_lon,
                "camera_heading": ann.camera_heading,
                "width": wh[0],
                "height": wh[1],
                "heading_source": "xml" if ann.camera_heading is not None else "trajectory",
                "_xml": str(xml_path),
            }
        )
        objects.append((frame_rows[-1], ann.objects))

    frame_rows = fill_headings(frame_rows, problems)
    kept = {id(r) for r in frame_rows}
    ann_rows: list[dict] = []
    for row, objs in objects:
        if id(row) not in kept:
            continue
        for o in objs:
            ann_rows.append(
                {
                    **{k: row[k] for k in FRAMES.names},
                    "sign_id": o.sign_id,
                    "label": o.label,
                    "x1": o.x1,
                    "y1": o.y1,
                    "x2": o.x2,
                    "y2": o.y2,
                    "lat": o.lat,
                    "lon": o.lon,
                    "side": o.side,
                    "side_raw": o.side_raw,
                    "assembly": o.assembly,
                }
            )
    return frames_frame(frame_rows), annotations_frame(ann_rows), problems
